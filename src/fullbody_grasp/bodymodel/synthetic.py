"""Write a synthetic, licence-free ``SMPLX_NEUTRAL.npz`` in the exact SMPL-X file format.

The real keys, dtypes and shapes (NOTES.md "SMPL-X model file"), read by ``smplx.create`` like
the real file. Geometry: 20 closed capsule-like parts (``body_parts``) of a 1.70 m neutral adult in
the T-pose, fingers separated. How each array is made:

* ``weights``: piecewise-linear ramps along each part's bones (``parts.bone_weights``), plus collar
  weights on the shoulder tops of the torso, jaw weights on the lower face, eye weights around
  the eyes.
* ``J_regressor``: for each joint, a convex combination of nearby vertices of the part(s) it sits
  in, fitted by non-negative least squares with a sum-to-one row, so ``J_regressor @ v_template``
  reproduces the rest joint (within about a millimetre) and joints follow the shape directions.
* ``shapedirs``: 300 shape + 100 expression directions. The first ten are readable body changes
  per unit beta (stature +3 %, girth +12 %, leg length, shoulder width, belly, arm length, hip
  width, head size, hand size, chest depth); the rest are smooth random fields (Gaussian bumps)
  of decreasing amplitude; expressions move only the face.
* ``posedirs``: pose correctives c (1 - cos theta) pushing blend-zone vertices outwards around
  each joint (a soft bulge at a bent elbow or knee), encoded on the diagonal of (R - I).
* hand PCA: orthonormal 45 x 45 bases whose first component is the grasp (all fingers flexing);
  means: a relaxed curl.
* the 41 faces above Euler's bound of 20 closed genus-0 parts (F = 2V - 4 each) are padded as
  zero-area faces on a vertex inside the pelvis, 19 spare vertices as duplicates of torso
  vertices (same weights): both invisible to LBS, hulls, rendering and winding numbers.
* smplx's fixed vertex ids (fingertips, toes, heels, nose, eyes, ears) are permuted onto the
  matching geometric points (fingertip = the finger's end pole).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.optimize import nnls

from .body_parts import FINGERS, body_parts
from .parts import build_part
from .skeleton import (JOINT_INDEX as JI, NUM_BETAS, NUM_DYNAMIC_LANDMARKS, NUM_EXPRESSION, NUM_FACES,
                       NUM_JOINTS, NUM_LANDMARKS, NUM_POSE_BASIS, NUM_VERTICES, PARENTS, VERTEX_IDS, rest_joints)
from .synthetic_fields import hand_pca, landmark_faces, pose_dirs, shape_dirs

REGRESSOR_NEIGHBOURS = 24  # vertices a joint's regressor row may use (first try)
REGRESSOR_TOL_M = 1e-3     # accepted distance between regressed and rest joint


def _assemble():
    meshes = [build_part(p, NUM_JOINTS) for p in body_parts()]
    names = [p.name for p in body_parts()]
    offs = np.cumsum([0] + [len(m.vertices) for m in meshes])
    cat = {k: np.concatenate([getattr(m, k) for m in meshes]) for k in ("vertices", "centre", "radial", "weights", "arc")}
    faces = np.concatenate([m.faces + o for m, o in zip(meshes, offs[:-1])])
    part_id = np.concatenate([np.full(len(m.vertices), i) for i, m in enumerate(meshes)])
    return cat, faces, part_id, names


def _extra_weights(v: np.ndarray, w: np.ndarray, part_id: np.ndarray, names: list, J: np.ndarray) -> np.ndarray:
    """Collar weights on the torso's shoulder tops, jaw on the lower face, eyes around the eyes."""
    w = w.copy()
    torso = part_id == names.index("torso")
    c = np.clip((np.abs(v[:, 0]) - 0.06) / 0.08, 0, 1) * np.clip(v[:, 1] / 0.08, 0, 1) * torso
    side = np.where(v[:, 0] > 0, JI["left_collar"], JI["right_collar"])
    w *= (1 - c)[:, None]
    w[np.arange(len(v)), side] += c
    head = part_id == names.index("head")
    jaw = head * np.clip((v[:, 2] - 0.03) / 0.04, 0, 1) * np.clip((0.245 - v[:, 1]) / 0.03, 0, 1) * \
        (v[:, 1] > 0.17) * 0.8
    w *= (1 - jaw)[:, None]
    w[:, JI["jaw"]] += jaw
    for eye in ("left_eye_smplhf", "right_eye_smplhf"):
        d = np.linalg.norm(v - (J[JI[eye]] + np.array([0, 0, 0.03])), axis=1)
        e = head * np.clip(1 - d / 0.02, 0, 1)
        w *= (1 - e)[:, None]
        w[:, JI[eye]] += e
    return w


