"""The ground-truth rows of Tab. 1: the test clips themselves, scored like every other method.

A preprocessed test clip (``data.preprocess_io.Clip``: neutral SMPL-X, feet aligned, object moved
by the thumb offset) is subsampled to the policy rate (30 Hz, the rate of our rollouts and of
GOAL/SAGA's evaluation) and scored on both phases. The phase boundary is the first frame of
geometric hand-object contact, as for every method (not GRAB's labels), so all rows split alike.
TTR does not apply (the paper prints "-"). Success needs the simulator (the grasp frame, resp. the
clip's last frame, held with PD for 0.5 s without a table, supp. "Metric details"; ``hold_items``): the caller passes it per clip, or
it stays None ("--").
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from .hand import HandMesh
from .score import EvalSequence
from .sequence import eval_sequence

POSE_KEYS = ("transl", "global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose",
             "left_hand_pose", "right_hand_pose")
OBJECT_MESH_DIR = "tools/object_meshes/contact_meshes"   # GRAB layout inside results/<p>/dataset


def load_object_mesh(dataset_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The object's full-resolution mesh (GRAB object frame) from the dataset folder."""
    import trimesh

    p = Path(dataset_dir) / OBJECT_MESH_DIR / f"{name}.ply"
    if not p.is_file():
        raise FileNotFoundError(f"{p}: object mesh '{name}' not found; run prepare_dataset "
                                f"(or check data.grab_root points at GRAB with tools/object_meshes)")
    m = trimesh.load(p, process=False, force="mesh")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def policy_step(clip_fps: float, policy_hz: float) -> int:
    """Frames of the clip per policy step (120 Hz capture / 30 Hz = 4); must divide exactly."""
    step = clip_fps / policy_hz
    if abs(step - round(step)) > 1e-9 or round(step) < 1:
        raise ValueError(f"clip rate {clip_fps} Hz is not a multiple of the policy rate {policy_hz} Hz")
    return int(round(step))


def at_policy_rate(clip, policy_hz: float):
    """The clip subsampled to the policy rate (unchanged when already there)."""
    return clip.at_policy_rate(policy_step(clip.fps, policy_hz)) if clip.fps != policy_hz else clip


def grasp_frame(clip, scored: dict, mode: str = "reference"):
    """The frame whose pose is the grasp held for approaching success (``cfg.eval.hold_grasp_frame``):
    'reference' -> the clip's best hand reference (``clip.ref_frames[clip.ref_best]``, the
    most-contact frame of the window after first contact: the closed grasp, not the first touch),
    'boundary' -> the phase boundary (first contact). None when the clip has neither."""
    if mode not in ("reference", "boundary"):
        raise ValueError(f"eval.hold_grasp_frame = '{mode}': use 'reference' or 'boundary'")
    refs = getattr(clip, "ref_frames", None)
    if mode == "reference" and refs is not None and len(refs):
        return int(np.asarray(refs)[int(clip.ref_best)])
    return scored.get("boundary")


def hold_items(clip, scored: dict, mode: str = "reference") -> list:
    """The frames whose pose is held in the simulator for the success metric, one per scored
    phase: approaching -> the grasp frame (``grasp_frame``), manipulation -> the clip's last
    frame. ``clip`` at the policy rate; returns [(phase, (object_name, params, transl, rotvec))]."""
    out = []
    for phase in ("approaching", "manipulation"):
        if not scored.get(phase):
            continue
        T = clip.transl.shape[0]
        g = grasp_frame(clip, scored, mode) if phase == "approaching" else None
        f = min(int(g), T - 1) if g is not None else T - 1
        params = {k: np.asarray(getattr(clip, k))[f] for k in ("transl", "global_orient", "body_pose", "right_hand_pose")}
        out.append((phase, (clip.object_name, params, np.asarray(clip.object_transl)[f],
                            np.asarray(clip.object_global_orient)[f])))
    return out


def ground_truth_sequence(clip, model, hand: HandMesh, object_vertices: np.ndarray, object_faces: np.ndarray,
                          policy_hz: float, success: Optional[dict] = None) -> EvalSequence:
    """An ``EvalSequence`` of one test clip at the policy rate (both phases, no TTR targets)."""
    c = at_policy_rate(clip, policy_hz)
    params = {k: np.asarray(getattr(c, k), dtype=np.float64) for k in POSE_KEYS}
    return eval_sequence(c.name, model, params, hand, c.object_name, object_vertices, object_faces,
                         c.object_transl, c.object_global_orient, c.fps, success=dict(success or {}))
