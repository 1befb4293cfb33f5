"""Body-prior task reward (supp. "Body-Prior Reward Function"): r_xi^b and r_reg^b, and the fall termination,
registered as the body priors' term table (``tasks.terms``; blocks: ``body_prior_reward.terms``).

The deltas use the shared band kernel (``tasks.band_kernel``, SPEC decision 8): Delta t =
clamp(|t^i - t| - beta, min=0), the printed min(|t^i - t|, beta) - beta with ``as_printed``.
"""
from __future__ import annotations

import torch

from .band_kernel import band_excess
from .terms import reward_term, reward_terms, termination_term

ENV = "body_prior"   # the term tables of the body prior and the full-body prior (body_prior_reward.terms)


def delta_t(target: torch.Tensor, current: torch.Tensor, beta: float, as_printed: bool = False) -> torch.Tensor:
    """Delta t = band_excess(||target - current||, beta), per world (N,)."""
    return band_excess(torch.linalg.norm(target - current, dim=-1), beta, as_printed)


@reward_term(ENV, ("t_b_target", "t_b", "t_h_target", "t_h", "as_printed"), name="r_xi",
             source="supp. Body-Prior Reward")
def r_xi_b(t_b_target: torch.Tensor, t_b: torch.Tensor, t_h_target: torch.Tensor, t_h: torch.Tensor,
           beta_b: float, beta_h: float, alpha_b: float, alpha_h: float, as_printed: bool = False) -> torch.Tensor:
    """r_xi^b = exp(-alpha_b Delta t_b) + exp(-alpha_h Delta t_h) (root and wrist target tracking)."""
    return (torch.exp(-alpha_b * delta_t(t_b_target, t_b, beta_b, as_printed))
            + torch.exp(-alpha_h * delta_t(t_h_target, t_h, beta_h, as_printed)))


@reward_term(ENV, ("v_wrist",), name="r_reg", source="supp. Body-Prior Reward; SPEC decision 1")
def r_reg_b(v_wrist: torch.Tensor, v_ref: float, cap: float) -> torch.Tensor:
    """r_reg^b = 1 - min(exp(||v_wrist|| - v_ref), cap), v_wrist the wrist's linear velocity (SPEC d.1)."""
    return 1.0 - torch.clamp(torch.exp(torch.linalg.norm(v_wrist, dim=-1) - v_ref), max=cap)


@termination_term(ENV, ("root_z", "fall_height"), source="chosen: prior_env.fall_height_m")
def fell(root_z: torch.Tensor, fall_height: float) -> torch.Tensor:
    """The root (pelvis) below ``fall_height`` (m): a fall."""
    return root_z < fall_height


TERMS = tuple(reward_terms(ENV))   # the shipped terms (a user's registered later join when configured)
