"""Observations of the hand-object task: the hand in the object frame, the phase eta, and the
observation groups (policy (phi_b, phi_h, phi_ho), prior_body, prior_hand, targets_gt,
tguid_active) of ``HOIEnv`` (see its module docstring for phi_ho's layout)."""
from __future__ import annotations

import torch

from .. import hoi_terms as H
from ..rotations import heading_quat, quat_conj, quat_mul, quat_rotate, quat_rotate_inverse
from ..terms import ObsGroup
from .observations import body_features, goals_local, hand_features

# the observation groups as named pieces (``tasks.terms.ObsGroup``; ``HOIEnv.obs_layout`` gives the slices):
# phi_ho = (T_o (pose 9 + velocity 6), g_x, g_theta, g_c, g_xi, f, x_tab, eta), Sec. 4.2 / supp. A.3
PHI_HO = ("T_o", "g_x", "g_theta", "g_c", "g_xi", "f", "x_tab", "eta")


def observation_groups(decoupled: bool) -> dict:
    """{group: ObsGroup} of ``HOIEnv`` (policy (phi_b, phi_h, phi_ho), prior_body, prior_hand, targets_gt,
    tguid_active)."""
    return {"policy": ObsGroup("policy", ("phi_b", "phi_h") + PHI_HO),
            "prior_body": ObsGroup("prior_body", ("phi_b",) if decoupled else ("phi_b", "phi_h")),
            "prior_hand": ObsGroup("prior_hand", ("phi_h",)),
            "targets_gt": ObsGroup("targets_gt", ("targets",)),
            "tguid_active": ObsGroup("tguid_active", ("tguid_active",))}


def hand_in_object_frame(s: dict, hand_rows: torch.Tensor, hand_cols: torch.Tensor):
    """(hand body positions (W, J, 3), rotations (W, J, 4) world; the same in the object frame;
    per-hand-body hand-object force magnitudes f_h (W, J))."""
    pos, quat = s["body_pos"][:, hand_rows], s["body_quat"][:, hand_rows]
    op, oq = s["object_pos"], s["object_quat"]
    oqJ = oq.unsqueeze(1).expand(-1, pos.shape[1], 4)
    x_obj = quat_rotate_inverse(oqJ, pos - op.unsqueeze(1))
    q_obj = quat_mul(quat_conj(oqJ), quat)
    f_h = s["contact_hand_object"][:, hand_cols].norm(dim=-1)
    return pos, quat, x_obj, q_obj, f_h


def phase(s: dict, wrist: torch.Tensor, c: torch.Tensor, obj_start_z: torch.Tensor, pinned: bool, rw) -> torch.Tensor:
    """eta in [0, 1] (``hoi_terms.eta``); a pinned object counts as on the table."""
    on_table = s["contact_object_table"].norm(dim=-1) > rw.contact_force_threshold
    if pinned:
        on_table = torch.ones_like(on_table)
    d = (wrist - s["object_pos"]).norm(dim=-1)
    rise = s["object_pos"][:, 2] - obj_start_z
    return H.eta(d, c.amax(-1), on_table, rise, far=rw.eta_far, near=rw.eta_near, rise=rw.eta_rise,
                 n_states=rw.eta_states)


class HOIObservations:
    """Computes the observation groups and the current discriminator features from a state."""

    def __init__(self, bspec, hspec, hand_rows, hand_cols, decoupled: bool, dt: float, rw):
        self.bspec, self.hspec, self.hand_rows, self.hand_cols = bspec, hspec, hand_rows, hand_cols
        self.decoupled, self.dt, self.rw = decoupled, dt, rw
        self.groups = observation_groups(decoupled)

    def disc_features(self, pos, quat, prev_pos, prev_quat):
        """(phi_b^D or (phi_b^D, phi_h^D) without decoupling, phi_h^D) of the transition prev -> now."""
        _, d_b = body_features(pos, quat, prev_pos, prev_quat, self.bspec, self.dt)
        _, d_h = hand_features(pos, quat, prev_pos, prev_quat, self.hspec, self.dt)
        return (d_b if self.decoupled else torch.cat([d_b, d_h], -1)), d_h

    def compute(self, s: dict, prev_pos, prev_quat, cmd, guided: torch.Tensor, grasped: torch.Tensor,
                obj_start_z: torch.Tensor, pinned: bool) -> dict:
        """Observation groups + ``disc_b``/``disc_h`` (current phi^D) + ``eta`` + ``contact`` (W, J)."""
        pos, quat = s["body_pos"], s["body_quat"]
        phi_b, d_b = body_features(pos, quat, prev_pos, prev_quat, self.bspec, self.dt)
        phi_h, d_h = hand_features(pos, quat, prev_pos, prev_quat, self.hspec, self.dt)
        b, w = self.bspec.root, self.bspec.wrist
        rp, rq, wp = pos[:, b], quat[:, b], pos[:, w]
        hq = heading_quat(rq)
        hpos, hquat, _, _, f_h = hand_in_object_frame(s, self.hand_rows, self.hand_cols)
        J = hpos.shape[1]
        c = H.contacts(f_h, self.rw.contact_force_threshold)
        op, oq = s["object_pos"], s["object_quat"]
        oqJ = oq.unsqueeze(1).expand(-1, J, 4)
        hqJ = hq.unsqueeze(1).expand(-1, J, 4)
        x_bar_w = quat_rotate(oqJ, cmd.x_bar) + op.unsqueeze(1)
        q_bar_w = quat_mul(oqJ, cmd.q_bar)
        g_x = quat_rotate_inverse(hqJ, H.g_x(x_bar_w, hpos))
        g_th = H.g_theta(quat_mul(quat_conj(hqJ), q_bar_w), quat_mul(quat_conj(hqJ), hquat))
        tb, tw = cmd.targets()
        g_xi = H.g_xi(quat_rotate_inverse(hq, tb), quat_rotate_inverse(hq, rp),
                      quat_rotate_inverse(hq, tw - tb), quat_rotate_inverse(hq, wp - rp))
        forces = torch.cat([s["contact_body"][:, self.hand_rows], s["contact_object"].unsqueeze(1),
                            s["contact_table"].unsqueeze(1)], 1)
        f = quat_rotate_inverse(hq.unsqueeze(1).expand(-1, forces.shape[1], 4), forces)
        x_tab = H.point_box_distance(wp, cmd.table_centre, cmd.table_quat, cmd.table_half)
        eta_ = phase(s, wp, c, obj_start_z, pinned, self.rw)
        pieces = {"phi_b": phi_b, "phi_h": phi_h,
                  "T_o": H.object_pose_features(op, oq, s["object_lin_vel"], s["object_ang_vel"], rp, rq),
                  "g_x": g_x, "g_theta": g_th, "g_c": H.g_c(cmd.c_bar, c), "g_xi": g_xi, "f": f, "x_tab": x_tab,
                  "eta": eta_, "targets": goals_local(tb, tw, rp, rq),
                  "tguid_active": (guided & cmd.tgt_started).float().unsqueeze(-1)}
        out = {k: g.assemble(pieces) for k, g in self.groups.items()}
        grasped_now = grasped | (c.amax(-1) > 0)
        out.update({"disc_b": d_b if self.decoupled else torch.cat([d_b, d_h], -1), "disc_h": d_h,
                    "eta": eta_, "grasped": grasped_now})
        return out
