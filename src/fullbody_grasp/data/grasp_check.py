"""Simulator check of generated grasps: a synthetic sequence is kept only if its grasp holds.

Each candidate's grasp frame (end of the finger closure) and last frame are put into the
simulator exactly as the ground-truth check does (``eval.hold.kinematic_success``: the project's
own PD, table removed, root free, finger targets closed ``cfg.eval.hold_close_offset_rad``), on a
humanoid built from *that subject's* shaped template (the clip is on the subject's body; the
neutral conversion happens later, in preprocess) with wide-open joint limits (the final
humanoid's limits contain the whole dataset's pose range, ``humanoid.limits``), and the object prepared as ``prepare_objects`` prepares it (same CoACD cache, so the later
stage reuses the hulls). A candidate is kept when both frames hold for ``success_hold_seconds``.

    checker = GraspChecker(cfg, model_file, work_dir)
    ok = checker.check(rows)      # rows: generator summaries with their 'hold' items
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from ..log import get_logger

log = get_logger("data.grasp_check")


class GraspChecker:
    def __init__(self, cfg, model_file, work_dir, cache_dir=None):
        self.cfg, self.model_file, self.work = cfg, Path(model_file), Path(work_dir)
        self.cache = Path(cache_dir) if cache_dir else None
        self._humanoids: dict = {}
        self._objects: set = set()

    def humanoid(self, subject: str, vtemp: np.ndarray) -> Path:
        """The humanoid of the subject's template (built once per subject)."""
        if subject in self._humanoids:
            return self._humanoids[subject]
        from ..humanoid.build import build_humanoid

        d = self.work / "humanoids" / subject
        d.mkdir(parents=True, exist_ok=True)
        with np.load(self.model_file, allow_pickle=True) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["v_template"] = np.asarray(vtemp, arrays["v_template"].dtype)
        mfile = d / "SMPLX_SUBJECT.npz"
        np.savez(mfile, **arrays)
        # limits wide open: the final humanoid's limits contain every pose of the dataset (its range
        # + margin, humanoid.limits), so a limit is not what this check may fail a grasp on
        wide = {k: [[-179.0, 179.0], [-89.0, 89.0], [-179.0, 179.0]] for k in self.cfg.humanoid.default_limits_deg}
        hc = dataclasses.replace(self.cfg.humanoid, default_limits_deg=wide)
        summary = build_humanoid(mfile, hc, d, pose_stats=None)
        (d / "summary.json").write_text(json.dumps(summary))
        self._humanoids[subject] = d
        return d

    def object(self, name: str, vertices: np.ndarray, faces: np.ndarray) -> Path:
        """The simulation-ready object (prepare_objects' recipe) under ``work/objects/<name>``."""
        import trimesh

        from ..objects import prepare_object

        root = self.work / "objects"
        if name not in self._objects:
            src = self.work / "meshes" / f"{name}.ply"
            src.parent.mkdir(parents=True, exist_ok=True)
            trimesh.Trimesh(np.asarray(vertices), np.asarray(faces), process=False).export(src)
            prepare_object(src, root / name, self.cfg, cache_dir=self.cache)
            self._objects.add(name)
        return root

    def check(self, rows: list) -> list:
        """Hold success per row (both of its frames held). Each row carries ``subject``,
        ``object``, ``vtemp``, ``object_mesh`` (vertices, faces) and ``hold``: a list of
        (object_name, params, object_transl, object_rotvec) items (``eval.hold.kinematic_success``)."""
        from ..eval.hold import kinematic_success

        out = [False] * len(rows)
        by_subject: dict = {}
        for i, r in enumerate(rows):
            by_subject.setdefault(r["subject"], []).append(i)
        for subj, idx in sorted(by_subject.items()):
            hdir = self.humanoid(subj, rows[idx[0]]["vtemp"])
            items, owner = [], []
            for i in idx:
                odir = self.object(rows[i]["object"], *rows[i]["object_mesh"])
                for it in rows[i]["hold"]:
                    items.append(it)
                    owner.append(i)
            ok = kinematic_success(self.cfg, hdir, odir, items, self.cfg.run.device)
            for i in idx:
                out[i] = all(s for s, o in zip(ok, owner) if o == i)
        return out
