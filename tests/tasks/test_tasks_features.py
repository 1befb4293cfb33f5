import math

import torch

from fullbody_grasp.tasks import body_prior as B
from fullbody_grasp.tasks import features as F
from fullbody_grasp.tasks.rotations import quat_from_axis_angle

torch.set_num_threads(1)


def test_wrist_relative_hand_computed():
    # wrist at (1, 0, 0) rotated 90 deg about z; a point at (1, 1, 0) is +x in the wrist frame
    wq = quat_from_axis_angle(torch.tensor([[0.0, 0.0, 1.0]]), torch.tensor([math.pi / 2]))
    x = F.wrist_relative(torch.tensor([[[1.0, 1.0, 0.0]]]), torch.tensor([[1.0, 0.0, 0.0]]), wq)
    assert torch.allclose(x, torch.tensor([[[1.0, 0.0, 0.0]]]), atol=1e-6)


def test_root_relative_uses_heading_only():
    # root yawed 90 deg and pitched: heading frame removes only the yaw
    yaw = quat_from_axis_angle(torch.tensor([[0.0, 0.0, 1.0]]), torch.tensor([math.pi / 2]))
    p = F.root_relative(torch.tensor([[[0.0, 2.0, 0.5]]]), yaw, origin=torch.tensor([[0.0, 0.0, 0.5]]))
    assert torch.allclose(p, torch.tensor([[[2.0, 0.0, 0.0]]]), atol=1e-6)


def test_phi_h_layout_and_rate():
    n, j = 2, 16
    th = torch.randn(n, j, 6)
    th_prev = th - 0.1
    rate = F.sixd_rate(th, th_prev, dt=1 / 30)
    assert torch.allclose(rate, torch.full_like(th, 3.0), atol=1e-5)  # 0.1 / (1/30)
    x = torch.randn(n, j, 3)
    phi = F.phi_h(th, rate, x)
    assert phi.shape == (n, j * 6 * 2 + j * 3)
    assert torch.equal(phi[:, :96], th.reshape(n, -1))
    tips = x[:, -5:]
    assert F.phi_h_D(th, rate, tips).shape == (n, 96 * 2 + 15)


def test_phi_b_layout():
    n = 3
    phi = F.phi_b(torch.zeros(n, 20, 6), torch.zeros(n, 20, 6), torch.zeros(n, 20, 3), torch.zeros(n, 20, 3),
                  torch.full((n,), 0.9), torch.ones(n, 3))
    assert phi.shape == (n, 20 * 12 + 20 * 6 + 1 + 3)
    assert torch.allclose(phi[:, -4], torch.full((n,), 0.9))
    assert F.transition_pair(phi, phi).shape == (n, 2 * phi.shape[1])


def test_r_xi_b_hand_computed():
    z = torch.zeros(2, 3)
    # world 0 on target: 1 + 1; world 1 root and wrist 5 m away: exp(-2 (5 - 0.2)) + exp(-3 (5 - 0.005))
    tb = torch.tensor([[0.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    r = B.r_xi_b(tb, z, tb, z, beta_b=0.2, beta_h=0.005, alpha_b=2.0, alpha_h=3.0)
    assert torch.allclose(r, torch.tensor([2.0, math.exp(-2.0 * 4.8) + math.exp(-3.0 * 4.995)]))
    # inside beta: d = 0.1 for the root -> full reward
    r = B.r_xi_b(torch.tensor([[0.1, 0.0, 0.0]]), z[:1], z[:1], z[:1], 0.2, 0.005, 2.0, 3.0)
    assert abs(r.item() - 2.0) < 1e-6
    # the printed form: on target exp(2*0.2) + exp(3*0.005); far 1 + 1; d = 0.1 -> Delta = -0.1
    r = B.r_xi_b(tb, z, tb, z, 0.2, 0.005, 2.0, 3.0, as_printed=True)
    assert torch.allclose(r, torch.tensor([math.exp(0.4) + math.exp(0.015), 2.0]))
    r = B.r_xi_b(torch.tensor([[0.1, 0.0, 0.0]]), z[:1], z[:1], z[:1], 0.2, 0.005, 2.0, 3.0, as_printed=True)
    assert abs(r.item() - (math.exp(0.2) + math.exp(0.015))) < 1e-6


def test_r_reg_b_hand_computed():
    v = torch.tensor([[0.0, 0.0, 0.0], [0.8, 0.0, 0.0], [0.0, 6.0, 8.0]])
    r = B.r_reg_b(v, v_ref=0.8, cap=10.0)
    assert torch.allclose(r, torch.tensor([1 - math.exp(-0.8), 0.0, -9.0]), atol=1e-6)
