"""Training curves from a run's tensorboard events: a JSON of the scalars and a byte-stable PNG."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional, Sequence

PRIOR_TAGS = ("Loss/style_reward", "Loss/encoder_reward", "Loss/disc_acc_demo", "Loss/disc_acc_policy",
              "Loss/grad_penalty", "Train/mean_episode_length", "Perf/total_fps")


def read_scalars(log_dir: Path, tags: Optional[Sequence[str]] = None) -> dict[str, list[tuple[int, float]]]:
    """{tag: [(step, value), ...]} of every (or the given) scalar in ``log_dir``'s event files."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    if not any(Path(log_dir).glob("events.out.tfevents.*")):
        raise FileNotFoundError(f"{log_dir}: no tensorboard event files; train first (the stage writes them there)")
    ea = EventAccumulator(str(log_dir), size_guidance={"scalars": 0})
    ea.Reload()
    have = ea.Tags()["scalars"]
    return {t: [(e.step, e.value) for e in ea.Scalars(t)] for t in (tags or have) if t in have}


def plot_curves(log_dir: Path, png: Path, tags: Sequence[str] = PRIOR_TAGS, title: str = "",
                json_out: Optional[Path] = None) -> dict:
    """One panel per tag; PNG written without timestamps (same data -> same bytes)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_scalars(log_dir, tags)
    n = max(len(data), 1)
    cols = min(n, 3)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows), squeeze=False)
    for ax, (tag, pts) in zip(axes.flat, data.items()):
        ax.plot([s for s, _ in pts], [v for _, v in pts], lw=1.2)
        ax.set_title(tag, fontsize=9)
        ax.set_xlabel("iteration", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(data):]:
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100, metadata={"Software": None})
    plt.close(fig)
    if json_out is not None:
        Path(json_out).write_text(json.dumps(data, indent=1))
    return data
