"""Render and export single motions: shared by the render_rollouts stage and ``fbg show``.

``Assets`` loads what every render of a profile needs (body model, right-hand vertex ids, object
meshes, the table); ``render_motion`` draws one or more motions as rows of one video and writes
the MP4/GIF/PNG (and the first motion's .npz/.rrd exports); ``show`` finds a clip by name among
the evaluated rollouts of a variant or the ground-truth test clips and does that for it.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Optional
from ..files import read_json

from ..data.preprocess_io import load_clips, read_index
from ..eval.ground_truth import at_policy_rate, load_object_mesh
from .export import body_model, clip_motion, mesh_clip, rollout_motions, safe_name, vertices
from . import export, render
from ..eval import results
from ..eval.hand import hand_mesh_from_weights



class Assets:
    """What every render of one profile shares: the body model, hand ids, object meshes, table."""

    def __init__(self, cfg, root: Path):
        import json

        self.cfg, self.root = cfg, root
        self.model = body_model(root / "body_model")
        self.faces = self.model.faces.astype("int64")
        self.hand_ids = hand_mesh_from_weights(self.model.lbs_weights.numpy(), self.faces,
                                               cfg.eval.hand_joint_ids).vertex_ids
        self.table = read_json(root / "objects" / "table.json")
        self._objects: dict = {}

    def object_mesh(self, name: str):
        if name not in self._objects:
            self._objects[name] = load_object_mesh(self.root / "dataset", name)
        return self._objects[name]

    def mesh_clip(self, motion, label: str):
        v, f = self.object_mesh(motion.object_name)
        return mesh_clip(motion, vertices(self.model, motion.params), self.faces, self.hand_ids, v, f,
                         self.table["extents"], self.cfg.eval.contact_m, label)


def ground_truth_motions(cfg, root: Path, split: str, table: dict) -> dict:
    return {c.name: clip_motion(at_policy_rate(c, cfg.sim.policy_hz), table["top_center_local"], {"profile": cfg.profile})
            for c in load_clips(root / "preprocessed", split, None)}


def label(motion, source: str, profile: str) -> str:
    ok = ""
    if motion.kind == "policy rollout":
        ok = "success" if motion.meta.get("success") else "no success"
        if "terminated_at_frame" in motion.meta:
            ok += f", terminated at frame {motion.meta['terminated_at_frame']}"
        ok = f" ({ok})"
    return f"{motion.kind}{ok}\n{motion.name}; profile {profile}, data {source}"


def render_motion(assets: Assets, motions: list, stem: Path, source: str, write_exports: Path = None) -> dict:
    """Render ``motions`` as rows of one video (files ``stem``.mp4/.gif/.png); export the first
    (npz + rrd) under ``write_exports`` when given. Returns the index entry."""
    cfg = assets.cfg
    clips = [assets.mesh_clip(m, label(m, source, cfg.profile)) for m in motions]
    r = cfg.render
    frames = list(render.render_frames(clips, (r.view_width, r.view_height), r.closeup_m))
    n = render.write_mp4(frames, stem.with_suffix(".mp4"), cfg.sim.policy_hz, r.mp4_crf)
    # the hand-and-object view of every row side by side: the rollout beside its ground truth
    render.write_gif(frames, stem.with_suffix(".gif"), cfg.sim.policy_hz, r.gif_stride, r.gif_scale,
                     (r.view_height, r.view_width), r.gif_colors, rows_side_by_side=len(clips))
    still = render.still_frame(*clips)
    render.write_png(frames[still], stem.with_suffix(".png"))
    entry = {"clip": motions[0].name, "object": motions[0].object_name, "rows": [m.kind for m in motions],
             "frames": n, "frames_per_row": [c.n_frames for c in clips], "fps": cfg.sim.policy_hz,
             "still_frame": still, "success": motions[0].meta.get("success"),
             "files": [stem.with_suffix(s).name for s in (".mp4", ".gif", ".png")]}
    if write_exports is not None:
        m, v = motions[0], assets.object_mesh(motions[0].object_name)
        base = write_exports / export.safe_name(m.name)
        export.write_smplx_npz(m, base.with_suffix(".npz"), *v, assets.table["extents"])
        export.write_rrd(m, clips[0], base.with_suffix(".rrd"), r.force_scale_m_per_n)
        entry["exports"] = [base.with_suffix(s).name for s in (".npz", ".rrd")]
    return entry


def find_motions(cfg, root: Path, clip: str, variant: str, split: Optional[str], ground_truth: bool) -> tuple:
    """(rows to render, split) for ``clip``: the variant's rollout (if evaluated and not
    ``ground_truth``) with the ground truth beside it, else the ground truth alone."""
    import json

    table = read_json(root / "objects" / "table.json")
    splits = [split] if split else ["goal_test", "s10_test"]
    known = []
    for s in splits:
        gt = ground_truth_motions(cfg, root, s, table)
        known += list(gt)
        rows = []
        npz = results.ours_path(root / "eval", variant, s).parent / "rollouts.npz"
        if not ground_truth and npz.is_file():
            roll = {m.name: m for m in rollout_motions(npz, cfg.sim.policy_hz)}
            known += [n for n in roll if n not in gt]
            if clip in roll:
                rows.append(roll[clip])
        if clip in gt:
            rows.append(gt[clip])
        if rows:
            return rows, s
    raise KeyError(f"clip '{clip}' not found in the test splits {splits} of {root} (rollouts of variant "
                   f"{variant} and ground truth); known clips: {', '.join(sorted(set(known))) or 'none'}. "
                   "Run `fbg show --list` to list them")


def list_clips(cfg, root: Path, variant: str) -> list[str]:
    import json

    table = read_json(root / "objects" / "table.json")
    out = []
    for s in ("goal_test", "s10_test"):
        npz = results.ours_path(root / "eval", variant, s).parent / "rollouts.npz"
        roll = {m.name for m in rollout_motions(npz, cfg.sim.policy_hz)} if npz.is_file() else set()
        for name in ground_truth_motions(cfg, root, s, table):
            out.append(f"{s}\t{name}\t{'rollout + ground truth' if name in roll else 'ground truth only'}")
    return out


def show(cfg, root: Path, clip: str, out_dir: Path, variant: str = "full", split: Optional[str] = None,
         ground_truth: bool = False, open_viewer: bool = False) -> dict:
    """Write ``out_dir/<clip>.{mp4,gif,png,npz,rrd}`` for one clip; optionally open the .rrd in rerun."""
    rows, s = find_motions(cfg, root, clip, variant, split, ground_truth)
    source = read_index(root / "preprocessed").get("data_source", "unknown")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    entry = render_motion(Assets(cfg, root), rows, out_dir / safe_name(clip), source, out_dir)
    entry["split"] = s
    entry["paths"] = [str(out_dir / f) for f in entry["files"] + entry["exports"]]
    if open_viewer:
        rrd = out_dir / entry["exports"][1]
        exe = shutil.which("rerun")
        if exe is None:
            raise FileNotFoundError(f"rerun viewer not found on PATH; open {rrd} with `rerun {rrd}` where rerun-sdk "
                                    "is installed (pip install rerun-sdk), or load the .npz in aitviewer")
        subprocess.Popen([exe, str(rrd)])
    return entry
