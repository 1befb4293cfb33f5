"""The reward side of the HOI env: the per-step inputs of r_T's term table (``tasks.hoi_reward_table``,
``tasks.terms``) from a state, the commands and the contact/wrist history."""
from __future__ import annotations

import torch

from ..hoi_reward_table import HOIRewardInputs, task_reward_terms
from ..rotations import quat_rotate_inverse
from .hoi_observations import hand_in_object_frame


def reward_terms(s: dict, cmd, *, root: int, wrist: int, hand_rows, hand_cols, c_prev, hist, m_o, rw, dt,
                 tips=None, table=None) -> dict:
    """Every r_T term of state ``s`` against the commands' references/targets (per world), the
    weighted ones and r_T; plus ``_hist`` (the wrist history with this step) and ``_f_h``.
    ``tips`` (W, T, 3) the simulated fingertip points (world): they join the hand joints in r_x's
    x_all against ``cmd.tip_bar`` (supp. Position Reward; issue 24)."""
    pos = s["body_pos"]
    _, _, x_obj, q_obj, f_h = hand_in_object_frame(s, hand_rows, hand_cols)
    x_bar = cmd.x_bar
    if tips is not None:
        oq = s["object_quat"].unsqueeze(1).expand(-1, tips.shape[1], 4)
        tip_obj = quat_rotate_inverse(oq, tips - s["object_pos"].unsqueeze(1))
        x_obj, x_bar = torch.cat([x_obj, tip_obj], 1), torch.cat([x_bar, cmd.tip_bar], 1)
    tb, tw = cmd.targets()
    rp, wp = pos[:, root], pos[:, wrist]
    t_h = wp - rp
    h = torch.cat([hist[:, 1:], t_h.unsqueeze(1)], 1)
    inp = HOIRewardInputs(x_bar=x_bar, x=x_obj, q_bar=cmd.q_bar, q=q_obj, c_bar=cmd.c_bar, f_h=f_h,
                          c_prev=c_prev, m_o=m_o, f_tab=s["contact_table"].norm(dim=-1), t_b_target=tb, t_b=rp,
                          t_h_target=tw - tb, t_h=t_h, n_success=cmd.n_reached.float(), v_o=s["object_lin_vel"],
                          t_h_history=h)
    terms = task_reward_terms(inp, rw, dt, table)
    terms["_hist"], terms["_f_h"] = h, f_h
    return terms
