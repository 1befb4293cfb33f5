"""Figures for the report: per-object bars, our metrics against the paper's, training curves.

Every PNG is byte-stable (same inputs -> same bytes): the Agg backend, fixed size and dpi, and
no software/date metadata (``metadata={"Software": None}``, NOTES "Pipeline").

Training curves come from tensorboard event files (what the RL stages log under their output
folder) or a CSV: either wide (``step,<tag1>,<tag2>,...``) or long (``step,tag,value``).
"""
from __future__ import annotations

import csv
from pathlib import Path
from typing import Optional

import matplotlib

from . import tables

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 100
OURS_COLOR, PAPER_COLOR = "#1f77b4", "#bbbbbb"


def _save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return path


def _bars(ax, labels: list, ours: list, paper: Optional[list], title: str) -> None:
    x = np.arange(len(labels))
    w = 0.38 if paper is not None else 0.6
    o = [np.nan if v is None else v for v in ours]
    ax.bar(x - (w / 2 if paper is not None else 0), o, w, color=OURS_COLOR, label="ours")
    for xi, v in zip(x, ours):
        if v is None:   # not computed: say so instead of drawing a zero bar
            ax.text(xi - (w / 2 if paper is not None else 0), 0, "n/a", ha="center", va="bottom", fontsize=7)
    if paper is not None:
        ax.bar(x + w / 2, [np.nan if v is None else v for v in paper], w, color=PAPER_COLOR, label="paper")
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    ax.set_title(title, fontsize=9)


def plot_per_object(per_object: dict, paper: Optional[dict], path: Path, title: str = "") -> Path:
    """Success and TTR per object (Tab. 5): ``per_object`` = {obj: {success, ttr}} (ours, may be
    empty), ``paper`` = reported.yaml's tab_trajectory_per_object or None."""
    objects = sorted(set(per_object) | set(paper or {}))
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    for ax, key, name in zip(axes, ("success", "ttr"), ("Success", "TTR")):
        ours = [(per_object.get(o) or {}).get(key) for o in objects]
        ref = [(paper.get(o) or {}).get(key) for o in objects] if paper else None
        _bars(ax, objects, ours, ref, name)
        ax.set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    fig.suptitle(title or "Per object (GOAL test set)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def plot_metrics_vs_paper(rows: list, path: Path, title: str = "",
                          metrics: tuple = ("success", "gd", "fs", "iv", "id", "ttr", "cr")) -> Path:
    """One panel per metric, a pair of bars (ours, paper) per row of Tab. 1. ``rows``:
    [(label, our values | None, paper values | None)] (``tables.evaluation_rows`` gives them)."""
    units = {"success": "", "gd": " [mm]", "fs": " [%]", "iv": " [cm$^3$]", "id": " [mm]", "ttr": "", "cr": ""}
    labels = [r[0] for r in rows]
    ncol = min(4, len(metrics))
    nrow = int(np.ceil(len(metrics) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol, 3.4 * nrow), squeeze=False)
    for ax, m in zip(axes.flat, metrics):
        ours = [(r[1] or {}).get(m) for r in rows]
        ref = [(r[2] or {}).get(m) for r in rows]
        _bars(ax, labels, ours, ref, m.upper() + units[m])
    for ax in list(axes.flat)[len(metrics):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title or "Tab. 1: ours vs paper", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# ----------------------------------------------------------------------------- training curves
def read_scalars(source: Path) -> dict:
    """{tag: (steps, values)} from a tensorboard run folder / event file, or a CSV file."""
    source = Path(source)
    if not source.exists():
        raise FileNotFoundError(f"{source}: no training log here (tensorboard events folder or CSV expected)")
    if source.suffix == ".csv":
        return _read_csv(source)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = [source] if source.is_file() else sorted(source.rglob("events.out.tfevents.*"))
    if not files:
        raise FileNotFoundError(f"{source}: no tensorboard event files (events.out.tfevents.*) found")
    out: dict = {}
    for f in files:
        acc = EventAccumulator(str(f), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags().get("scalars", []):
            ev = acc.Scalars(tag)
            steps, vals = out.get(tag, ([], []))
            out[tag] = (list(steps) + [e.step for e in ev], list(vals) + [e.value for e in ev])
    return {t: _sorted(s, v) for t, (s, v) in out.items()}


def _sorted(steps, vals):
    order = np.argsort(np.asarray(steps), kind="stable")
    return np.asarray(steps)[order], np.asarray(vals, dtype=float)[order]


def _read_csv(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "step" not in rows[0]:
        raise ValueError(f"{path}: expected a CSV with a 'step' column (wide: step,<tag>...; long: step,tag,value)")
    cols = list(rows[0])
    out: dict = {}
    if set(cols) == {"step", "tag", "value"}:
        for r in rows:
            s, v = out.setdefault(r["tag"], ([], []))
            s.append(int(float(r["step"])))
            v.append(float(r["value"]))
    else:
        for c in cols:
            if c == "step":
                continue
            pts = [(int(float(r["step"])), float(r[c])) for r in rows if r[c] not in ("", None)]
            out[c] = ([p[0] for p in pts], [p[1] for p in pts])
    return {t: _sorted(s, v) for t, (s, v) in out.items()}


def plot_training_curves(scalars: dict, path: Path, tags: Optional[list] = None, title: str = "",
                         max_panels: int = 12) -> Path:
    """One panel per tag (all tags, sorted, when ``tags`` is None; at most ``max_panels``)."""
    tags = [t for t in (tags or sorted(scalars)) if t in scalars][:max_panels]
    if not tags:
        raise ValueError(f"no scalars to plot (available: {', '.join(sorted(scalars)) or 'none'})")
    n = len(tags)
    ncol = min(3, n)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 2.6 * nrow), squeeze=False)
    for ax, tag in zip(axes.flat, tags):
        s, v = scalars[tag]
        ax.plot(s, v, lw=1.0, color=OURS_COLOR)
        ax.set_title(tag, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_xlabel("iteration", fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def write_eval_figures(ms, paper: dict, out_dir: Path) -> list[Path]:
    """The evaluation figures for the report from a ``tables.MetricsSet``: ``per_object.png``
    (Tab. 5, ours vs paper) and ``metrics_vs_paper.png`` (Tab. 1). Missing data shows as n/a."""
    out_dir = Path(out_dir)
    doc = ms.ours.get((ms.main, tables.PER_OBJECT_SPLIT))
    po = (doc or {}).get("per_object", {}) if doc and doc.get("provided") else {}
    rows = [(name, vals, pv) for _s, _g, name, _d, vals, pv in tables.evaluation_rows(ms, paper)]
    src = f"profile {ms.profile}"
    return [plot_per_object(po, paper["tab_trajectory_per_object"], out_dir / "per_object.png",
                            f"Per object, GOAL test set ({src}; grey: paper)"),
            plot_metrics_vs_paper(rows, out_dir / "metrics_vs_paper.png", f"Tab. 1 metrics ({src}; grey: paper)")]
