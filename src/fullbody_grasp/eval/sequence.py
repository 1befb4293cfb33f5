"""From SMPL-X parameters (our converted rollouts, the test clips, the baselines' files) to the
``EvalSequence`` that ``score.score_sequence`` scores, and a whole split to its metrics.

The SMPL-X forward pass uses the ``smplx`` model the caller created (``bodymodel.model.
create_body_model``, neutral, ``use_pca=False``); every parameter is passed per frame, so the
model's own ``batch_size`` does not matter. The right wrist for TTR is SMPL-X joint 21.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .hand import HandMesh
from .phases import PHASES
from .score import EvalSequence, aggregate, per_object, score_sequence

_WIDTHS = {"global_orient": 3, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45, "jaw_pose": 3,
           "leye_pose": 3, "reye_pose": 3, "transl": 3}
RIGHT_WRIST = 21   # SMPL-X joint index (NOTES "Joint order")


def smplx_forward(model, params: dict, chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (T,V,3) and joints (T,J,3) of a parameter sequence {name: (T,k)}; missing pose
    keys are zero, betas (n,) or (T,n) default to zeros (the neutral body)."""
    import torch

    T = int(np.asarray(params["transl"]).shape[0])
    n_betas = int(model.num_betas)
    n_expr = int(getattr(model, "num_expression_coeffs", 10))
    verts, joints = [], []
    for s in range(0, T, chunk):
        e = min(T, s + chunk)
        kw = {}
        for k, w in _WIDTHS.items():
            a = np.asarray(params[k], dtype=np.float32)[s:e] if k in params else np.zeros((e - s, w), np.float32)
            kw[k] = torch.from_numpy(np.ascontiguousarray(a))
        b = np.asarray(params.get("betas", np.zeros(n_betas)), dtype=np.float32)
        b = np.broadcast_to(b[:n_betas] if b.ndim == 1 else b[s:e, :n_betas], (e - s, n_betas))
        kw["betas"] = torch.from_numpy(np.ascontiguousarray(b))
        ex = np.asarray(params.get("expression", np.zeros((T, n_expr))), dtype=np.float32)[s:e, :n_expr]
        kw["expression"] = torch.from_numpy(np.ascontiguousarray(ex))
        with torch.no_grad():
            out = model(**kw, return_verts=True)
        verts.append(out.vertices.numpy().astype(np.float64))
        joints.append(out.joints.numpy().astype(np.float64))
    return np.concatenate(verts), np.concatenate(joints)


def eval_sequence(name: str, model, params: dict, hand: HandMesh, object_name: str, object_vertices: np.ndarray,
                  object_faces: np.ndarray, object_transl: np.ndarray, object_global_orient: np.ndarray,
                  fps: float, **extra) -> EvalSequence:
    """An ``EvalSequence`` from SMPL-X parameters and an axis-angle object pose sequence.
    ``extra`` passes the optional fields (phases, boundary, success, gd_sim, targets,
    target_frames); the wrist defaults to the SMPL-X right-wrist joint."""
    verts, joints = smplx_forward(model, params)
    rot = Rotation.from_rotvec(np.asarray(object_global_orient, float)).as_matrix()
    extra.setdefault("wrist", joints[:, RIGHT_WRIST])
    return EvalSequence(name=name, object_name=object_name, fps=float(fps), body_vertices=verts, hand=hand,
                        object_vertices=np.asarray(object_vertices, float), object_faces=np.asarray(object_faces),
                        object_rot=rot, object_transl=np.asarray(object_transl, float), **extra)


def summarise(sequences: list[EvalSequence], ev, progress=None) -> tuple[dict, dict, list]:
    """Score every sequence; return ({phase: aggregate}, per-object manipulation success/TTR,
    the per-sequence scores). ``progress`` optionally wraps the iteration (e.g. log.progress)."""
    cache: dict = {}
    it = progress(sequences) if progress else sequences
    scored = [score_sequence(s, ev, cache) for s in it]
    phases = {p: aggregate(scored, p) for p in PHASES}
    return phases, per_object(scored, [s.object_name for s in sequences]), scored


def per_sequence_table(sequences: list[EvalSequence], scored: list[dict]) -> list[dict]:
    """Flat per-clip records (for a CSV next to metrics.json): name, object, boundary, and each
    phase's metrics in SI units."""
    rows = []
    for seq, s in zip(sequences, scored):
        row: dict = {"name": seq.name, "object": seq.object_name, "boundary": s.get("boundary")}
        for p in PHASES:
            for k, v in (s.get(p) or {}).items():
                if k != "ttr_counts":
                    row[f"{p}.{k}"] = v
        rows.append(row)
    return rows
