"""A picture of the body model for a person to look at: T-pose and a posed body, front and side.

Orthographic projections drawn with the painter's algorithm (triangles sorted back to front,
shaded by |n . view|) in a 2-D ``PolyCollection``: fast, no 3-D backend, and byte-stable (PNG
written with ``metadata={"Software": None}``, fixed figure size and dpi).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

# a readable test pose: arms lowered, left elbow bent, right hand closed, a step forward
DEMO_POSE = {  # SMPL-X joint index -> axis-angle (rad), in the parent frame of the T-pose
    16: (0.0, 0.0, -1.1), 17: (0.0, 0.0, 1.1), 18: (0.0, -1.2, 0.0), 19: (0.0, 0.6, 0.0),
    1: (-0.5, 0.0, 0.0), 4: (0.7, 0.0, 0.0), 2: (0.15, 0.0, 0.0),
}
RIGHT_GRASP_RAD = 0.9   # right-hand curl: rad per joint (RMS) along the first PCA (grasp) component


def draw_mesh(ax, v2: np.ndarray, depth: np.ndarray, faces: np.ndarray, normal_dot: np.ndarray) -> None:
    from matplotlib.collections import PolyCollection

    order = np.argsort(depth[faces].mean(axis=1))
    shade = 0.25 + 0.7 * np.abs(normal_dot[order])
    colors = np.stack([0.55 * shade, 0.65 * shade, 0.85 * shade, np.ones_like(shade)], axis=1)
    ax.add_collection(PolyCollection(v2[faces[order]], facecolors=colors, edgecolors="none"))
    ax.set_xlim(v2[:, 0].min() - 0.05, v2[:, 0].max() + 0.05)
    ax.set_ylim(v2[:, 1].min() - 0.05, v2[:, 1].max() + 0.05)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _views(ax_front, ax_side, verts: np.ndarray, faces: np.ndarray, title: str) -> None:
    tri = verts[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    draw_mesh(ax_front, verts[:, [0, 1]] * np.array([-1, 1]), verts[:, 2], faces, n[:, 2])  # seen from +z
    draw_mesh(ax_side, verts[:, [2, 1]], verts[:, 0], faces, n[:, 0])                         # seen from +x
    ax_front.set_title(f"{title}: front", fontsize=9)
    ax_side.set_title(f"{title}: side", fontsize=9)


def demo_pose_vertices(model, grasp_dir=None) -> tuple[np.ndarray, np.ndarray]:
    """(T-pose vertices, demo-pose vertices) of an ``smplx.SMPLX`` (batch_size=1, use_pca=False);
    ``grasp_dir`` (45,): the right hand's first PCA component (closes the hand), if given."""
    import torch

    with torch.no_grad():
        rest = model().vertices[0].numpy()
        body = torch.zeros(1, 63, dtype=torch.float32)
        for j, aa in DEMO_POSE.items():
            body[0, 3 * (j - 1):3 * j] = torch.tensor(aa)
        kw = {}
        if grasp_dir is not None:
            g = np.asarray(grasp_dir, np.float64).reshape(1, 45)
            kw["right_hand_pose"] = torch.tensor(RIGHT_GRASP_RAD * g / np.linalg.norm(g) * np.sqrt(15),
                                                 dtype=torch.float32)
        posed = model(body_pose=body, **kw).vertices[0].numpy()
    return rest, posed


def render_body_model(model, path: Path, title: str = "SMPL-X", grasp_dir=None) -> Path:
    """Write a 2 x 2 PNG (T-pose and demo pose, front and side) of ``model`` to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    faces = np.asarray(model.faces, dtype=np.int64)
    rest, posed = demo_pose_vertices(model, grasp_dir)
    fig, axes = plt.subplots(1, 4, figsize=(12, 4.5), dpi=100)
    _views(axes[0], axes[1], rest, faces, "T-pose")
    _views(axes[2], axes[3], posed, faces, "posed")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    return path
