"""From body world poses to the priors' features: phi_h / phi_h^D and phi_b / phi_b^D.

One code path for simulated and reference states: both are lists of body world poses (positions
(N, B, 3), quaternions (N, B, 4)); a feature of state s uses s and its predecessor (the rates are
backward differences over one policy step, ``tasks.features.sixd_rate``), so a demo pair
(phi(f), phi(f+1)) from the motion library and a simulated pair (phi(s), phi(s')) are computed
by exactly the same functions.

Body sets (names from the scene / MJCF; indices into the body axis):
* hand: the paper's 16 hand joints, the wrist (``cfg.sim.hand_root_body``) and the 15 finger
  bodies below it; theta_h (16 x 6) = their parent-relative rotations (the wrist's relative to its
  parent, the forearm/elbow or, in the detached hand, the fixed anchor at the forearm's rest frame:
  the same quantity, body rest quats being identity; what the paper excludes is the *global* wrist
  orientation), theta_h_dot their rates, x_h (16 x 3) the joints' wrist-frame positions (the
  wrist's own is 0, kept for the paper's 16 x 3 layout), x_h^D = the fingertip joints'
  (``prior_env.hand_tip_bodies``). The wrist's hinges are in the hand prior's action space, so its
  observation must include them (docs/decisions.md, "Priors").
* body: every non-root body that is not a finger (SMPL-X joints 1-21, both wrists included);
  theta_b root(heading)-relative rotations, x_b / x_b_dot root-relative positions / velocities,
  h_b root height, t_b_dot root velocity in the heading frame; the discriminator uses
  parent-relative rotations and the key joints ``prior_env.body_key_bodies``.
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from .. import features as F


def _idx(names: list[str], wanted: list[str], what: str) -> torch.Tensor:
    missing = [n for n in wanted if n not in names]
    if missing:
        raise ValueError(f"{what}: bodies {missing} are not in the humanoid (bodies: {names}); "
                         "check configs/base.yaml prior_env.* / sim.hand_root_body")
    return torch.tensor([names.index(n) for n in wanted], dtype=torch.long)


@dataclass
class HandSpec:
    wrist: int
    fingers: torch.Tensor         # (15,) finger bodies
    finger_parents: torch.Tensor  # (15,)
    tips: torch.Tensor            # (5,)
    joints: torch.Tensor          # (16,) theta_h / x_h joints: the wrist, then the fingers
    joint_parents: torch.Tensor   # (16,)

    @staticmethod
    def build(body_names: list[str], hand_names: list[str], parent_of, wrist: str, tips: list[str], device):
        if wrist not in body_names:
            raise ValueError(f"hand root body '{wrist}' (sim.hand_root_body) not among {body_names}")
        fingers = [n for n in hand_names if n != wrist]
        wp = parent_of(wrist)
        if wp is None or wp not in body_names:
            raise ValueError(f"hand root body '{wrist}' has no parent body in the scene (got {wp!r}): theta_h "
                             "needs the wrist's parent-relative rotation; build the hand-only scene with its anchor")
        joints = [wrist] + fingers
        return HandSpec(body_names.index(wrist), _idx(body_names, fingers, "hand fingers").to(device),
                        _idx(body_names, [parent_of(n) for n in fingers], "finger parents").to(device),
                        _idx(body_names, tips, "prior_env.hand_tip_bodies").to(device),
                        _idx(body_names, joints, "hand joints").to(device),
                        _idx(body_names, [parent_of(n) for n in joints], "hand joint parents").to(device))


@dataclass
class BodySpec:
    root: int
    wrist: int
    joints: torch.Tensor          # (J,) non-root, non-finger bodies
    parents: torch.Tensor         # (J,)
    keys: torch.Tensor            # (10,)

    @staticmethod
    def build(body_names: list[str], hand_names: list[str], parent_of, root: str, wrist: str, keys: list[str],
              device):
        if root not in body_names:
            raise ValueError(f"root body '{root}' (prior_env.root_body) not among {body_names}")
        joints = [n for n in body_names if n != root and (n not in hand_names or n == wrist)]
        return BodySpec(body_names.index(root), body_names.index(wrist),
                        _idx(body_names, joints, "body joints").to(device),
                        _idx(body_names, [parent_of(n) for n in joints], "body parents").to(device),
                        _idx(body_names, keys, "prior_env.body_key_bodies").to(device))


def hand_features(pos, quat, prev_pos, prev_quat, spec: HandSpec, dt: float):
    """(phi_h (N, D), phi_h^D (N, D_D)) of states (pos, quat) with predecessors (prev_pos, prev_quat)."""
    th = F.local_rotations(quat[:, spec.joints], quat[:, spec.joint_parents])
    th_prev = F.local_rotations(prev_quat[:, spec.joints], prev_quat[:, spec.joint_parents])
    th_dot = F.sixd_rate(th, th_prev, dt)
    wp, wq = pos[:, spec.wrist], quat[:, spec.wrist]
    x_h = F.wrist_relative(pos[:, spec.joints], wp, wq)
    x_tips = F.wrist_relative(pos[:, spec.tips], wp, wq)
    return F.phi_h(th, th_dot, x_h), F.phi_h_D(th, th_dot, x_tips)


def body_features(pos, quat, prev_pos, prev_quat, spec: BodySpec, dt: float):
    """(phi_b (N, D), phi_b^D (N, D_D)) of states with predecessors (see module docstring)."""
    rp, rq = pos[:, spec.root], quat[:, spec.root]
    th = F.root_relative_rotations(quat[:, spec.joints], rq)
    th_prev = F.root_relative_rotations(prev_quat[:, spec.joints], prev_quat[:, spec.root])
    x_b = F.root_relative(pos[:, spec.joints], rq, rp)
    x_b_dot = F.root_relative((pos[:, spec.joints] - prev_pos[:, spec.joints]) / dt, rq)
    h_b = rp[:, 2]
    t_b_dot = F.root_relative(((rp - prev_pos[:, spec.root]) / dt).unsqueeze(1), rq).squeeze(1)
    phi = F.phi_b(th, F.sixd_rate(th, th_prev, dt), x_b, x_b_dot, h_b, t_b_dot)
    loc = F.local_rotations(quat[:, spec.joints], quat[:, spec.parents])
    loc_prev = F.local_rotations(prev_quat[:, spec.joints], prev_quat[:, spec.parents])
    x_key = F.root_relative(pos[:, spec.keys], rq, rp)
    phi_D = F.phi_b_D(loc, F.sixd_rate(loc, loc_prev, dt), x_key, h_b, t_b_dot)
    return phi, phi_D


def goals_local(root_target: torch.Tensor, wrist_target: torch.Tensor, root_pos: torch.Tensor,
                root_quat: torch.Tensor) -> torch.Tensor:
    """(t_b, t_h) targets as the policy and encoder see them: offsets from the root in the root's
    heading frame, flattened (N, 6) (translation/yaw invariant like phi_b)."""
    t = torch.stack([root_target, wrist_target], 1)
    return F.root_relative(t, root_quat, root_pos).reshape(-1, 6)
