"""Shape/expression directions, pose correctives, hand PCA and face landmarks of the synthetic model.

See ``synthetic`` for what each array means; the magnitudes are chosen to resemble SMPL-X's
(a unit of the first beta moves vertices by centimetres, later betas by millimetres).
"""
from __future__ import annotations

import numpy as np

from .skeleton import (JOINT_INDEX as JI, NUM_BETAS, NUM_DYNAMIC_LANDMARKS, NUM_EXPRESSION, NUM_JOINTS,
                       NUM_LANDMARKS, NUM_POSE_BASIS, PARENTS)
from .skeleton import HAND

POSE_BULGE_M = 0.01          # outward bulge at 90 deg flexion x 1/(1-cos 90) (pose correctives)
HAND_MEAN_CURL_RAD = 0.15    # relaxed curl of every finger joint in the hand mean
THUMB_PCA_WEIGHT = 0.7       # the thumb's share in the grasp component
THUMB_OPPOSITION_TARGET = (0.10, -0.05, 0.0)  # wrist frame (left hand): curled fingertips
BUMP_CUTOFF_SIGMA = 3.0      # random shape bumps are cut to zero beyond 3 sigma
_HAND_ORDER = ["index", "middle", "pinky", "ring", "thumb"]


def _bumps(v: np.ndarray, mask: np.ndarray, rng, n: int, amp: float, sigma: tuple) -> np.ndarray:
    """(V, 3) smooth random field: sum of n Gaussian bumps centred on masked vertices."""
    out = np.zeros_like(v)
    idx = np.flatnonzero(mask)
    for _ in range(n):
        c = v[rng.choice(idx)]
        s = rng.uniform(*sigma)
        d = rng.normal(size=3)
        r2 = np.sum((v - c) ** 2, axis=1) / (s * s)
        g = np.where(r2 < BUMP_CUTOFF_SIGMA ** 2, np.exp(-0.5 * r2), 0.0)  # compact: the file compresses
        out += amp * g[:, None] * (d / np.linalg.norm(d))
    return out * mask[:, None]


def shape_dirs(v, centre, part_id, names, J, rng) -> np.ndarray:
    """(V, 3, 400): 300 shape directions then 100 expression directions."""
    V = len(v)
    sd = np.zeros((V, 3, NUM_BETAS + NUM_EXPRESSION))
    part = np.array(names)[part_id]
    sx = np.sign(v[:, 0])
    is_ = lambda *prefixes: np.array([any(p.endswith(q) for q in prefixes) for p in part])  # noqa: E731
    torso, head = part == "torso", part == "head"
    legs, feet, arms = is_("_leg"), is_("_foot"), is_("_arm")
    hand = is_("_palm", "_index", "_middle", "_ring", "_pinky", "_thumb")
    hip_y, sole_y = J[JI["left_hip"], 1], -1.30
    sd[:, :, 0] = 0.03 * (v - J[0])                                              # stature
    sd[:, :, 1] = 0.12 * (v - centre)                                            # girth
    down = np.clip((hip_y - v[:, 1]) / (hip_y - sole_y), 0, 1) * (legs | feet)
    sd[:, 1, 2] = -0.04 * np.where(feet, 1.0, down)                              # leg length
    sh = np.clip((np.abs(v[:, 0]) - 0.05) / 0.12, 0, 1) * np.clip((v[:, 1] + 0.05) / 0.15, 0, 1) * torso
    sd[:, 0, 3] = 0.025 * sx * np.where(arms | hand, 1.0, sh)                    # shoulder width
    belly = np.exp(-((v[:, 1] + 0.15) / 0.1) ** 2) * np.maximum(v[:, 2] - centre[:, 2], 0) / 0.1 * torso
    sd[:, 2, 4] = 0.03 * belly                                                   # belly
    reach = np.clip((np.abs(v[:, 0]) - 0.17) / 0.51, 0, 1)
    sd[:, 0, 5] = 0.04 * sx * np.where(hand, 1.0, reach * arms)                  # arm length
    low = np.clip((-0.23 - v[:, 1]) / 0.15, 0, 1) * torso
    sd[:, 0, 6] = 0.1 * v[:, 0] * low + 0.015 * sx * (legs | feet)               # hip width
    sd[:, :, 7] = 0.08 * (v - J[JI["head"]]) * (head & (v[:, 1] > J[JI["neck"], 1]))[:, None]  # head size
    wrist = np.where(sx[:, None] > 0, J[JI["left_wrist"]], J[JI["right_wrist"]])
    sd[:, :, 8] = 0.1 * (v - wrist) * hand[:, None]                              # hand size
    chest = np.clip((v[:, 1] + 0.10) / 0.1, 0, 1) * torso
    sd[:, 2, 9] = 0.1 * (v[:, 2] - centre[:, 2]) * chest                         # chest depth
    body = np.ones(V, bool)
    for k in range(10, NUM_BETAS):
        sd[:, :, k] = _bumps(v, body, rng, 3, 0.006 / (1 + (k - 10) / 20), (0.08, 0.25))
    face = head & (v[:, 2] > centre[:, 2]) & (v[:, 1] > 0.18)
    for k in range(NUM_EXPRESSION):
        sd[:, :, NUM_BETAS + k] = _bumps(v, face, rng, 2, 0.003 / (1 + k / 10), (0.015, 0.04))
    return sd


