"""ASE's losses and rewards as pure functions (Peng et al. 2022, "ASE", Sec. 5 and its code defaults).

- style reward -log(max(1 - sigmoid(D), eps)) (in ``rl.style.style_reward``),
- encoder reward max(<q(s, s'), z>, 0): the vMF log-likelihood up to scale, clipped at 0,
- discriminator: binary cross-entropy (demo = 1, policy = 0), logit regularisation on the
  head's weights, gradient penalty on demo inputs, weight decay on all its weights,
- encoder: maximise <q, z>,
- diversity: (target - |mu(s, z) - mu(s, z')|^2 / ((1 - <z, z'>) / 2))^2 pushes actions apart in
  proportion to latent distance.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F


def sample_latents(n: int, dim: int, device=None, generator: torch.Generator | None = None) -> torch.Tensor:
    """z uniform on the unit sphere S^{dim-1}: normalised standard normal samples."""
    z = torch.randn(n, dim, device=device, generator=generator)
    return F.normalize(z, dim=-1)


def encoder_reward(enc_mean: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """max(<q, z>, 0) per sample."""
    return torch.clamp((enc_mean * z).sum(-1), min=0.0)


def encoder_loss(enc_mean: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """-mean <q, z>."""
    return -(enc_mean * z).sum(-1).mean()


def disc_bce(logits_demo: torch.Tensor, logits_policy: torch.Tensor) -> torch.Tensor:
    """0.5 (BCE(D(demo), 1) + BCE(D(policy), 0))."""
    return 0.5 * (F.binary_cross_entropy_with_logits(logits_demo, torch.ones_like(logits_demo))
                  + F.binary_cross_entropy_with_logits(logits_policy, torch.zeros_like(logits_policy)))


def gradient_penalty(logits_demo: torch.Tensor, demo_inputs: torch.Tensor) -> torch.Tensor:
    """mean over demo samples of ||d D / d x||^2 (x = the normalised demo input, requires_grad)."""
    (grad,) = torch.autograd.grad(logits_demo.sum(), demo_inputs, create_graph=True)
    return grad.pow(2).sum(-1).mean()


def sum_of_squares(weights: list[torch.Tensor]) -> torch.Tensor:
    return sum(w.pow(2).sum() for w in weights)


def disc_accuracy_t(logits_demo: torch.Tensor, logits_policy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Share of demo samples classified demo (logit > 0) and of policy samples classified policy (tensors)."""
    return (logits_demo > 0).float().mean(), (logits_policy < 0).float().mean()


def disc_accuracy(logits_demo: torch.Tensor, logits_policy: torch.Tensor) -> tuple[float, float]:
    """``disc_accuracy_t`` as Python floats."""
    a, b = disc_accuracy_t(logits_demo, logits_policy)
    return a.item(), b.item()


def diversity_loss(mu: torch.Tensor, mu_new: torch.Tensor, z: torch.Tensor, z_new: torch.Tensor,
                   target: float) -> torch.Tensor:
    """ASE diversity objective on action means clipped to [-1, 1]."""
    a_diff = (mu.clamp(-1, 1) - mu_new.clamp(-1, 1)).pow(2).mean(-1)
    z_diff = 0.5 * (1.0 - (z * z_new).sum(-1))
    return (target - a_diff / (z_diff + 1e-5)).pow(2).mean()
