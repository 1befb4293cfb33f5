"""Body-prior task reward (supp. "Body-Prior Reward Function"): r_xi^b and r_reg^b.

The printed deltas, Delta t = min(|t^i - t|, beta) - beta, lie in [-beta, 0]: the reward
exp(-alpha Delta t) is 1 beyond distance beta and rises to exp(alpha beta) at the target. We
implement them exactly as printed.
"""
from __future__ import annotations

import torch


def delta_t(target: torch.Tensor, current: torch.Tensor, beta: float) -> torch.Tensor:
    """Delta t = min(||target - current||, beta) - beta, per world (N,)."""
    return torch.clamp(torch.linalg.norm(target - current, dim=-1), max=beta) - beta


def r_xi_b(t_b_target: torch.Tensor, t_b: torch.Tensor, t_h_target: torch.Tensor, t_h: torch.Tensor,
           beta_b: float, beta_h: float, alpha_b: float, alpha_h: float) -> torch.Tensor:
    """r_xi^b = exp(-alpha_b Delta t_b) + exp(-alpha_h Delta t_h) (root and wrist target tracking)."""
    return (torch.exp(-alpha_b * delta_t(t_b_target, t_b, beta_b))
            + torch.exp(-alpha_h * delta_t(t_h_target, t_h, beta_h)))


def r_reg_b(v_wrist: torch.Tensor, v_ref: float, cap: float) -> torch.Tensor:
    """r_reg^b = 1 - min(exp(||v_wrist|| - v_ref), cap), v_wrist the wrist's linear velocity (SPEC d.1)."""
    return 1.0 - torch.clamp(torch.exp(torch.linalg.norm(v_wrist, dim=-1) - v_ref), max=cap)
