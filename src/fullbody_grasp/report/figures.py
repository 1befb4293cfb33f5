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
import matplotlib.ticker  # noqa: E402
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


MISSING_COLOR = "#ffffff"


def _bars(ax, labels: list, ours: list, paper: Optional[list], title: str) -> None:
    """Pairs of bars (ours, paper). Missing and zero differ: a missing value is an empty hatched bar
    labelled "missing", a zero a bar of height 0 labelled "0"."""
    x = np.arange(len(labels))
    w = 0.38 if paper is not None else 0.6
    vals = [v for v in list(ours) + list(paper or []) if v is not None]
    top = max([abs(float(v)) for v in vals] + [0.0]) or 1.0
    ax.set_ylim(min(0.0, min([float(v) for v in vals], default=0.0)), top * 1.25)
    for series, off, color, name in ((ours, -w / 2 if paper is not None else 0.0, OURS_COLOR, "ours"),
                                     (paper, w / 2, PAPER_COLOR, "paper")):
        if series is None:
            continue
        ax.bar(x + off, [np.nan if v is None else v for v in series], w, color=color, label=name)
        for xi, v in zip(x, series):
            if v is None:   # not computed / not provided: an outlined placeholder, never a zero bar
                ax.bar(xi + off, top * 0.25, w, color=MISSING_COLOR, edgecolor="#888888", hatch="///", lw=0.6)
                ax.text(xi + off, top * 0.27, "missing", ha="center", va="bottom", fontsize=6, rotation=90,
                        color="#555555")
            elif float(v) == 0.0:
                ax.text(xi + off, 0, "0", ha="center", va="bottom", fontsize=7)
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
        ax.set_ylim(0, 1.3)
        ax.set_ylabel("fraction", fontsize=8)
    axes[0].legend(fontsize=8)
    fig.suptitle((title or "Per object (GOAL test set)") + "\nhatched: missing (not computed / object not in our split)",
                 fontsize=9)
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
    fig.suptitle((title or "Tab. 1: ours vs paper") + "; hatched: missing (not computed or not provided), 0: zero",
                 fontsize=10)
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


# readable names and units of the curve tags (rsl-rl's Train/ and Loss/ tags, the envs' LOG_KEYS; the
# group prefix (HOI/, Episode//body/, ...) is stripped first). tests/report/test_report_figures.py checks that every
# tag an env declares has an entry here.
REWARD = "reward per step"
FRACTION = "fraction of worlds"
CURVE_LABELS = {
    "Train/mean_reward": ("Mean episode return", "sum of rewards per episode"),
    "Train/mean_episode_length": ("Mean episode length", "policy steps"),
    "Loss/value": ("Value-function loss", "MSE"),
    "Loss/surrogate": ("PPO surrogate loss", "loss"),
    "Loss/entropy": ("Policy entropy", "nats"),
    "Loss/learning_rate": ("Learning rate", "step size"),
    "Loss/style_reward": ("Style reward (discriminator)", REWARD),
    "Loss/encoder_reward": ("Skill-encoder reward", REWARD),
    "Loss/disc_acc_demo": ("Discriminator accuracy, reference motion", "fraction correct"),
    "Loss/disc_acc_policy": ("Discriminator accuracy, policy motion", "fraction correct"),
    "Loss/grad_penalty": ("Discriminator gradient penalty", "loss"),
    "Loss/disc_loss": ("Discriminator loss", "loss"),
    "Loss/enc_loss": ("Skill-encoder loss", "loss"),
    "Loss/diversity": ("Latent diversity loss", "loss"),
    "Loss/target_guidance": ("Target-guidance loss", "loss"),
    "r_x": ("r_x: hand joint positions", REWARD),
    "r_theta": ("r_θ: hand joint rotations", REWARD),
    "r_c_mask": ("r_c,mask: contact pattern", REWARD),
    "r_c_force": ("r_c,force: contact force", REWARD),
    "r_c_tab": ("r_c,tab: no table contact", REWARD),
    "r_c": ("r_c: contact (mask + force + table)", REWARD),
    "r_xi": ("r_ξ: root and wrist targets", REWARD),
    "r_reg": ("r_reg: smoothness", REWARD),
    "r_T": ("r_T: task reward (sum of terms)", REWARD),
    "r_S": ("r_S: style reward (priors' discriminators)", REWARD),
    "r_S_body": ("r_S, body discriminator", REWARD),
    "r_S_hand": ("r_S, hand discriminator", REWARD),
    "r_HO": ("r_HO = w_T r_T + w_S r_S", REWARD),
    "contact_ratio": ("Target contacts made", "fraction of target contacts"),
    "hand_object_contact": ("Hand touches object", FRACTION),
    "wrist_object_dist": ("Wrist-object distance", "m"),
    "eta": ("η: target-guidance mix", "fraction"),
    "held_raised": ("Object held raised", FRACTION),
    "targets_reached": ("Trajectory targets reached", "targets per world"),
    "targets_active": ("Trajectory targets active (after the grasp)", "share of worlds"),
    "tpose_start": ("Episodes started in the evaluation T-pose", "share of worlds"),
    "fell": ("Humanoid fell", FRACTION),
    "dropped": ("Object dropped", FRACTION),
    "terminated": ("Episodes terminated", FRACTION),
    "root_target_dist": ("Root-target distance", "m"),
    "wrist_target_dist": ("Wrist-target distance", "m"),
    "fall_rate": ("Fall rate", FRACTION),
}
FIRST_CURVES = ("Train/mean_reward", "Train/mean_episode_length")   # always plotted first when logged


