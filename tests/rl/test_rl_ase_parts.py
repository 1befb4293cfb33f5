import math

import torch

from fullbody_grasp.rl import ase_losses as L
from fullbody_grasp.rl.buffers import RingBuffer
from fullbody_grasp.rl.networks import DiscEncoder

torch.set_num_threads(1)


def test_latents_on_unit_sphere():
    z = L.sample_latents(100, 64, generator=torch.Generator().manual_seed(0))
    assert torch.allclose(z.norm(dim=-1), torch.ones(100), atol=1e-6)


def test_encoder_reward_and_loss_hand_computed():
    q = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    z = torch.tensor([[0.6, 0.8], [0.0, -1.0]])
    assert torch.allclose(L.encoder_reward(q, z), torch.tensor([0.6, 0.0]))  # max(<q,z>, 0)
    assert abs(L.encoder_loss(q, z).item() - (-(0.6 - 1.0) / 2)) < 1e-6


def test_disc_bce_accuracy_and_gradient_penalty():
    zero = torch.zeros(4)
    assert abs(L.disc_bce(zero, zero).item() - math.log(2.0)) < 1e-6
    acc_d, acc_p = L.disc_accuracy(torch.tensor([1.0, -1.0]), torch.tensor([-1.0, -2.0]))
    assert (acc_d, acc_p) == (0.5, 1.0)
    # linear discriminator D(x) = w.x: grad = w, penalty = |w|^2 = 1 + 4 + 4
    w = torch.tensor([1.0, 2.0, -2.0])
    x = torch.randn(5, 3).requires_grad_(True)
    assert abs(L.gradient_penalty(x @ w, x).item() - 9.0) < 1e-5
    assert L.sum_of_squares([w, w]).item() == 18.0


def test_diversity_loss_hand_computed():
    mu = torch.tensor([[0.0, 0.0]])
    mu_new = torch.tensor([[0.5, 0.5]])           # a_diff = 0.25
    z = torch.tensor([[1.0, 0.0]])
    z_new = torch.tensor([[0.0, 1.0]])            # z_diff = 0.5
    expected = (1.0 - 0.25 / (0.5 + 1e-5)) ** 2
    assert abs(L.diversity_loss(mu, mu_new, z, z_new, 1.0).item() - expected) < 1e-6


def test_ring_buffer_keeps_newest():
    b = RingBuffer(4, 1)
    b.push(torch.arange(6.0).reshape(6, 1))
    assert b.size == 4 and sorted(b.data.squeeze(-1).tolist()) == [2.0, 3.0, 4.0, 5.0]
    b.push(torch.tensor([[9.0]]))
    assert 2.0 not in b.data.squeeze(-1).tolist()
    assert set(b.sample(50, torch.Generator().manual_seed(0)).squeeze(-1).tolist()) <= {3.0, 4.0, 5.0, 9.0}


def test_disc_encoder_shapes_and_conditioning():
    net = DiscEncoder(8, [16, 16, 8], latent_dim=4, cond_dim=6)
    x = torch.randn(10, 8)
    assert net.disc_logits(x).shape == (10,)
    q = net.enc(x, torch.randn(10, 6))
    assert torch.allclose(q.norm(dim=-1), torch.ones(10), atol=1e-5)
    # shared trunk: the discriminator's and encoder's first layers are the same module
    assert len(net.disc_weights()) == 4
    try:
        net.enc(x)
        raise AssertionError("missing condition not detected")
    except ValueError:
        pass
