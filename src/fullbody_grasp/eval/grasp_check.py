"""Physical-plausibility check of generated *training* grasps: a synthetic training sequence is
kept only if its grasp holds with a squeezing PD. Test sequences are never checked (the
generator keeps them as generated, ``synthetic.generate_dataset``): the ground-truth rows must
not measure a filter (issue 23).

The check is its own protocol, not the evaluation's: the fingers' PD targets are closed
``cfg.data.synthetic.grasp_check_close_offset_rad`` (0.4 rad) beyond the pose, where the
evaluation holds the pose itself (SPEC decision 10). It puts the candidate on the body as the
training references will have it: the candidate is put on
the neutral body exactly as ``preprocess`` will put it (pose kept, pelvis kept
(``neutral_transl``), feet on the floor (``ground_offsets``), object moved by the thumb-joint
offset at the best reference frame (``thumb_offset``, ``reference_frame``)), and its best
reference frame (the approaching grasp) and the last frame of its test clip (manipulation,
``preprocess.clip_windows``) go through the one PD hold
of the kinematic rows (``eval.hold.kinematic_hold``: the project's own PD, table removed,
root free, contact-sensor drop test) but with the squeeze above, on the neutral humanoid
with wide-open joint limits (the final humanoid's limits contain the whole dataset's pose range,
``humanoid.limits``) and the object prepared as ``prepare_objects`` prepares it (same CoACD
cache, so that stage reuses the hulls). A candidate is kept when both frames hold for
``success_hold_seconds``.

The check runs on the CPU on every profile (``DEVICE``), whatever ``run.device`` says: the dataset is a
data stage's output, the same bytes whether a CPU machine or a GPU machine builds it (the gpu profile's
data is built on a CPU machine and carried to the GPU; docs/decisions.md "Data stages on the CPU").

    checker = GraspChecker(cfg, model_file, work_dir)
    ok = checker.check(rows)      # rows: ``synthetic._generate_one`` summaries
    why = checker.check_reasons(rows)   # None (kept) or the rejection reason per row

It lives in ``eval`` (it holds grasps with ``eval.hold``, on ``humanoid`` and ``objects`` outputs) and is
injected into data generation: ``data.synthetic.generate_dataset(..., checker=GraspChecker(...))``.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import torch

from ..data import kinematics as K
from ..data.preprocess_align import ground_offsets, neutral_transl, thumb_offset
from ..data.preprocess_refs import eval_clip_start, first_contact_frame, frames_per, reference_frame
from ..humanoid.build import build_humanoid
from ..log import get_logger
from ..objects import prepare_object
from .hold_parallel import kinematic_hold_parallel

log = get_logger("eval.grasp_check")
THUMB = 54     # SMPL-X right_thumb3 (preprocess.align_joint's default)
DEVICE = "cpu"  # the check's simulator device on every profile (see the module docstring)


class GraspChecker:
    def __init__(self, cfg, model_file, work_dir, cache_dir=None, workers: int = 1):
        self.workers = int(workers)      # processes holding objects in parallel (same result as 1)
        self.cfg, self.model_file, self.work = cfg, Path(model_file), Path(work_dir)
        self.cache = Path(cache_dir) if cache_dir else None
        self._humanoid = None
        self._objects: set = set()
        self.buf = K.load_smplx_buffers(str(model_file))
        self.vt_n = self.buf["v_template"].numpy().astype(np.float64)

    def humanoid(self) -> Path:
        """The neutral humanoid (built once), joint limits wide open."""
        if self._humanoid is not None:
            return self._humanoid
        d = self.work / "humanoid"
        d.mkdir(parents=True, exist_ok=True)
        # limits wide open: the final humanoid's limits contain every pose of the dataset (its range
        # + margin, humanoid.limits), so a limit is not what this check may fail a grasp on
        wide = {k: [[-179.0, 179.0], [-89.0, 89.0], [-179.0, 179.0]] for k in self.cfg.humanoid.default_limits_deg}
        hc = dataclasses.replace(self.cfg.humanoid, default_limits_deg=wide)
        summary = build_humanoid(self.model_file, hc, d, pose_stats=None)
        (d / "summary.json").write_text(json.dumps(summary))
        self._humanoid = d
        return d

    def object(self, name: str, vertices: np.ndarray, faces: np.ndarray) -> Path:
        """The simulation-ready object (prepare_objects' recipe) under ``work/objects/<name>``."""
        import trimesh

        root = self.work / "objects"
        if name not in self._objects:
            src = self.work / "meshes" / f"{name}.ply"
            src.parent.mkdir(parents=True, exist_ok=True)
            trimesh.Trimesh(np.asarray(vertices), np.asarray(faces), process=False).export(src)
            prepare_object(src, root / name, self.cfg, cache_dir=self.cache)
            self._objects.add(name)
        return root

    def neutral_items(self, row: dict) -> list:
        """The candidate's hold items as preprocessing will present them on the neutral body:
        [(object, params, object_transl, object_rotvec)] at the best reference frame and at the last
        frame of the test clip preprocessing will cut from it (the frames the ground-truth check holds)."""
        pc, m = self.cfg.preprocess, row["motion"]
        fp = np.asarray(m["fullpose"], np.float64)
        T = len(fp)
        f0 = first_contact_frame(m["counts"])
        if f0 is None:
            return []
        best = reference_frame(m["counts"], f0, frames_per(pc.reference_window_seconds, m["fps"], "reference_window_seconds"),
                               pc.reference_frame_step)
        # the test clip preprocessing will cut ([start, start + W), preprocess.clip_windows) and its
        # last frame on the policy grid: the manipulation frame the ground-truth check holds
        W = frames_per(min(pc.window_seconds, pc.max_clip_seconds), m["fps"], "window_seconds")
        start = eval_clip_start(f0, best, frames_per(pc.test_approach_seconds, m["fps"], "test_approach_seconds"), W,
                                frames_per(pc.target_dt, m["fps"], "target_dt"))
        k = max(1, int(round(m["fps"] / self.cfg.sim.policy_hz)))
        last = start + ((min(start + W, T) - start - 1) // k) * k
        J_s = (self.buf["J_regressor"].numpy() @ np.asarray(row["vtemp"], np.float64))
        J_n = self.buf["J_regressor"].numpy() @ self.vt_n
        tn = neutral_transl(m["transl"], J_s[0], J_n[0])
        frames = [best, last]
        v = K.smplx_vertices(self.buf, self.vt_n, np.ascontiguousarray(fp[frames])) + tn[frames][:, None]
        dz = ground_offsets(v)
        par = [int(p) for p in self.buf["parents"]]
        R = K.aa_to_mat_t(torch.as_tensor(fp[[best]], dtype=torch.float32).reshape(1, 55, 3))
        up = np.array([0.0, 0.0, dz[0]])
        _, jn = K.fk_joints(R, torch.as_tensor(J_n, dtype=torch.float32), par, torch.as_tensor(tn[[best]] + up, dtype=torch.float32))
        _, js = K.fk_joints(R, torch.as_tensor(J_s, dtype=torch.float32), par,
                            torch.as_tensor(np.asarray(m["transl"])[[best]], dtype=torch.float32))
        off = thumb_offset(jn[0, pc.align_joint].numpy(), js[0, pc.align_joint].numpy())
        out = []
        for f, z in zip(frames, dz):
            params = {"transl": tn[f] + np.array([0.0, 0.0, z]), "global_orient": fp[f, :3], "body_pose": fp[f, 3:66],
                      "right_hand_pose": fp[f, 120:165]}
            out.append((row["object"], params, np.asarray(m["object_transl"][f], np.float64) + off,
                        np.asarray(m["object_global_orient"][f], np.float64)))
        return out

    @property
    def protocol(self) -> str:
        """How a grasp is checked (the dataset manifest records it)."""
        return ("training candidates only (test sequences are kept as generated): on the neutral "
                "body as preprocess presents it, the best reference frame and the clip's last frame "
                f"held with the PD for {self.cfg.eval.success_hold_seconds} s, table removed, root "
                f"free, finger targets closed {self.cfg.data.synthetic.grasp_check_close_offset_rad} rad "
                "(a plausibility filter for training data, not the evaluation's protocol; "
                "eval/grasp_check.py)")

    def check_reasons(self, rows: list) -> list:
        """Per row None (both frames held) or the rejection reason of its first failing frame:
        'no_right_hand_contact', '<frame>_dropped_to_floor' (the object touched the floor within
        the hold) or '<frame>_slipped_out_of_hand' (lost hand contact without touching the floor
        first), frame in reference_frame | last_frame."""
        hdir = self.humanoid()
        items, owner = [], []
        odir = None
        for i, r in enumerate(rows):
            odir = self.object(r["object"], *r["object_mesh"])
            for k, it in enumerate(self.neutral_items(r)):
                items.append(it)
                owner.append((i, ("reference_frame", "last_frame")[k]))
        out: list = ["no_right_hand_contact"] * len(rows)
        if not items:
            return out
        res = kinematic_hold_parallel(self.cfg, hdir, odir, items, DEVICE, self.workers,
                                      close_offset_rad=self.cfg.data.synthetic.grasp_check_close_offset_rad)
        for i in range(len(rows)):
            got = [(name, h) for h, (o, name) in zip(res, owner) if o == i]
            if not got:
                continue
            bad = [(name, h) for name, h in got if not h["success"]]
            if not bad:
                out[i] = None
                continue
            name, h = bad[0]
            floor_first = h["first_floor_step"] >= 0 and (h["first_release_step"] < 0
                                                          or h["first_floor_step"] <= h["first_release_step"])
            out[i] = f"{name}_{'dropped_to_floor' if floor_first else 'slipped_out_of_hand'}"
        return out

    def check(self, rows: list) -> list:
        """Hold success per row (both of its frames held)."""
        return [why is None for why in self.check_reasons(rows)]
