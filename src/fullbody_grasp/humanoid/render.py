"""A picture of the humanoid's collision geometry (T-pose front and side, and the right hand).

Each body's primitive from ``summary.json`` is meshed (``trimesh.creation``) and placed at the
body's rest joint in SMPL-X's canonical frame; ankle/foot hulls are read from ``meshes/``.
Drawn with ``bodymodel.render.draw_mesh``; byte-stable PNG.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..bodymodel.render import draw_mesh

CAPSULE_COUNT = (8, 12)   # trimesh capsule tessellation (rings, segments)
CYLINDER_SECTIONS = 16


def _align(a: np.ndarray) -> np.ndarray:
    """4x4 rotation taking +z onto unit vector a."""
    import trimesh

    return trimesh.geometry.align_vectors([0, 0, 1], a)


def geom_mesh(body: dict, mesh_dir: Path):
    """The collision primitive of one summary body as a trimesh, in the body frame."""
    import trimesh

    g, shape = body["geom"], body["shape"]
    if shape in ("capsule", "cylinder"):
        p0, p1 = np.asarray(g["fromto"][:3]), np.asarray(g["fromto"][3:])
        L = float(np.linalg.norm(p1 - p0))
        if shape == "capsule":
            m = trimesh.creation.capsule(height=L, radius=g["radius"], count=CAPSULE_COUNT)
        else:
            m = trimesh.creation.cylinder(radius=g["radius"], height=L, sections=CYLINDER_SECTIONS)
        T = _align((p1 - p0) / L) if L > 1e-9 else np.eye(4)
        T[:3, 3] = 0.5 * (p0 + p1)
        m.apply_transform(T)
        return m
    if shape == "box":
        m = trimesh.creation.box(extents=2.0 * np.asarray(g["half_extents"]))
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = np.asarray(g["rot"]), g["pos"]
        m.apply_transform(T)
        return m
    return trimesh.load(mesh_dir / f"{body['name']}.stl", process=False, force="mesh")


def humanoid_mesh(summary: dict, humanoid_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, body index per vertex) of all collision geoms at the rest pose (y up)."""
    vs, fs, ids, off = [], [], [], 0
    for i, b in enumerate(summary["bodies"]):
        m = geom_mesh(b, Path(humanoid_dir) / "meshes")
        v = np.asarray(m.vertices) + np.asarray(b["rest_pos_smplx"])
        vs.append(v)
        fs.append(np.asarray(m.faces) + off)
        ids.append(np.full(len(v), i))
        off += len(v)
    return np.concatenate(vs), np.concatenate(fs), np.concatenate(ids)


def render_humanoid(summary: dict, humanoid_dir: Path, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v, f, ids = humanoid_mesh(summary, humanoid_dir)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    names = [b["name"] for b in summary["bodies"]]
    hand = np.isin(ids, [i for i, nm in enumerate(names) if nm.startswith("right_") and
                         (nm == "right_wrist" or nm[6:].rstrip("0123456789") in ("index", "middle", "pinky", "ring", "thumb"))])
    hf = f[np.all(hand[f], axis=1)]
    fig, ax = plt.subplots(1, 3, figsize=(12, 4.5), dpi=100)
    draw_mesh(ax[0], v[:, [0, 1]] * np.array([-1, 1]), v[:, 2], f, n[:, 2])
    draw_mesh(ax[1], v[:, [2, 1]], v[:, 0], f, n[:, 0])
    fn = np.cross(v[hf][:, 1] - v[hf][:, 0], v[hf][:, 2] - v[hf][:, 0])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-12)
    draw_mesh(ax[2], v[:, [0, 2]], -v[:, 1], hf, fn[:, 1])
    p = v[hand][:, [0, 2]]
    ax[2].set_xlim(p[:, 0].min() - 0.01, p[:, 0].max() + 0.01)
    ax[2].set_ylim(p[:, 1].min() - 0.01, p[:, 1].max() + 0.01)
    for a, t in zip(ax, ("front", "side", "right hand from below")):
        a.set_title(t, fontsize=9)
    fig.suptitle(f"humanoid collision geometry: {len(names)} bodies, {summary['dof']['total']} DoF, "
                 f"{summary['total_mass']:.1f} kg", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
    return path
