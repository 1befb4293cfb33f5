"""The preprocessed data on disk and the ``Clip`` the simulator/RL/evaluation stages read.

Layout (``docs/data_format.md`` section "preprocessed")::

    results/<p>/preprocessed/index.json        sequences and clips of every split, units, conventions
    results/<p>/preprocessed/{split}.npz       split in train | goal_test | s10_test
    results/<p>/preprocessed/pose_stats.npz    per-joint angle ranges over every sequence (all splits)
    results/<p>/preprocessed/provenance.json

``{split}.npz`` holds, per sequence i, ``seq{i:04d}/<field>`` (full-length neutral motion at the
capture rate and the hand references) and per clip j ``clip{j:04d}/<field>`` (window bounds and
targets). ``load_clips`` slices a sequence to each clip and returns ``Clip`` objects.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Optional

import numpy as np
from scipy.spatial.transform import Rotation

from .preprocess_align import POSE_KEYS
from ..files import read_json
from .preprocess_align import fullpose_matrix

FORMAT_VERSION = 1
SPLITS = ("train", "goal_test", "s10_test")
PER_FRAME = ("transl",) + POSE_KEYS + ("joints", "fingertips", "root_rot", "wrist_rot", "ground_offset",
                                       "object_transl", "object_global_orient", "table_transl",
                                       "table_global_orient", "contact_counts")


@dataclass
class Clip:
    """One clip (<= 4 s) on the neutral SMPL-X body. Per-frame arrays have T frames at ``fps``;
    frame numbers are relative to the clip start; world frame z up, floor z = 0, metres, radians."""
    name: str                      # '<subject>/<sequence>@<start>'
    sequence: str                  # GRAB sequence stem, e.g. 'mug_lift'
    subject: str
    object_name: str
    intent: str
    split: str
    data_source: str               # 'synthetic' | 'grab'
    fps: float                     # 120 (capture) or 30 after ``at_policy_rate``
    source_start: int              # clip bounds in the source sequence (capture-rate frames)
    source_end: int
    first_contact: int             # clip frame of the first hand-object contact
    # neutral SMPL-X parameters (axis-angle; hands absolute, 45-D, i.e. flat_hand_mean=True)
    transl: np.ndarray             # (T, 3)
    global_orient: np.ndarray      # (T, 3)
    body_pose: np.ndarray          # (T, 63)
    jaw_pose: np.ndarray           # (T, 3)
    leye_pose: np.ndarray          # (T, 3)
    reye_pose: np.ndarray          # (T, 3)
    left_hand_pose: np.ndarray     # (T, 45)
    right_hand_pose: np.ndarray    # (T, 45)
    joints: np.ndarray             # (T, 55, 3) world joint positions
    fingertips: np.ndarray         # (T, 5, 3) right thumb/index/middle/ring/pinky tip vertices
    root_rot: np.ndarray           # (T, 3, 3) pelvis world rotation
    wrist_rot: np.ndarray          # (T, 3, 3) right wrist world rotation
    ground_offset: np.ndarray      # (T,) vertical shift applied by the feet-on-ground step
    object_transl: np.ndarray      # (T, 3) object pose (shifted by thumb_offset)
    object_global_orient: np.ndarray
    table_transl: np.ndarray       # (T, 3)
    table_global_orient: np.ndarray
    contact_counts: np.ndarray     # (T,) object vertices touched by the right hand (GRAB labels)
    thumb_offset: np.ndarray       # (3,)
    # targets xi: every 1/15 s from the first contact
    target_frames: np.ndarray      # (K,) clip frames
    target_times: np.ndarray       # (K,) s from the clip start
    root_target_pos: np.ndarray    # (K, 3)
    root_target_rot: np.ndarray    # (K, 3, 3)
    wrist_target_pos: np.ndarray   # (K, 3)
    wrist_target_rot: np.ndarray   # (K, 3, 3)
    # hand pose references Psi (R of them; ref_best indexes the most-contact one)
    ref_frames: np.ndarray         # (R,) clip frames
    ref_best: int
    ref_right_hand_pose: np.ndarray           # (R, 45) refined
    ref_right_hand_pose_captured: np.ndarray  # (R, 45) as captured
    ref_wrist_pos_obj: np.ndarray  # (R, 3) right wrist in the object frame
    ref_wrist_rot_obj: np.ndarray  # (R, 3, 3)
    ref_hand_rot_obj: np.ndarray   # (R, 16, 3, 3) wrist + 15 finger joints, object frame
    ref_hand_points_obj: np.ndarray  # (R, 21, 3) wrist, 15 finger joints, 5 fingertips, object frame
    ref_contact_joints: np.ndarray   # (R, 16) bool, c_bar_h (wrist + 15 finger bodies)
    ref_contact_vertices: np.ndarray  # (R, Vh) bool over hand_vertex_ids
    ref_object_transl: np.ndarray  # (R, 3)
    ref_object_global_orient: np.ndarray  # (R, 3)
    ref_wrist_pos: np.ndarray      # (R, 3) world
    ref_wrist_rot: np.ndarray      # (R, 3, 3) world
    hand_vertex_ids: np.ndarray    # (Vh,) SMPL-X vertex ids of the right hand

    @property
    def n_frames(self) -> int:
        return int(self.transl.shape[0])

    @property
    def duration(self) -> float:
        return self.n_frames / self.fps

    def at_policy_rate(self, step: int = 4) -> "Clip":
        """Every ``step``-th frame (120 Hz -> 30 Hz for step 4, as the policies and GOAL/SAGA use).
        Frame numbers are divided by ``step``; a target or reference off the coarse grid is an error."""
        sub = {f.name: getattr(self, f.name)[::step] for f in fields(self) if f.name in PER_FRAME}
        for key in ("target_frames", "ref_frames"):
            fr = getattr(self, key)
            if np.any(fr % step):
                raise ValueError(f"clip {self.name}: {key} {fr.tolist()} not on the {step}-frame grid")
        if self.first_contact % step:
            raise ValueError(f"clip {self.name}: first contact {self.first_contact} not on the {step}-frame grid")
        return replace(self, **sub, fps=self.fps / step, first_contact=self.first_contact // step,
                       target_frames=self.target_frames // step, ref_frames=self.ref_frames // step)


def clip_arrays(res, start: int, end: int, tg: dict) -> dict:
    """The per-clip keys stored in ``{split}.npz`` (bounds and targets; the rest is sliced on load)."""
    return {"start": np.int64(start), "end": np.int64(end), **{k: np.asarray(v) for k, v in tg.items()}}


def sequence_arrays(res) -> dict:
    """Per-sequence keys stored in ``{split}.npz``."""
    out = {k: np.asarray(res.params[k], np.float32) for k in ("transl",) + POSE_KEYS}
    for k in ("joints", "fingertips", "root_rot", "wrist_rot", "ground_offset", "object_transl",
              "object_global_orient", "table_transl", "table_global_orient", "thumb_offset"):
        out[k] = np.asarray(getattr(res, k), np.float32)
    out["contact_counts"] = np.asarray(res.contact_counts, np.int32)
    out["first_contact"] = np.int64(res.first_contact)
    out["ref_best"] = np.int64(res.ref_best)
    out["ref_frames"] = np.asarray(res.ref_frames, np.int64)
    for k, v in res.ref.items():
        v = np.asarray(v)
        out[f"ref_{k}"] = v if v.dtype == bool else v.astype(np.float32)
    return out


def write_split(path: Path, results: list, clips: list) -> None:
    """``results``: SequenceResults; ``clips``: (sequence index, start, end, targets dict)."""
    arrays = {}
    if results:
        arrays["hand_vertex_ids"] = np.asarray(results[0].extras["hand_vertex_ids"], np.int64)
    for i, res in enumerate(results):
        arrays.update({f"seq{i:04d}/{k}": v for k, v in sequence_arrays(res).items()})
    for j, (i, s, e, tg) in enumerate(clips):
        arrays.update({f"clip{j:04d}/{k}": v for k, v in clip_arrays(results[i], s, e, tg).items()})
        arrays[f"clip{j:04d}/sequence"] = np.int64(i)
    np.savez_compressed(path, **arrays)


def read_index(preprocessed_dir) -> dict:
    p = Path(preprocessed_dir) / "index.json"
    if not p.is_file():
        raise FileNotFoundError(f"{p} does not exist; run the preprocess stage "
                                f"(snakemake results/<profile>/preprocessed)")
    idx = read_json(p)
    if idx.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{p}: format_version {idx.get('format_version')} != {FORMAT_VERSION}; rerun preprocess")
    return idx


def load_clips(preprocessed_dir, split: str, max_clips: Optional[int] = None) -> list[Clip]:
    """All clips of ``split`` (train | goal_test | s10_test) at the capture rate (120 Hz);
    ``clip.at_policy_rate(4)`` gives 30 Hz. ``max_clips`` keeps the first N (0/None = all)."""
    if split not in SPLITS:
        raise ValueError(f"unknown split '{split}'; one of {', '.join(SPLITS)}")
    d = Path(preprocessed_dir)
    idx = read_index(d)
    f = d / f"{split}.npz"
    if not f.is_file():
        raise FileNotFoundError(f"{f} does not exist; rerun the preprocess stage")
    seqs = idx["splits"][split]["sequences"]
    cl = idx["splits"][split]["clips"]
    if max_clips:
        cl = cl[:max_clips]
    out = []
    with np.load(f) as z:
        hv = z["hand_vertex_ids"] if "hand_vertex_ids" in z.files else np.zeros(0, np.int64)
        for c in cl:
            j, i = c["key"], c["sequence"]
            meta = seqs[i]
            sq = lambda k: z[f"seq{i:04d}/{k}"]  # noqa: E731
            s, e = int(z[f"{j}/start"]), int(z[f"{j}/end"])
            per = {k: sq(k)[s:e] for k in PER_FRAME}
            rf = sq("ref_frames")
            out.append(Clip(
                name=c["name"], sequence=meta["name"], subject=meta["subject"], object_name=meta["object"],
                intent=meta["intent"], split=split, data_source=idx["data_source"], fps=float(idx["fps"]),
                source_start=s, source_end=e, first_contact=int(sq("first_contact")) - s, **per,
                thumb_offset=sq("thumb_offset"),
                target_frames=z[f"{j}/target_frames"], target_times=z[f"{j}/target_times"],
                root_target_pos=z[f"{j}/root_target_pos"], root_target_rot=z[f"{j}/root_target_rot"],
                wrist_target_pos=z[f"{j}/wrist_target_pos"], wrist_target_rot=z[f"{j}/wrist_target_rot"],
                ref_frames=rf - s, ref_best=int(np.flatnonzero(rf == int(sq("ref_best")))[0]),
                **{f"ref_{k}": sq(f"ref_{k}") for k in REF_KEYS}, hand_vertex_ids=hv))
    return out


REF_KEYS = ("right_hand_pose", "right_hand_pose_captured", "wrist_pos_obj", "wrist_rot_obj", "hand_rot_obj",
            "hand_points_obj", "contact_joints", "contact_vertices", "object_transl", "object_global_orient",
            "wrist_pos", "wrist_rot")


def pose_stats(results: list, percentiles=(1.0, 99.0)) -> dict:
    """Per SMPL-X joint (55) angle statistics over all frames of ``results`` (the whole dataset):
    axis-angle components and intrinsic XYZ Euler angles (scipy 'XYZ': R = Rx(a) Ry(b) Rz(c), the
    order of three successive hinges x, y, z), min / max / mean / std and the given percentiles."""
    if not results:
        raise ValueError("pose_stats: no sequences to take joint statistics from")
    aa = np.concatenate([fullpose_matrix(r.params) for r in results])        # (N, 55, 3)
    eul = Rotation.from_rotvec(aa.reshape(-1, 3)).as_euler("XYZ").reshape(aa.shape)
    lo, hi = percentiles
    out = {"n_frames": np.int64(aa.shape[0]), "percentiles": np.asarray(percentiles, np.float64)}
    for name, a in (("axis_angle", aa), ("euler_xyz", eul)):
        out[f"{name}_min"], out[f"{name}_max"] = a.min(0), a.max(0)
        out[f"{name}_mean"], out[f"{name}_std"] = a.mean(0), a.std(0)
        out[f"{name}_p_lo"], out[f"{name}_p_hi"] = np.percentile(a, lo, axis=0), np.percentile(a, hi, axis=0)
    return out
