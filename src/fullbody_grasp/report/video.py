"""Animated GIFs of rollouts for the report (matplotlib + PillowWriter, CPU only).

One panel per clip, a 3D view of: the body as the SMPL-X joint skeleton (policy rollouts:
the converted, smoothed SMPL-X joints; ground-truth clips: the clip's joints), the object as
points of its mesh at the recorded pose, the table top as a rectangle, the wrist target
trajectory (dashed) with the current target (red) and the right wrist (blue). The figure title
names the profile, data source and what is drawn ("policy rollout" or "ground truth").
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from ..bodymodel.skeleton import PARENTS  # noqa: E402

BODY_JOINTS = [j for j in range(55) if j not in (22, 23, 24) and not 25 <= j <= 39]   # no jaw/eyes/left fingers
RIGHT_WRIST = 21


@dataclass
class RenderClip:
    label: str
    joints: np.ndarray            # (T, 55, 3) world
    object_points: np.ndarray     # (N, 3) object frame
    object_pos: np.ndarray        # (T, 3)
    object_quat: np.ndarray       # (T, 4) x y z w
    table: Optional[dict]         # {xmin, xmax, ymin, ymax, top}
    targets: Optional[np.ndarray] = None        # (K, 3) wrist targets
    target_frames: Optional[np.ndarray] = None  # (K,)


def _bones() -> list:
    return [(j, int(PARENTS[j])) for j in BODY_JOINTS if PARENTS[j] >= 0 and PARENTS[j] in BODY_JOINTS]


def _limits(clip: RenderClip) -> tuple:
    pts = [clip.joints.reshape(-1, 3), clip.object_pos]
    if clip.targets is not None and len(clip.targets):
        pts.append(clip.targets)
    p = np.concatenate(pts)
    p = p[np.isfinite(p).all(1)]
    lo, hi = p.min(0), p.max(0)
    c, r = 0.5 * (lo + hi), 0.5 * float((hi - lo).max()) + 0.1
    return (c[0] - r, c[0] + r), (c[1] - r, c[1] + r), (0.0, 2 * r)


def write_gif(clips: list[RenderClip], path: Path, title: str, stride: int, fps: int, dpi: int) -> Path:
    """Write the GIF; every clip advances ``stride`` frames per GIF frame (the longest sets the length)."""
    if not clips:
        raise ValueError(f"{path}: no clips to draw")
    n = len(clips)
    fig = plt.figure(figsize=(3.2 * n, 3.6), dpi=dpi)
    fig.suptitle(title, fontsize=7)
    bones = _bones()
    artists = []
    for k, c in enumerate(clips):
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        xl, yl, zl = _limits(c)
        ax.set_xlim(*xl), ax.set_ylim(*yl), ax.set_zlim(*zl)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=18, azim=-60)
        ax.tick_params(labelsize=4, pad=0)
        ax.grid(False)                     # static grid lines only add bytes to every frame
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.pane.set_alpha(0.0)
        xs, ys = np.meshgrid(np.linspace(*xl, 2), np.linspace(*yl, 2))
        ax.plot_wireframe(xs, ys, np.zeros_like(xs), color="#bbbbbb", lw=0.5)   # the floor
        ax.set_title(c.label, fontsize=6)
        if c.table is not None:
            t = c.table
            xs = [t["xmin"], t["xmax"], t["xmax"], t["xmin"], t["xmin"]]
            ys = [t["ymin"], t["ymin"], t["ymax"], t["ymax"], t["ymin"]]
            ax.plot(xs, ys, [t["top"]] * 5, color="#8c6d46", lw=1.0)
        if c.targets is not None and len(c.targets):
            ax.plot(*c.targets.T, ls="--", color="#d62728", lw=0.6, alpha=0.6)
        lines = [ax.plot([], [], [], color="#444444", lw=1.0)[0] for _ in bones]
        obj = ax.plot([], [], [], ls="", marker=".", ms=1.0, color="#2ca02c")[0]
        wrist = ax.plot([], [], [], ls="", marker="o", ms=2.5, color="#1f77b4")[0]
        tgt = ax.plot([], [], [], ls="", marker="x", ms=3.0, color="#d62728")[0]
        artists.append((c, lines, obj, wrist, tgt))
    T = max(c.joints.shape[0] for c in clips)
    frames = list(range(0, T, max(1, int(stride))))

    def draw(f):
        out = []
        for c, lines, obj, wrist, tgt in artists:
            i = min(f, c.joints.shape[0] - 1)
            J = c.joints[i]
            for ln, (a, b) in zip(lines, bones):
                ln.set_data_3d([J[a, 0], J[b, 0]], [J[a, 1], J[b, 1]], [J[a, 2], J[b, 2]])
            P = Rotation.from_quat(c.object_quat[i]).apply(c.object_points) + c.object_pos[i]
            obj.set_data_3d(P[:, 0], P[:, 1], P[:, 2])
            wrist.set_data_3d([J[RIGHT_WRIST, 0]], [J[RIGHT_WRIST, 1]], [J[RIGHT_WRIST, 2]])
            if c.targets is not None and c.target_frames is not None and len(c.targets):
                due = np.flatnonzero(np.asarray(c.target_frames) <= i)
                if len(due):
                    p = c.targets[due[-1]]
                    tgt.set_data_3d([p[0]], [p[1]], [p[2]])
            out += lines + [obj, wrist, tgt]
        return out

    fig.tight_layout(rect=(0, 0, 1, 0.93))
    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(path, writer=PillowWriter(fps=int(fps)), dpi=dpi)
    plt.close(fig)
    return path


def sample_points(vertices: np.ndarray, n: int) -> np.ndarray:
    """``n`` evenly strided vertices (deterministic)."""
    v = np.asarray(vertices, float)
    if len(v) <= n:
        return v
    return v[np.linspace(0, len(v) - 1, n).astype(int)]