def pose_dirs(weights: np.ndarray, radial: np.ndarray) -> np.ndarray:
    """(V, 3, 486) correctives: vertex displacement POSE_BULGE_M (1 - cos theta) b radial, with
    b = 4 w_j w_parent(j) (1 in the middle of the blend zone), spread over the diagonal features
    R_ii - 1 of joint j (their sum is 2 cos theta - 2)."""
    pd = np.zeros((len(weights), 3, NUM_POSE_BASIS))
    for j in range(1, NUM_JOINTS):
        b = 4.0 * weights[:, j] * weights[:, PARENTS[j]]
        for d in (0, 4, 8):
            pd[:, :, (j - 1) * 9 + d] = -0.5 * POSE_BULGE_M * b[:, None] * radial
    return pd


def flexion_axes(side: str) -> np.ndarray:
    """(15, 3) flexion axis of every hand joint (SMPL-X order): d x n, finger direction d and the
    palm normal n = -y of the T-pose, so a positive angle curls the finger towards the palm; for
    the thumb n points from its base to where the curled fingertips meet it (opposition)."""
    mirror = np.array([-1.0, 1.0, 1.0]) if side == "right" else np.ones(3)
    axes = []
    for f in _HAND_ORDER:
        d = np.asarray(HAND[f][1], float) * mirror
        d = d / np.linalg.norm(d)
        n = np.array([0.0, -1.0, 0.0])
        if f == "thumb":
            n = (np.asarray(THUMB_OPPOSITION_TARGET) - np.asarray(HAND[f][0])) * mirror
            n = n / np.linalg.norm(n)
        a = np.cross(d, n)
        axes += [a / np.linalg.norm(a)] * 3
    return np.stack(axes)


def hand_pca(rng):
    """Orthonormal (45, 45) component rows (first = grasp) and (45,) relaxed-curl means per hand."""
    out = []
    for side in ("left", "right"):
        axes = flexion_axes(side)
        w = np.array([THUMB_PCA_WEIGHT if i >= 12 else 1.0 for i in range(15)])
        grasp = (axes * w[:, None]).reshape(-1)
        grasp /= np.linalg.norm(grasp)
        M = np.concatenate([grasp[:, None], rng.normal(size=(45, 44))], axis=1)
        Q, _ = np.linalg.qr(M)
        Q[:, 0] *= np.sign(Q[:, 0] @ grasp)
        out += [Q.T.copy(), HAND_MEAN_CURL_RAD * axes.reshape(-1)]
    return out[0], out[1], out[2], out[3]


def landmark_faces(v, faces, part_id, names):
    """51 static face landmarks (brows, nose, eyes, mouth) and a 79 x 17 contour, as head faces."""
    head = np.flatnonzero(np.all(part_id[faces] == names.index("head"), axis=1))
    cent = v[faces[head]].mean(axis=1)
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    pts = [(x, 0.315, 0.2) for x in np.linspace(-0.05, 0.05, 10)]
    pts += [(0.0, y, 0.2) for y in np.linspace(0.30, 0.265, 4)] + [(x, 0.255, 0.2) for x in np.linspace(-0.02, 0.02, 5)]
    for ex in (0.032, -0.032):
        pts += [(ex + 0.012 * np.cos(a), 0.30 + 0.006 * np.sin(a), 0.2) for a in t[::2]]
    pts += [(0.025 * np.cos(a), 0.225 + 0.01 * np.sin(a), 0.2) for a in t]
    pts += [(0.015 * np.cos(a), 0.225 + 0.004 * np.sin(a), 0.2) for a in t[::3]] + \
           [(0.015 * np.cos(a), 0.225 + 0.004 * np.sin(a), 0.2) for a in t[1::3]]
    pts = np.asarray(pts)[:NUM_LANDMARKS]
    lmk = head[np.argmin(np.linalg.norm(cent[None] - pts[:, None], axis=2), axis=1)]
    u = np.linspace(-1, 1, NUM_DYNAMIC_LANDMARKS[1])
    contour = np.stack([0.075 * u, 0.20 + 0.06 * u ** 2, 0.02 + 0.06 * (1 - u ** 2)], axis=1)
    dyn = head[np.argmin(np.linalg.norm(cent[None] - contour[:, None], axis=2), axis=1)]
    dyn = np.tile(dyn, (NUM_DYNAMIC_LANDMARKS[0], 1))
    third = np.full(3, 1.0 / 3.0)
    return (lmk.astype(np.int64), np.tile(third, (NUM_LANDMARKS, 1)),
            dyn.astype(np.int64), np.tile(third, NUM_DYNAMIC_LANDMARKS + (1,)))
