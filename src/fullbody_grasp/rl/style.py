"""The style reward of ASE's discriminators (paper Eq. 2 and Sec. 4.2's r_S), on discriminator logits.

Used by ASE training (``rl.ase``), the frozen discriminators of the hierarchical policy
(``rl.hierarchical.FrozenDiscriminator.style``) and r_HO (``compose.hierarchical_hoi``).
"""
from __future__ import annotations

import torch


def style_reward(logits: torch.Tensor, eps: float) -> torch.Tensor:
    """-log(max(1 - sigmoid(D), eps)) of discriminator logits (ASE's clamp eps = 1e-4)."""
    return -torch.log(torch.clamp(1.0 - torch.sigmoid(logits), min=eps))


def r_S(logits_b: torch.Tensor, logits_h: torch.Tensor, eps: float) -> torch.Tensor:
    """r_S = -log(1 - D_b) - log(1 - D_h) (SPEC decision 4)."""
    return style_reward(logits_b, eps) + style_reward(logits_h, eps)