def _special_vertices(v: np.ndarray, part_id: np.ndarray, names: list, J: np.ndarray) -> dict[str, int]:
    """The vertex (pre-permutation) that each smplx fixed id should land on."""
    def in_part(n):
        return np.flatnonzero(part_id == names.index(n))

    out = {}
    fmap = {"thumb": "thumb", "index": "index", "middle": "middle", "ring": "ring", "pinky": "pinky"}
    for s, side in (("r", "right"), ("l", "left")):
        for f in fmap:
            out[f"{s}{f}"] = int(in_part(f"{side}_{f}")[-1])  # end pole = fingertip
    for S, side, sx in (("L", "left", 1.0), ("R", "right", -1.0)):
        idx = in_part(f"{side}_foot")
        p = v[idx]
        out[f"{S}BigToe"] = int(idx[np.argmax(p[:, 2] - 0.5 * sx * p[:, 0] - 0.3 * p[:, 1])])
        out[f"{S}SmallToe"] = int(idx[np.argmax(p[:, 2] * 0.6 + 0.8 * sx * p[:, 0] - 0.3 * p[:, 1])])
        out[f"{S}Heel"] = int(idx[0])  # start pole = back of the heel
    head = in_part("head")
    p = v[head]
    level = np.abs(p[:, 1] - 0.27) < 0.03
    out["nose"] = int(head[np.argmax(p[:, 2] - 10 * np.abs(p[:, 0]) - 2 * np.abs(p[:, 1] - 0.27))])
    out["lear"] = int(head[np.argmax(p[:, 0] * level - 1.0 * ~level)])
    out["rear"] = int(head[np.argmax(-p[:, 0] * level - 1.0 * ~level)])
    for n, eye in (("leye", "left_eye_smplhf"), ("reye", "right_eye_smplhf")):
        tgt = J[JI[eye]] + np.array([0, 0, 0.03])
        out[n] = int(head[np.argmin(np.linalg.norm(p - tgt, axis=1))])
    return out


def _permutation(special: dict[str, int], n: int) -> np.ndarray:
    """new_index -> old_index, putting each special vertex at its smplx id."""
    order = np.full(n, -1)
    taken = set()
    for name, vid in VERTEX_IDS.items():
        order[vid] = special[name]
        taken.add(special[name])
    rest = iter([i for i in range(n) if i not in taken])
    for i in range(n):
        if order[i] < 0:
            order[i] = next(rest)
    return order


def _regressor(v: np.ndarray, part_id: np.ndarray, w: np.ndarray, J: np.ndarray) -> np.ndarray:
    """(55, V) rows >= 0 summing to 1 with J_regressor @ v ~= J (NNLS, sum-to-one penalty row)."""
    R = np.zeros((NUM_JOINTS, len(v)))
    for j in range(NUM_JOINTS):
        # candidate vertices: those skinned to this joint or its parent (the joint sits between them)
        # (joints inside a part, like the eyes, widen the neighbourhood until they are enclosed)
        cand = np.flatnonzero((w[:, j] > 0) | (w[:, max(PARENTS[j], 0)] > 0.5))
        ranked = cand[np.argsort(np.linalg.norm(v[cand] - J[j], axis=1))]
        for k in (REGRESSOR_NEIGHBOURS, 4 * REGRESSOR_NEIGHBOURS, 16 * REGRESSOR_NEIGHBOURS):
            near = ranked[:k]
            A = np.vstack([v[near].T, 10.0 * np.ones(len(near))])
            coef, _ = nnls(A, np.concatenate([J[j], [10.0]]))
            coef = coef / coef.sum()
            if np.linalg.norm(coef @ v[near] - J[j]) < REGRESSOR_TOL_M:
                break
        R[j] = 0.0
        R[j, near] = coef
    return R


