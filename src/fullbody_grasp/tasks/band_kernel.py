"""The distance kernel shared by every tracking reward (r_xi^b, r_x, r_theta, r_xi).

The supplementary prints Delta = min(d, beta) - beta inside exp(-alpha Delta). Taken literally
that is exactly 0 for every d >= beta, so the reward is constant outside a 1 cm / 0.1 rad band
and carries no gradient during the approach (a policy trained on it learns to stand still:
SPEC decision 8). The reading that serves the stated purpose (beta a tolerance band) is
Delta = max(d, beta) - beta = clamp(d - beta, min=0): full reward inside the band, exponential
decay outside. ``as_printed=True`` selects the literal form, so a run can show the difference.
"""
from __future__ import annotations

import torch


def band_excess(d: torch.Tensor, beta: float, as_printed: bool = False) -> torch.Tensor:
    """Delta(d) = clamp(d - beta, min=0) (default) or the printed min(d, beta) - beta."""
    if as_printed:
        return torch.clamp(d, max=beta) - beta
    return torch.clamp(d - beta, min=0.0)


def band_reward(d: torch.Tensor, beta: float, alpha: float, as_printed: bool = False) -> torch.Tensor:
    """exp(-alpha Delta(d)): 1 inside the band, decaying with the distance beyond it."""
    return torch.exp(-alpha * band_excess(d, beta, as_printed))
