"""The report's clip-by-clip section: per test split a table with one row per evaluated rollout
(its scores from ``per_clip.json``) and, in the same row, the still of its rendered video
(``reports/<p>/renders/<split>/<clip>.png``) with links to the MP4, the GIF and the exports.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..eval.score import UNITS
from ..files import read_json
from .render import CONTACT_HALO_M

COLUMNS = [("approaching", "ttr"), ("manipulation", "ttr"), ("approaching", "gd"), ("approaching", "iv"),
           ("manipulation", "iv"), ("manipulation", "cr")]


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path), Path(base))).as_posix()


def _cell(v, key: str) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{float(v) * UNITS[key][1]:.3g}"


def split_table(index: dict, per_clip: list, render_dir: Path, report_dir: Path, repo_root: Path) -> list[str]:
    """Markdown lines: the table of one split."""
    rows = {r["name"]: r for r in per_clip}
    head = [("still (policy rollout above, ground truth below; red: hand vertices within 5 mm of the object and the "
             f"skin within {100 * CONTACT_HALO_M:.1f} cm of them)"), "clip",
            "object", "success"] + [f"{p[:5]}. {k.upper()} ({UNITS[k][0]})" for p, k in COLUMNS] + ["video", "exports"]
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in index["clips"]:
        mp4, gif, png = (render_dir / f for f in c["files"])
        r = rows.get(c["clip"], {})
        ok = r.get("manipulation.success", r.get("approaching.success", c.get("success")))
        vals = ["n/a" if ok is None else ("yes" if ok else "no")] + [_cell(r.get(f"{p}.{k}"), k) for p, k in COLUMNS]
        exports = " ".join(f"[{Path(e).suffix[1:]}]({_rel(repo_root / e, report_dir)})" for e in c.get("exports", []))
        out.append("| " + " | ".join([f"![{c['clip']}]({_rel(png, report_dir)})", f"`{c['clip']}`", c["object"]] + vals
                                     + [f"[MP4]({_rel(mp4, report_dir)}) ({c['frames']} frames, {c['fps']} fps), "
                                        f"[GIF]({_rel(gif, report_dir)})", exports]) + " |")
    return out


def gallery_section(report_dir: Path, eval_root: Path, splits: list, repo_root: Path, variant: str = "full") -> str:
    """The section's Markdown ('' when no split has renders)."""
    parts = []
    for split in splits:
        d = Path(report_dir) / "renders" / split
        idx = d / "index.json"
        if not idx.is_file():
            continue
        index = read_json(idx)
        pc = Path(eval_root) / variant / split / "per_clip.json"
        per_clip = read_json(pc) if pc.is_file() else []
        parts += [f"### {split}: variant {variant}, profile {index['profile']}, data {index['data_source']}", "",
                  *split_table(index, per_clip, d, report_dir, repo_root), ""]
    if not parts:
        return ""
    intro = ("Every evaluated rollout of variant full, rendered headless (SMPL-X body with fingers, object, table; "
             "a fixed view of hand and object and a hand close-up; one frame per policy step). Open the exports "
             "in other tools: `.npz` = SMPL-X parameters (docs/data_format.md), `.rrd` = rerun recording "
             "(`rerun FILE.rrd`; exports live under results/, not in git: `make run` writes them). `fbg show CLIP` "
             "writes them for one clip. Scores from `per_clip.json`; n/a: that phase did not occur (no grasp).")
    return "\n".join(["## Rollouts clip by clip", "", intro, "", *parts]).rstrip() + "\n"
