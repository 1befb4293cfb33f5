"""The SMPL-X skeleton: joint names, kinematic tree, and the synthetic body's rest geometry.

Frame and units are SMPL-X's: metres, y up, the body faces +z, its left side is +x; the rest pose
is the T-pose with palms down (thumbs pointing forward). The rest joint positions below are a
plausible adult neutral body of about 1.70 m, close to SMPL-X's neutral template (pelvis about
0.35 m below the origin, soles at about -1.30 m, crown at about +0.40 m). They only shape the
*synthetic* stand-in; a real SMPLX_NEUTRAL.npz brings its own template.
"""
from __future__ import annotations

import numpy as np

NUM_JOINTS = 55
NUM_VERTICES = 10475
NUM_FACES = 20908
NUM_BETAS = 300
NUM_EXPRESSION = 100
NUM_POSE_BASIS = (NUM_JOINTS - 1) * 9  # 486 pose-corrective features (R - I of every non-root joint)
NUM_LANDMARKS = 51
NUM_DYNAMIC_LANDMARKS = (79, 17)

_FINGERS = ["index", "middle", "pinky", "ring", "thumb"]  # SMPL-X order of the hand joints
JOINT_NAMES = (
    ["pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2", "left_ankle",
     "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar", "right_collar", "head",
     "left_shoulder", "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "jaw",
     "left_eye_smplhf", "right_eye_smplhf"]
    + [f"left_{f}{k}" for f in _FINGERS for k in (1, 2, 3)]
    + [f"right_{f}{k}" for f in _FINGERS for k in (1, 2, 3)]
)
PARENTS = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 15, 15, 15,
                    20, 25, 26, 20, 28, 29, 20, 31, 32, 20, 34, 35, 20, 37, 38,
                    21, 40, 41, 21, 43, 44, 21, 46, 47, 21, 49, 50, 21, 52, 53], dtype=np.int64)
JOINT_INDEX = {n: i for i, n in enumerate(JOINT_NAMES)}

# smplx's fixed vertex ids (smplx/vertex_ids.py, 'smplx'): used as extra joints
VERTEX_IDS = {
    "nose": 9120, "reye": 9929, "leye": 9448, "rear": 616, "lear": 6,
    "rthumb": 8079, "rindex": 7669, "rmiddle": 7794, "rring": 7905, "rpinky": 8022,
    "lthumb": 5361, "lindex": 4933, "lmiddle": 5058, "lring": 5169, "lpinky": 5286,
    "LBigToe": 5770, "LSmallToe": 5780, "LHeel": 8846, "RBigToe": 8463, "RSmallToe": 8474, "RHeel": 8635,
}

# Rest positions of the left-side and central joints (right side = mirror in x).
_LEFT_AND_CENTRE = {
    "pelvis": (0.0, -0.35, 0.01), "left_hip": (0.065, -0.44, -0.01), "spine1": (0.0, -0.23, -0.02),
    "left_knee": (0.10, -0.82, -0.01), "spine2": (0.0, -0.10, -0.005), "left_ankle": (0.085, -1.22, -0.05),
    "spine3": (0.0, 0.0, 0.02), "left_foot": (0.11, -1.28, 0.07), "neck": (0.0, 0.16, -0.02),
    "left_collar": (0.07, 0.07, -0.01), "head": (0.0, 0.25, 0.0), "left_shoulder": (0.17, 0.10, -0.02),
    "left_elbow": (0.43, 0.08, -0.03), "left_wrist": (0.68, 0.08, -0.02), "jaw": (0.0, 0.22, 0.03),
    "left_eye_smplhf": (0.032, 0.30, 0.075),
}

# Left hand in the wrist's frame (fingers along +x, palm faces -y, thumb towards +z):
# MCP (or thumb CMC) offset, unit direction, three segment lengths (joint 1->2->3->tip), radius.
HAND = {
    "index": ((0.095, 0.004, 0.030), (1.0, 0.0, 0.05), (0.040, 0.024, 0.021), 0.0090),
    "middle": ((0.100, 0.004, 0.008), (1.0, 0.0, 0.0), (0.045, 0.028, 0.022), 0.0093),
    "ring": ((0.093, 0.003, -0.013), (1.0, 0.0, -0.06), (0.042, 0.026, 0.021), 0.0088),
    "pinky": ((0.082, 0.000, -0.032), (1.0, 0.0, -0.14), (0.032, 0.020, 0.019), 0.0078),
    "thumb": ((0.022, -0.012, 0.024), (0.62, -0.22, 0.75), (0.040, 0.032, 0.026), 0.0105),
}


def _mirror(p) -> np.ndarray:
    return np.array([-p[0], p[1], p[2]], dtype=np.float64)


def finger_points(side: str, finger: str, wrist: np.ndarray) -> np.ndarray:
    """(4, 3): the finger's three joints and its tip, in the T-pose."""
    off, d, lengths, _ = HAND[finger]
    off, d = np.asarray(off, float), np.asarray(d, float) / np.linalg.norm(d)
    if side == "right":
        off, d = _mirror(off), _mirror(d)
    pts = [wrist + off]
    for seg in lengths:
        pts.append(pts[-1] + seg * d)
    return np.stack(pts)


def rest_joints() -> np.ndarray:
    """(55, 3) rest joint positions of the synthetic neutral body (T-pose, metres)."""
    J = np.zeros((NUM_JOINTS, 3))
    for name, p in _LEFT_AND_CENTRE.items():
        J[JOINT_INDEX[name]] = p
        if name.startswith("left_"):
            J[JOINT_INDEX["right_" + name[5:]]] = _mirror(p)
    for side in ("left", "right"):
        wrist = J[JOINT_INDEX[f"{side}_wrist"]]
        for f in _FINGERS:
            pts = finger_points(side, f, wrist)
            for k in range(3):
                J[JOINT_INDEX[f"{side}_{f}{k + 1}"]] = pts[k]
    return J


def children(parents: np.ndarray = PARENTS) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {i: [] for i in range(len(parents))}
    for j, p in enumerate(parents):
        if p >= 0:
            out[int(p)].append(j)
    return out
