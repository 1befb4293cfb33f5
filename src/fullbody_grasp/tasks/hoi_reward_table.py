"""The hand-object task reward r_T as a weighted term table (supp. B), with the config's constants.

The environment fills one ``HOIRewardInputs`` per policy step (all tensors batched over worlds).
``term_values`` computes every term of ``TERMS``; ``weighted_sum`` is the one loop that multiplies
each by its weight (``hoi.reward.weights``; the supplementary prints the plain sum, so every weight
is 1.0 in configs/base.yaml) and adds them up. An ablation or a user drops a term with weight 0.
The env logs the raw term (``HOI/<term>``) and the weighted one (``HOI/weighted/<term>``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import torch

from ..config.schema import HOIRewardConfig
from . import hoi_terms as H

TERMS = ("r_x", "r_theta", "r_c_mask", "r_c_force", "r_c_tab", "r_xi", "r_reg")


@dataclass
class HOIRewardInputs:
    x_bar: torch.Tensor        # (N, J + T, 3) target hand joints (wrist first) and fingertip points, object frame
    x: torch.Tensor            # (N, J + T, 3) current hand joints and fingertip points, object frame
    q_bar: torch.Tensor        # (N, J, 4) target hand joint rotations (x, y, z, w)
    q: torch.Tensor            # (N, J, 4) current hand joint rotations
    c_bar: torch.Tensor        # (N, J) target contacts (0/1)
    f_h: torch.Tensor          # (N, J) per-joint hand-object force magnitude (N)
    c_prev: torch.Tensor       # (N, J) contacts of the previous step (0/1)
    m_o: torch.Tensor          # (N,) object mass (kg)
    f_tab: torch.Tensor        # (N,) net force magnitude on the table (N)
    t_b_target: torch.Tensor   # (N, 3) current root target
    t_b: torch.Tensor          # (N, 3) root position
    t_h_target: torch.Tensor   # (N, 3) current (root-relative) wrist target
    t_h: torch.Tensor          # (N, 3) root-relative wrist position
    n_success: torch.Tensor    # (N,) targets reached so far
    v_o: torch.Tensor          # (N, 3) object linear velocity
    t_h_history: torch.Tensor  # (N, K, 3) wrist positions, oldest first, K > hand_fd_order


def weights_of(cfg: HOIRewardConfig) -> dict[str, float]:
    """The weight of every term of ``TERMS`` (``hoi.reward.weights``); fails on a missing one."""
    w = dataclasses.asdict(cfg.weights) if dataclasses.is_dataclass(cfg.weights) else dict(cfg.weights)
    missing = [t for t in TERMS if t not in w]
    extra = [k for k in w if k not in TERMS]
    if missing or extra:
        raise ValueError(f"hoi.reward.weights: missing {missing}, unknown {extra}; give one weight per term of "
                         f"{list(TERMS)} in configs/base.yaml (0 drops a term)")
    return {t: float(w[t]) for t in TERMS}


def term_values(inp: HOIRewardInputs, cfg: HOIRewardConfig, dt: float) -> dict[str, torch.Tensor]:
    """Every (unweighted) term of ``TERMS``, per world (N,); ``dt`` is the policy step (s)."""
    c = H.contacts(inp.f_h, cfg.contact_force_threshold)
    return {
        "r_x": H.r_x(inp.x_bar, inp.x, cfg.beta_x, cfg.r_x_w_all, cfg.r_x_alpha_all, cfg.r_x_alpha_wrist,
                     cfg.kernel_as_printed),
        "r_theta": H.r_theta(inp.q_bar, inp.q, cfg.beta_theta, cfg.r_theta_alpha, cfg.kernel_as_printed),
        "r_c_mask": H.r_c_mask(inp.c_bar, c, inp.c_prev, cfg.c_mask_alpha),
        "r_c_force": H.r_c_force(inp.f_h, inp.c_bar, c, inp.m_o, cfg.beta_c, cfg.force_alpha),
        "r_c_tab": H.r_c_tab(inp.f_h.sum(-1), inp.f_tab, cfg.contact_force_threshold),
        "r_xi": H.r_xi(inp.t_b_target, inp.t_b, inp.t_h_target, inp.t_h, inp.n_success, beta_b=cfg.beta_b,
                       beta_h=cfg.beta_h, alpha_b=cfg.alpha_b, alpha_h=cfg.alpha_h, alpha_s=cfg.alpha_s,
                       as_printed=cfg.kernel_as_printed),
        "r_reg": H.r_reg(inp.v_o, inp.t_h_history, dt, cfg.hand_fd_order),
    }


def weighted_sum(terms: dict[str, torch.Tensor], weights: dict[str, float]):
    """(sum_k w_k term_k, {k: w_k term_k}) over ``TERMS``: the one place terms are combined."""
    weighted, total = {}, None
    for name in TERMS:
        weighted[name] = weights[name] * terms[name]
        total = weighted[name] if total is None else total + weighted[name]
    return total, weighted


def task_reward_terms(inp: HOIRewardInputs, cfg: HOIRewardConfig, dt: float) -> dict[str, torch.Tensor]:
    """Every raw term, ``r_c`` (= r_c,mask + r_c,force + r_c,tab, unweighted), ``weighted/<term>`` and
    their weighted sum under ``r_T``."""
    terms = term_values(inp, cfg, dt)
    r_T, weighted = weighted_sum(terms, weights_of(cfg))
    out = dict(terms)
    out["r_c"] = terms["r_c_mask"] + terms["r_c_force"] + terms["r_c_tab"]
    out.update({f"weighted/{k}": v for k, v in weighted.items()})
    out["r_T"] = r_T
    return out
