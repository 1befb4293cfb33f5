"""The 20 parts of the synthetic neutral body (torso, head+neck, arms, palms, legs, feet, fingers).

Sizes are those of an average adult (torso 33 cm wide at the hips, thighs 15-17 cm across, upper
arms 10 cm, fingers 15-21 mm); rings/segments split the 10475-vertex budget with most resolution
on the hands (each finger gets 22 rings x 12 vertices: a grasp needs fingertip geometry).
"""
from __future__ import annotations

import numpy as np

from .parts import Part
from .skeleton import HAND, JOINT_INDEX as JI, finger_points, rest_joints

FINGERS = ["index", "middle", "pinky", "ring", "thumb"]


def _pts(*p) -> np.ndarray:
    return np.asarray(p, dtype=np.float64)


def body_parts() -> list[Part]:
    J = rest_joints()
    parts = [
        Part("torso", _pts((0, -0.47, 0.0), J[0], (0, -0.23, -0.01), (0, -0.10, 0.0), (0, 0.0, 0.01),
                           (0, 0.12, -0.01)),
             a=np.array([0.13, 0.165, 0.145, 0.15, 0.165, 0.14]),
             b=np.array([0.09, 0.105, 0.10, 0.105, 0.11, 0.075]),
             owners=[JI["pelvis"], JI["pelvis"], JI["spine1"], JI["spine2"], JI["spine3"]],
             ref=(1, 0, 0), rings=30, segments=40, cap0=0.05, cap1=0.05, blend=0.4),
        Part("head", _pts((0, 0.10, -0.02), J[JI["neck"]], (0, 0.24, 0.01), (0, 0.30, 0.01), (0, 0.36, 0.0)),
             a=np.array([0.06, 0.055, 0.07, 0.08, 0.07]), b=np.array([0.06, 0.055, 0.085, 0.095, 0.08]),
             owners=[JI["spine3"], JI["neck"], JI["head"], JI["head"]],
             ref=(1, 0, 0), rings=30, segments=32, cap0=0.02, cap1=0.05, blend=0.5),
    ]
    for side, sx in (("left", 1.0), ("right", -1.0)):
        def j(n):
            return JI[f"{side}_{n}"]
        w = J[j("wrist")]
        parts.append(Part(f"{side}_arm", np.stack([J[j("collar")], J[j("shoulder")], J[j("elbow")], w,
                                                   w + _pts(sx * 0.02, 0, 0)]),
                          a=np.array([0.05, 0.052, 0.040, 0.030, 0.028]),
                          b=np.array([0.045, 0.05, 0.036, 0.022, 0.02]),
                          owners=[j("collar"), j("shoulder"), j("elbow"), j("wrist")],
                          ref=(0, 0, 1), rings=44, segments=24, cap0=0.03, cap1=0.01))
        parts.append(Part(f"{side}_palm", np.stack([w + _pts(sx * -0.01, -0.002, 0), w + _pts(sx * 0.03, -0.002, 0),
                                                    w + _pts(sx * 0.088, 0.0, 0), w + _pts(sx * 0.098, 0.0, 0)]),
                          a=np.array([0.028, 0.045, 0.046, 0.044]), b=np.array([0.020, 0.016, 0.013, 0.012]),
                          owners=[j("wrist")] * 3, ref=(0, 0, 1), rings=14, segments=24, cap0=0.012, cap1=0.012))
        hip, knee, ankle = J[j("hip")], J[j("knee")], J[j("ankle")]
        parts.append(Part(f"{side}_leg", np.stack([hip + _pts(0, 0.05, 0), hip, knee, ankle, ankle + _pts(0, -0.03, 0)]),
                          a=np.array([0.075, 0.078, 0.052, 0.036, 0.034]), b=np.array([0.085, 0.085, 0.055, 0.04, 0.038]),
                          owners=[JI["pelvis"], j("hip"), j("knee"), j("ankle")],
                          ref=(1, 0, 0), rings=44, segments=24, cap0=0.03, cap1=0.02))
        x = ankle[0]
        parts.append(Part(f"{side}_foot", _pts((x, -1.27, -0.09), (x, -1.26, -0.05), (x + sx * 0.025, -1.275, 0.07),
                                               (x + sx * 0.03, -1.285, 0.12)),
                          a=np.array([0.03, 0.04, 0.048, 0.035]), b=np.array([0.03, 0.04, 0.022, 0.014]),
                          owners=[j("ankle"), j("ankle"), j("foot")], ref=(1, 0, 0),
                          rings=18, segments=20, cap0=0.03, cap1=0.014))
        for f in FINGERS:
            pts = finger_points(side, f, w)
            r = HAND[f][3]
            d = (pts[-1] - pts[0]) / np.linalg.norm(pts[-1] - pts[0])
            r_tip = 0.8 * r
            keys = np.stack([pts[0] - 0.012 * d, pts[0], pts[1], pts[2], pts[3] - r_tip * d])
            parts.append(Part(f"{side}_{f}", keys, a=r * np.array([1.05, 1.0, 0.92, 0.85, 0.8]),
                              b=0.88 * r * np.array([1.05, 1.0, 0.92, 0.85, 0.8]),
                              owners=[j("wrist"), j(f"{f}1"), j(f"{f}2"), j(f"{f}3")],
                              ref=(0, 1, 0) if f == "thumb" else (0, 0, 1),
                              rings=22, segments=12, cap0=0.006, cap1=r_tip, blend=0.5))
    return parts
