"""The hand-object task reward r_T as a term table (supp. B), its inputs and its terminations.

Every term of r_T is a pure function of ``tasks.hoi_terms`` registered here with the names of its
inputs (``tasks.terms.reward_term``); its weight and constants are its block of ``hoi.reward.terms``
in configs/base.yaml (the supplementary prints the plain sum: every weight 1.0; the block comments
give each constant's source). ``task_reward_terms`` runs the one loop (``tasks.terms.RewardTable``):
raw terms, ``weighted/<term>``, ``r_c`` (= r_c,mask + r_c,force + r_c,tab, unweighted, a log only) and
r_T = sum_k w_k term_k in the section's order. An ablation or a user drops a term with weight 0.

The env fills one ``HOIRewardInputs`` per policy step (all tensors batched over worlds);
``HOIRewardInputs.named`` adds the derived inputs (contacts c, the summed hand force, the shared
settings) under the names the terms take.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import torch

from ..config.schema import HOIRewardConfig
from . import hoi_terms as H
from .body_prior import fell
from .terms import RewardTable, reward_term, reward_terms, termination_term

ENV = "hoi"
WHERE = "hoi.reward.terms"

# --- r_T's terms, in the order of supp. B (configs/base.yaml lists their blocks in this order) ---------
reward_term(ENV, ("x_bar", "x", "as_printed"), source="supp. Position Reward")(H.r_x)
reward_term(ENV, ("q_bar", "q", "as_printed"), source="supp. Orientation Reward")(H.r_theta)
reward_term(ENV, ("c_bar", "c", "c_prev"), source="supp. Contact Reward")(H.r_c_mask)
reward_term(ENV, ("f_h", "c_bar", "c", "m_o"), source="supp. Contact Reward")(H.r_c_force)
reward_term(ENV, ("f_h_total", "f_tab", "contact_force_threshold"), source="supp. Contact Reward")(H.r_c_tab)
reward_term(ENV, ("t_b_target", "t_b", "t_h_target", "t_h", "n_success", "as_printed"),
            source="supp. Trajectory Reward")(H.r_xi)
reward_term(ENV, ("v_o", "t_h_history", "dt"), source="supp. Regularisation")(H.r_reg)
TERMS = tuple(reward_terms(ENV))   # the shipped terms (a user's registered later join when configured)


# --- terminations (the NaN guard and the time-out are the step skeleton's, ``base.TaskEnv``) -----------
termination_term(ENV, ("root_z", "fall_height"), source="chosen: prior_env.fall_height_m")(fell)   # the priors' fall


@termination_term(ENV, ("object_z", "object_start_z", "drop_height", "pinned"), source="chosen: hoi.drop_height_m")
def dropped(object_z: torch.Tensor, object_start_z: torch.Tensor, drop_height: float, pinned: bool) -> torch.Tensor:
    """A free object ``drop_height`` (m) below its start (never while pinned)."""
    return (object_z < object_start_z - drop_height) & (not pinned)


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
    t_h_history: torch.Tensor  # (N, K, 3) wrist positions, oldest first, K > terms.r_reg.order

    def named(self, cfg: HOIRewardConfig, dt: float) -> dict:
        """Every input a term may take: the fields, ``c`` (contacts, force > ``contact_force_threshold``),
        ``f_h_total`` (the summed hand force), ``dt`` (policy step, s), ``as_printed`` and
        ``contact_force_threshold`` (the shared settings of hoi.reward)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d.update(c=H.contacts(self.f_h, cfg.contact_force_threshold), f_h_total=self.f_h.sum(-1), dt=dt,
                 as_printed=cfg.kernel_as_printed, contact_force_threshold=cfg.contact_force_threshold)
        return d


def table_of(cfg: HOIRewardConfig) -> RewardTable:
    """r_T's table as ``hoi.reward.terms`` configures it."""
    return RewardTable(ENV, cfg.terms, WHERE)


def weights_of(cfg: HOIRewardConfig) -> dict[str, float]:
    """{term: weight} of ``hoi.reward.terms``."""
    return table_of(cfg).weights


def task_reward_terms(inp: HOIRewardInputs, cfg: HOIRewardConfig, dt: float,
                      table: Optional[RewardTable] = None) -> dict[str, torch.Tensor]:
    """Every raw term, ``r_c`` (unweighted r_c,mask + r_c,force + r_c,tab), ``weighted/<term>`` and their
    weighted sum ``r_T``, per world (N,); ``table`` (default: ``table_of(cfg)``) built once by the env."""
    table = table or table_of(cfg)
    r_T, raw, weighted = table.compute(inp.named(cfg, dt), torch.zeros_like(inp.m_o))
    out = dict(raw)
    if all(k in raw for k in ("r_c_mask", "r_c_force", "r_c_tab")):
        out["r_c"] = raw["r_c_mask"] + raw["r_c_force"] + raw["r_c_tab"]
    out.update({f"weighted/{k}": v for k, v in weighted.items()})
    out["r_T"] = r_T
    return out
