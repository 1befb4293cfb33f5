"""PD gains of the hinges from a natural frequency and a damping ratio.

The paper gives no k_p, k_d. A hinge driving the rigid subtree beyond it, of moment of inertia
I about the hinge axis (rest pose, plus the joint's armature), under tau = kp (theta_hat - theta)
- kd theta_dot behaves as a second-order system with natural frequency w = sqrt(kp / I) and
damping ratio zeta = kd / (2 sqrt(kp I)). Choosing w and zeta per group gives

    kp = I w^2,    kd = 2 zeta I w,

so every joint has the same response time (about 4 / (zeta w) to settle) whatever it moves: a
hip swinging a 12 kg leg gets ~900 N m/rad, an elbow ~25, a fingertip mostly its armature's. This
is close to ProtoMotions' hand-set SMPL-X gains for the legs (800) and softer at the arms.
``humanoid.pd_gain_mode: fixed`` uses ``kp_body/kd_body/kp_hand/kd_hand`` instead.
"""
from __future__ import annotations

import numpy as np


def subtree_inertia_about(bodies, root: int, point: np.ndarray) -> np.ndarray:
    """(3, 3) inertia of body ``root`` and all its descendants about ``point`` (rest pose,
    SMPL-X canonical frame), by the parallel-axis theorem on every body's com."""
    desc = {root}
    changed = True
    while changed:
        changed = False
        for i, b in enumerate(bodies):
            if b.parent in desc and i not in desc:
                desc.add(i)
                changed = True
    I = np.zeros((3, 3))
    for i in desc:
        b = bodies[i]
        r = b.joint_pos + b.com - point
        I += b.inertia + b.mass * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    return I


def natural_frequency_gains(inertia_axis: float, armature: float, omega: float, zeta: float) -> tuple[float, float]:
    """(kp, kd) = ((I + armature) w^2, 2 zeta (I + armature) w)."""
    I = inertia_axis + armature
    return I * omega * omega, 2.0 * zeta * I * omega


def hinge_gains(bodies, index: int, is_hand: bool, hc) -> list[tuple[float, float, float]]:
    """[(kp, kd, armature)] for the x, y, z hinges of body ``index`` under config ``hc``."""
    arm = hc.armature_hand if is_hand else hc.armature_body
    if hc.pd_gain_mode == "fixed":
        kp, kd = (hc.kp_hand, hc.kd_hand) if is_hand else (hc.kp_body, hc.kd_body)
        return [(kp, kd, arm)] * 3
    if hc.pd_gain_mode != "natural_frequency":
        raise ValueError(f"humanoid.pd_gain_mode = '{hc.pd_gain_mode}': use 'natural_frequency' or 'fixed'")
    omega = hc.pd_omega_hand if is_hand else hc.pd_omega_body
    I = subtree_inertia_about(bodies, index, bodies[index].joint_pos)
    return [natural_frequency_gains(float(I[k, k]), arm, omega, hc.pd_zeta) + (arm,) for k in range(3)]
