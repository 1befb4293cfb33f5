"""PD gains of the hinges (the paper gives no k_p, k_d; SPEC decision 3).

Three rules (``humanoid.pd_gain_mode``):

* ``gravity`` (default): each hinge is stiff enough to hold the weight of the subtree it drives.
  With M the subtree's mass and r the distance from the joint to the subtree's centre of mass
  (rest pose), the largest gravity torque the hinge can see is M g r; the static sag under it is
  at most ``humanoid.pd_sag_rad`` when

      kp = max(I w^2, M g r / sag),    kd = 2 zeta sqrt(kp I),

  with I the subtree's inertia about the hinge axis plus the armature (kd gives the damping
  ratio zeta for that kp) and w = ``pd_omega_body`` / ``pd_omega_hand`` a floor for light
  distal joints (the fingers: their grip, not their weight, sets the gain). A chain of n joints
  under the worst-case load then sags by at most sag x (sum of the levers to the point); with
  sag = 0.005 rad the reaching wrist stays within ~1 cm (tests/humanoid/test_humanoid_hold.py).
* ``natural_frequency``: kp = I w^2, kd = 2 zeta I w: the same response time everywhere; this
  ignores the gravity load and is far too soft for a human arm (NOTES.md: shoulder 8 N m/rad
  against ~9 N m of gravity torque, the wrist sags 8-28 cm in 0.5 s).
* ``fixed``: ``kp_body/kd_body/kp_hand/kd_hand`` (ProtoMotions-like values, NOTES.md).
"""
from __future__ import annotations

import numpy as np

GRAVITY = 9.81
MODES = ("gravity", "natural_frequency", "fixed")


def descendants(bodies, root: int) -> set:
    """Indices of body ``root`` and all bodies below it."""
    desc = {root}
    changed = True
    while changed:
        changed = False
        for i, b in enumerate(bodies):
            if b.parent in desc and i not in desc:
                desc.add(i)
                changed = True
    return desc


def subtree_inertia_about(bodies, root: int, point: np.ndarray) -> np.ndarray:
    """(3, 3) inertia of body ``root`` and all its descendants about ``point`` (rest pose,
    SMPL-X canonical frame), by the parallel-axis theorem on every body's com."""
    I = np.zeros((3, 3))
    for i in descendants(bodies, root):
        b = bodies[i]
        r = b.joint_pos + b.com - point
        I += b.inertia + b.mass * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return I


def subtree_load(bodies, root: int) -> tuple[float, float]:
    """(mass, distance from the joint of ``root`` to the subtree's centre of mass), rest pose."""
    desc = descendants(bodies, root)
    m = sum(bodies[i].mass for i in desc)
    c = sum(bodies[i].mass * (bodies[i].joint_pos + bodies[i].com) for i in desc) / m
    return float(m), float(np.linalg.norm(c - bodies[root].joint_pos))


def natural_frequency_gains(inertia_axis: float, armature: float, omega: float, zeta: float) -> tuple[float, float]:
    """(kp, kd) = ((I + armature) w^2, 2 zeta (I + armature) w)."""
    I = inertia_axis + armature
    return I * omega * omega, 2.0 * zeta * I * omega


def gravity_gains(inertia_axis: float, armature: float, mass: float, lever: float, sag: float,
                  omega: float, zeta: float) -> tuple[float, float]:
    """(kp, kd) = (max(I w^2, M g r / sag), 2 zeta sqrt(kp I)), I = inertia + armature."""
    if sag <= 0:
        raise ValueError(f"humanoid.pd_sag_rad = {sag}: must be > 0 (the static sag allowed under the subtree's weight)")
    I = inertia_axis + armature
    kp = max(I * omega * omega, mass * GRAVITY * lever / sag)
    return kp, 2.0 * zeta * float(np.sqrt(kp * I))


def hinge_gains(bodies, index: int, is_hand: bool, hc) -> list[tuple[float, float, float]]:
    """[(kp, kd, armature)] for the x, y, z hinges of body ``index`` under config ``hc``."""
    arm = hc.armature_hand if is_hand else hc.armature_body
    if hc.pd_gain_mode not in MODES:
        raise ValueError(f"humanoid.pd_gain_mode = '{hc.pd_gain_mode}': use one of {', '.join(MODES)}")
    if hc.pd_gain_mode == "fixed":
        kp, kd = (hc.kp_hand, hc.kd_hand) if is_hand else (hc.kp_body, hc.kd_body)
        return [(kp, kd, arm)] * 3
    omega = hc.pd_omega_hand if is_hand else hc.pd_omega_body
    I = subtree_inertia_about(bodies, index, bodies[index].joint_pos)
    if hc.pd_gain_mode == "natural_frequency":
        return [natural_frequency_gains(float(I[k, k]), arm, omega, hc.pd_zeta) + (arm,) for k in range(3)]
    mass, lever = subtree_load(bodies, index)
    return [gravity_gains(float(I[k, k]), arm, mass, lever, hc.pd_sag_rad, omega, hc.pd_zeta) + (arm,)
            for k in range(3)]
