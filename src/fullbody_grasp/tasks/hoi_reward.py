"""The hand-object task reward r_T assembled from its terms, with the config's constants.

The environment fills one ``HOIRewardInputs`` per policy step (all tensors batched over worlds)
and logs every returned term separately.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from ..config.schema import HOIRewardConfig
from . import hoi as H


@dataclass
class HOIRewardInputs:
    x_bar: torch.Tensor        # (N, J, 3) target hand joint positions, object frame (wrist first)
    x: torch.Tensor            # (N, J, 3) current hand joint positions, object frame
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


def task_reward_terms(inp: HOIRewardInputs, cfg: HOIRewardConfig, dt: float) -> dict[str, torch.Tensor]:
    """Every term of r_T (supp. B) plus their sum under 'r_T'; ``dt`` is the policy step (s)."""
    c = H.contacts(inp.f_h, cfg.contact_force_threshold)
    terms = {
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
    terms["r_c"] = terms["r_c_mask"] + terms["r_c_force"] + terms["r_c_tab"]
    terms["r_T"] = H.r_T(terms["r_x"], terms["r_theta"], terms["r_c"], terms["r_xi"], terms["r_reg"])
    return terms
