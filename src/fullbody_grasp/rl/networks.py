"""Discriminator and encoder sharing one trunk (paper Sec. 4.3: [1024, 1024, 512], separate heads).

The trunk reads the transition pair (phi^D(s), phi^D(s')) normalised by running statistics. The
discriminator head is one linear layer to a logit. The encoder head is one linear layer to the
latent size, normalised onto the unit sphere (the mean of ASE's von Mises-Fisher encoder); its
input is the trunk's output concatenated with an optional conditioning vector (the body prior's
root and wrist targets: q_b(z | phi_b(s), phi_b(s'), t_b, t_h)), so that the discriminator stays
unconditioned while the encoder sees the targets.
"""
from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F
from rsl_rl.modules import EmpiricalNormalization


def mlp_trunk(in_dim: int, hidden: list[int]) -> nn.Sequential:
    """Linear + ReLU for every hidden size (ReLU after every layer, paper Sec. 4.3)."""
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU()]
        in_dim = h
    return nn.Sequential(*layers)


class DiscEncoder(nn.Module):
    def __init__(self, disc_obs_dim: int, hidden: list[int], latent_dim: int, cond_dim: int = 0,
                 normalize_input: bool = True):
        super().__init__()
        if disc_obs_dim <= 0 or not hidden:
            raise ValueError(f"DiscEncoder: need disc_obs_dim > 0 and a non-empty trunk, got {disc_obs_dim}, {hidden}")
        self.normalizer = EmpiricalNormalization(disc_obs_dim) if normalize_input else nn.Identity()
        self.trunk = mlp_trunk(disc_obs_dim, hidden)
        self.disc_head = nn.Linear(hidden[-1], 1)
        self.enc_head = nn.Linear(hidden[-1] + cond_dim, latent_dim)
        self.cond_dim = cond_dim

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        return self.normalizer(x)

    def disc_logits_normalized(self, xn: torch.Tensor) -> torch.Tensor:
        """Logits (N,) from already-normalised inputs (the gradient penalty differentiates w.r.t. these)."""
        return self.disc_head(self.trunk(xn)).squeeze(-1)

    def disc_logits(self, x: torch.Tensor) -> torch.Tensor:
        return self.disc_logits_normalized(self.normalize(x))

    def enc(self, x: torch.Tensor, cond: torch.Tensor | None = None) -> torch.Tensor:
        """Encoder mean direction on the unit sphere (N, latent_dim)."""
        h = self.trunk(self.normalize(x))
        if self.cond_dim:
            if cond is None or cond.shape[-1] != self.cond_dim:
                raise ValueError(f"DiscEncoder.enc: expected a condition of size {self.cond_dim}")
            h = torch.cat([h, cond], dim=-1)
        return F.normalize(self.enc_head(h), dim=-1)

    def disc_weights(self) -> list[torch.Tensor]:
        """Every weight matrix the discriminator uses (trunk + logit head), for weight decay."""
        return [m.weight for m in self.trunk if isinstance(m, nn.Linear)] + [self.disc_head.weight]

    def update_normalization(self, x: torch.Tensor) -> None:
        if isinstance(self.normalizer, EmpiricalNormalization):
            self.normalizer.update(x)
