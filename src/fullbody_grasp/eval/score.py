"""Score one sequence per phase, and average scored sequences into the paper's units.

``score_sequence`` is what the ``evaluate*`` stages call for our rollouts (converted to SMPL-X),
the ground-truth test clips and the baselines' outputs alike: one code path for every row of
Tab. 1. Per phase it gives GD and FS over the phase's frames, IV and ID averaged over the
phase's five interpenetration frames, CR averaged over the phase's frames, TTR (manipulation
only, when targets are given) and the grasp success measured in the simulator by the caller.

A sequence whose hand never touches the object (no frame with a hand vertex within
``contact_m``) is scored as what it did: one approaching phase over its whole length (its IV/ID
are 0, nothing was grasped), success False whatever the simulator said, flagged
``touched: False``; ``aggregate`` counts ``n_touched``, and the tables never bold a row whose
phase has no touching sequence (``report.latex.bold_eligible``), so a policy that stays away
cannot win the interpenetration columns.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from . import metrics as M
from .geometry import surface_distance, to_object_frame, voxel_centres_inside
from .hand import HandMesh
from .phases import PHASES, first_contact_frame, interpenetration_frames, phase_ranges

# paper units (Tab. 1): scale from SI
UNITS = {"success": ("rate", 1.0), "gd": ("mm", 1e3), "gd_sim": ("mm", 1e3), "fs": ("%", 100.0),
         "iv": ("cm^3", 1e6), "id": ("mm", 1e3), "ttr": ("ratio", 1.0), "cr": ("ratio", 1.0)}
METRIC_KEYS = tuple(UNITS)


@dataclass
class EvalSequence:
    """One sequence to score. Poses are world frame, z-up; object vertices in its own frame."""
    name: str
    object_name: str
    fps: float
    body_vertices: np.ndarray            # (T, V, 3) SMPL-X vertices
    hand: HandMesh
    object_vertices: np.ndarray          # (N, 3)
    object_faces: np.ndarray             # (F, 3)
    object_rot: np.ndarray               # (T, 3, 3)
    object_transl: np.ndarray            # (T, 3)
    phases: tuple = PHASES               # phases this sequence is scored on
    boundary: Optional[int] = None       # grasp frame; None: first hand-object contact
    success: dict = field(default_factory=dict)   # phase -> bool, from the simulator (absent: None)
    gd_sim: Optional[float] = None       # GD measured in the simulator (m), ours only
    sim_lowest_z: Optional[np.ndarray] = None    # (T,) lowest simulated collision point: gd_sim per phase
    wrist: Optional[np.ndarray] = None   # (T, 3) right wrist, for TTR
    targets: Optional[np.ndarray] = None         # (K, 3) wrist targets
    target_frames: Optional[np.ndarray] = None   # (K,) frame each target is due


def score_sequence(seq: EvalSequence, ev, voxel_cache: Optional[dict] = None) -> dict:
    """{phase: {metric: SI value or None, plus 'ttr_counts'}} for the phases of ``seq``.
    ``ev`` is ``cfg.eval``; ``voxel_cache`` maps object name -> voxel centres (reused)."""
    T = seq.body_vertices.shape[0]
    for key, arr, shape in (("object_rot", seq.object_rot, (T, 3, 3)), ("object_transl", seq.object_transl, (T, 3))):
        if np.shape(arr) != shape:
            raise ValueError(f"sequence '{seq.name}': {key} has shape {np.shape(arr)}, expected {shape}")
    hand_world = seq.body_vertices[:, seq.hand.vertex_ids]
    hand_obj = to_object_frame(hand_world, seq.object_rot, seq.object_transl)
    be = ev.geometry_backend
    # per-frame share of hand vertices within contact_m of the object (CR; contact flag for the split)
    H = hand_obj.shape[1]
    dist = surface_distance(hand_obj.reshape(-1, 3), seq.object_vertices, seq.object_faces, ev.contact_m, be)
    contact = (dist.reshape(T, H) <= ev.contact_m).mean(axis=1)
    boundary = seq.boundary if seq.boundary is not None else first_contact_frame(contact > 0)
    touched = bool((contact > 0).any())
    ranges = phase_ranges(T, boundary)
    cache = voxel_cache if voxel_cache is not None else {}
    if seq.object_name not in cache:
        cache[seq.object_name] = voxel_centres_inside(seq.object_vertices, seq.object_faces,
                                                      ev.voxel_pitch_m, ev.winding_threshold, be)
    voxels = cache[seq.object_name]
    out = {"boundary": boundary, "touched": touched}
    for phase in seq.phases:
        r = ranges.get(phase)
        if r is None or r[1] - r[0] < 2:
            out[phase] = None   # the phase did not happen (e.g. never grasped): not scored
            if phase == "manipulation" and seq.targets is not None and len(seq.targets):
                out["ttr_counts_ungrasped"] = [0, int(len(seq.targets))]   # its targets count as failed
            if phase == "manipulation" and seq.success.get(phase) is not None:
                out["success_ungrasped"] = bool(seq.success[phase])        # a rollout that never grasped
            continue
        a, b = r
        body = seq.body_vertices[a:b]
        ivs, ids = [], []
        for f in interpenetration_frames(phase, a, b, ev.interpenetration_frames):
            hv, hf = seq.hand.closed(hand_obj[f])
            ivs.append(M.interpenetration_volume(voxels, hv, hf, ev.voxel_pitch_m, ev.winding_threshold, be))
            ids.append(M.interpenetration_depth(hand_obj[f], seq.object_vertices, seq.object_faces,
                                                ev.winding_threshold, be))
        res = {"gd": M.ground_distance(M.lowest_z(body), ev.ground_z_m),
               "gd_sim": (M.ground_distance(np.asarray(seq.sim_lowest_z)[a:b], ev.ground_z_m)
                          if seq.sim_lowest_z is not None else seq.gd_sim),
               "fs": M.foot_skating(body, ev.foot_skate_m_per_frame, seq.fps, ev.fs_reference_fps),
               "iv": float(np.mean(ivs)), "id": float(np.mean(ids)),
               "cr": float(contact[a:b].mean()),
               "success": seq.success.get(phase), "ttr": None, "ttr_counts": None, "touched": touched}
        if not touched and res["success"] is not None:
            res["success"] = False   # never touched the object: a failed grasp, whatever the simulator flag
        if phase == "manipulation" and seq.targets is not None and seq.wrist is not None:
            counts = _ttr_counts(seq, ev, a)
            res["ttr_counts"] = list(counts)
            res["ttr"] = counts[0] / counts[1] if counts[1] else None
        out[phase] = res
    return out


def _ttr_counts(seq: EvalSequence, ev, start: int) -> tuple[int, int]:
    if ev.ttr_mode == "sequential":
        first = int(seq.target_frames[0]) if seq.target_frames is not None else start
        return M.ttr_sequential(seq.wrist, seq.targets, first, seq.fps, ev.ttr_radius_m, ev.ttr_seconds)
    if ev.ttr_mode == "timed":
        if seq.target_frames is None:
            raise ValueError(f"sequence '{seq.name}': eval.ttr_mode 'timed' needs target_frames")
        return M.ttr_timed(seq.wrist, seq.targets, seq.target_frames, seq.fps, ev.ttr_radius_m, ev.ttr_seconds)
    raise ValueError(f"eval.ttr_mode = '{ev.ttr_mode}': expected 'sequential' or 'timed' (configs/base.yaml)")


def aggregate(scored: list[dict], phase: str) -> dict:
    """Mean over the sequences scored on ``phase``, in the paper's units (UNITS). Success is the
    share of successful sequences; TTR pools targets, N_success / N_tot over all trajectories
    (supp. formula); a sequence with targets that never reached the manipulation phase (never
    grasped) adds its targets as failed, and a rollout with a simulator success flag that never
    grasped adds its (failed) success. A metric no sequence has is None ("-" in the tables)."""
    rows = [s[phase] for s in scored if s.get(phase)]
    out: dict = {"n_sequences": len(rows),
                 # sequences of this phase whose hand never came within contact_m of the object: their
                 # IV/ID are 0 because nothing was grasped (report.latex never bolds a row with none touched)
                 "n_touched": sum(1 for r in rows if r.get("touched", True))}
    for k, (_, factor) in UNITS.items():
        if k == "ttr":
            counts = [r["ttr_counts"] for r in rows if r.get("ttr_counts")]
            if phase == "manipulation":   # a rollout that never grasped fails all its targets
                counts += [s["ttr_counts_ungrasped"] for s in scored if not s.get(phase) and s.get("ttr_counts_ungrasped")]
            tot = sum(c[1] for c in counts)
            out[k] = sum(c[0] for c in counts) / tot if tot else None
            continue
        vals = [float(r[k]) for r in rows if r.get(k) is not None]
        if k == "success" and phase == "manipulation":   # a rollout that never grasped is a failure too
            vals += [float(s["success_ungrasped"]) for s in scored if not s.get(phase) and "success_ungrasped" in s]
        out[k] = float(np.mean(vals)) * factor if vals else None
    return out


def per_object(scored: list[dict], object_names: list[str], phase: str = "manipulation") -> dict:
    """{object: {success, ttr, n_sequences}} over the sequences of each object (Tab. 5)."""
    out = {}
    for obj in sorted(set(object_names)):
        sub = [s for s, o in zip(scored, object_names) if o == obj]
        agg = aggregate(sub, phase)
        out[obj] = {"success": agg["success"], "ttr": agg["ttr"], "n_sequences": agg["n_sequences"]}
    return out
