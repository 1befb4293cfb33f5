"""The shared distance kernel (SPEC decision 8) against hand-computed values."""
import math

import pytest
import torch

from fullbody_grasp.tasks.band_kernel import band_excess, band_reward

torch.set_num_threads(1)

BETA, ALPHA = 0.01, 1.25


@pytest.mark.parametrize("d, excess", [(0.0, 0.0), (BETA / 2, 0.0), (BETA, 0.0), (2 * BETA, BETA),
                                       (1.0, 1.0 - BETA)])
def test_band_excess_and_reward_hand_computed(d, excess):
    t = torch.tensor([d])
    assert abs(band_excess(t, BETA).item() - excess) < 1e-7
    assert abs(band_reward(t, BETA, ALPHA).item() - math.exp(-ALPHA * excess)) < 1e-6


@pytest.mark.parametrize("d, printed", [(0.0, -BETA), (BETA / 2, -BETA / 2), (BETA, 0.0), (2 * BETA, 0.0),
                                        (1.0, 0.0)])
def test_printed_form_selectable(d, printed):
    t = torch.tensor([d])
    assert abs(band_excess(t, BETA, as_printed=True).item() - printed) < 1e-7
    assert abs(band_reward(t, BETA, ALPHA, as_printed=True).item() - math.exp(-ALPHA * printed)) < 1e-6


def test_kernel_has_a_gradient_outside_the_band_only_in_the_default_reading():
    d = torch.tensor([0.05, 0.3, 1.0], requires_grad=True)
    band_reward(d, BETA, ALPHA).sum().backward()
    assert (d.grad < 0).all()  # farther = less reward, everywhere outside the band
    d2 = d.detach().clone().requires_grad_(True)
    band_reward(d2, BETA, ALPHA, as_printed=True).sum().backward()
    assert torch.all(d2.grad == 0)  # the literal form: flat