def build_synthetic_arrays(seed: int = 0) -> dict[str, np.ndarray]:
    """All arrays of the synthetic model file, deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    J = rest_joints()
    cat, faces, part_id, names = _assemble()
    v, w = cat["vertices"], _extra_weights(cat["vertices"], cat["weights"], part_id, names, J)
    n_used = len(v)
    pad = NUM_VERTICES - n_used
    if pad < 0:
        raise ValueError(f"synthetic body has {n_used} vertices, more than SMPL-X's {NUM_VERTICES}")
    dup = np.flatnonzero(part_id == names.index("torso"))[1:1 + pad]  # duplicates: invisible padding
    extend = lambda x: np.concatenate([x, x[dup]])  # noqa: E731
    v, w, part_id = extend(v), extend(w), extend(part_id)
    centre, radial, arc = extend(cat["centre"]), extend(cat["radial"]), extend(cat["arc"])
    n_deg = NUM_FACES - len(faces)
    if n_deg < 0:
        raise ValueError(f"synthetic body has {len(faces)} faces, more than SMPL-X's {NUM_FACES}")
    inner = int(np.flatnonzero(part_id == names.index("torso"))[0])  # the torso's bottom pole
    faces = np.concatenate([faces, np.full((n_deg, 3), inner)])
    order = _permutation(_special_vertices(v, part_id, names, J), NUM_VERTICES)
    inv = np.empty_like(order)
    inv[order] = np.arange(NUM_VERTICES)
    v, w, part_id, centre, radial, arc = (x[order] for x in (v, w, part_id, centre, radial, arc))
    faces = inv[faces]
    shapedirs = shape_dirs(v, centre, part_id, names, J, rng)
    posedirs = pose_dirs(w, radial)
    comps_l, mean_l, comps_r, mean_r = hand_pca(rng)
    lmk, lmk_b, dyn, dyn_b = landmark_faces(v, faces, part_id, names)
    return {
        "v_template": v.astype(np.float64), "f": faces.astype(np.uint32),
        "shapedirs": shapedirs, "posedirs": posedirs,
        "J_regressor": _regressor(v, part_id, w, J), "weights": w.astype(np.float64),
        "kintree_table": np.stack([np.where(PARENTS < 0, 4294967295, PARENTS), np.arange(NUM_JOINTS)]).astype(np.int64),
        "hands_componentsl": comps_l, "hands_meanl": mean_l, "hands_componentsr": comps_r, "hands_meanr": mean_r,
        "lmk_faces_idx": lmk, "lmk_bary_coords": lmk_b,
        "dynamic_lmk_faces_idx": dyn, "dynamic_lmk_bary_coords": dyn_b,
    }


def write_synthetic_smplx(path: Path, seed: int = 0) -> Path:
    """Write the synthetic model to ``path`` (a ``.npz`` file, or a folder that gets
    ``smplx/SMPLX_NEUTRAL.npz``, the layout smplx resolves). Returns the file written."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path / "smplx" / "SMPLX_NEUTRAL.npz"
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = build_synthetic_arrays(seed)
    assert arrays["shapedirs"].shape == (NUM_VERTICES, 3, NUM_BETAS + NUM_EXPRESSION)
    assert arrays["posedirs"].shape == (NUM_VERTICES, 3, NUM_POSE_BASIS)
    assert arrays["lmk_faces_idx"].shape == (NUM_LANDMARKS,)
    assert arrays["dynamic_lmk_faces_idx"].shape == NUM_DYNAMIC_LANDMARKS
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)
    return path
