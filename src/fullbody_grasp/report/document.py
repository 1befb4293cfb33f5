"""``reports/<p>/report.md``: the tables, the figures, the videos, with relative links.

``render_report`` only assembles text from what it is given (tables from ``report.markdown``,
figure and video paths relative to the report's folder with their captions); the
``make_report`` stage decides what exists. Every caption names the profile and data source.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from . import markdown, tables
from . import budget as B


@dataclass
class Figure:
    path: Path            # absolute
    caption: str          # Markdown; links in it are relative to the figure's folder (made relative to the report)
    link: Path = None     # absolute: the image links to it (e.g. a GIF to its MP4)


def _rel(path: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(path), Path(base))).as_posix()


def _alt(caption: str) -> str:
    """Alt text: the caption up to its first period, without Markdown links."""
    import re

    return re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", caption).split(". ")[0].replace("`", "")


def _relink(caption: str, figure_dir: Path, report_dir: Path) -> str:
    """Links in a caption written relative to the figure's folder, made relative to the report."""
    import re

    def fix(m):
        target = m.group(2)
        if "://" in target or target.startswith("#"):
            return m.group(0)
        return f"[{m.group(1)}]({_rel(Path(figure_dir) / target, report_dir)})"

    return re.sub(r"\[([^\]]*)\]\(([^)]*)\)", fix, caption)


def render_report(ms: tables.MetricsSet, paper: dict, report_dir: Path, data_source: str,
                  training: list[Figure], evaluation: list[Figure], videos: list[Figure], notes: list[str]) -> str:
    """The Markdown text of the report (links relative to ``report_dir``)."""

    p = ms.profile
    pb = ms.paper_budget or B.paper_budget()
    out = [f"# Full-body hand-object interaction synthesis: reproduction report (profile `{p}`)", "",
           B.first_paragraph(ms.budgets, pb, ms.main, p) + " "
           f"Profile **{p}**, data: **{data_source}**. Numbers are ours, computed by this pipeline from "
           f"`results/{p}/eval/**/metrics.json`, in the columns labelled \"ours\"; the paper's (Braun et al., "
           "3DV 2024, on GRAB) only in the columns labelled \"paper\""
           + ("; they are not comparable with ours, which are computed on synthetic data" if data_source == "synthetic" else "")
           + ". The LaTeX versions of the same tables: "
           f"[`paper_tables/{p}/`]({_rel(Path(ms.eval_root).parents[2] / 'paper_tables' / p, report_dir)}/).", ""]
    if notes:
        out += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    out += ["## Training budget", "",
            f"What each training stage ran (its `summary.json`; env-steps = iterations x worlds x steps per "
            f"iteration), beside the paper's budget. Curves: `tensorboard --logdir results/{p}`.", "",
            B.section(ms.budgets, pb, Path(ms.eval_root).parents[2])]
    out += ["## Tables", ""]
    for title, text in markdown.all_tables(ms, paper):
        out += [f"### {title}", "", text]
    for head, figs in (("Evaluation figures", evaluation), ("Training curves", training), ("Videos", videos)):
        out += [f"## {head}", ""]
        if not figs:
            out += ["None available for this profile (the stages that make them have not run).", ""]
        for f in figs:
            img = f"![{_alt(f.caption)}]({_rel(f.path, report_dir)})"
            cap = _relink(f.caption, Path(f.path).parent, report_dir)
            out += [f"[{img}]({_rel(f.link, report_dir)})" if f.link else img, "", f"*{cap}*", ""]
    return "\n".join(out).rstrip() + "\n"