def _curve_key(tag: str) -> tuple[str, Optional[str]]:
    """(the CURVE_LABELS key of ``tag``, its term-table kind: None, 'weighted' or 'episode' (tasks.terms's
    ``<prefix>weighted/<term>``, ``<prefix>episode/<term>``))."""
    if tag in CURVE_LABELS:
        return tag, None
    parts = [p for p in tag.split("/") if p and p != "Episode"]
    kind = next((k for k in ("weighted", "episode") if k in parts[:-1]), None)
    return (parts[-1] if parts else tag), kind


def curve_label(tag: str) -> Optional[tuple[str, str]]:
    """(readable title, y-axis label) of a curve tag; None when the tag has no entry in CURVE_LABELS."""
    key, kind = _curve_key(tag)
    if key not in CURVE_LABELS:
        return None
    title, unit = CURVE_LABELS[key]
    group = [p for p in tag.split("/") if p and p not in ("Episode", "weighted", "episode", key)]
    where = f" [{group[0]}]" if group and group[0] not in ("HOI", "Train", "Loss") else ""
    if kind == "episode":
        return f"weighted {title}, summed over the last episode" + where, "reward per episode"
    return (f"weighted {title}" if kind else title) + where, unit


def curve_order(scalars: dict, tags: Optional[list]) -> list:
    """Mean return and episode length first (when logged), then ``tags`` (default: every tag, sorted)."""
    rest = [t for t in (tags or sorted(scalars)) if t in scalars and t not in FIRST_CURVES]
    return [t for t in FIRST_CURVES if t in scalars] + list(dict.fromkeys(rest))


def plot_training_curves(scalars: dict, path: Path, tags: Optional[list] = None, title: str = "",
                         max_panels: int = 40) -> Path:
    """One panel per curve: mean episode return and length first, then ``tags`` (all tags, sorted, when
    None; at most ``max_panels``), each titled with its readable name (``curve_label``; the raw tag below)
    and its unit on the y-axis. Few points (a smoke run) are drawn as markers, and the title says how
    many iterations were logged."""
    tags = curve_order(scalars, tags)[:max_panels]
    if not tags:
        raise ValueError(f"no scalars to plot (available: {', '.join(sorted(scalars)) or 'none'})")
    n = len(tags)
    ncol = min(4, n)
    nrow = int(np.ceil(n / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.3 * ncol, 2.5 * nrow + 0.6), squeeze=False, layout="constrained")
    points = 0
    for ax, tag in zip(axes.flat, tags):
        s, v = scalars[tag]
        points = max(points, len(s))
        ax.plot(s, v, lw=1.2, color=OURS_COLOR, marker="o" if len(s) <= 20 else None, ms=3)
        name, unit = curve_label(tag) or (None, "value")
        ax.set_title(f"{name}\n{tag}" if name else tag, fontsize=8)
        ax.set_ylabel(unit, fontsize=7)
        ax.set_xlabel("iteration", fontsize=7)
        ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
        ax.ticklabel_format(axis="y", useOffset=False)       # values as logged, no "+9.999e-1" offset
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3, lw=0.5)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    head = title or "Training curves"
    fig.suptitle(f"{head}\n{points} logged iteration{'s' if points != 1 else ''} (all logs: tensorboard --logdir "
                 "results/<profile>)", fontsize=10)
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
