"""Mesh geometry the metrics need: inside tests, hole capping, voxel centres, surface distance.

Inside tests use the *generalised winding number* (Jacobson et al. 2013): for a closed,
consistently oriented mesh it is 1 inside and 0 outside; for an open mesh (the hand region of
SMPL-X/MANO is open at the wrist) it degrades gracefully to a fraction near the hole instead of
the wrong answers that ray parity gives. We additionally close the hand's wrist hole with a fan
around each boundary loop's centroid (``cap_holes``), so points anywhere inside the hand get a
winding number near 1. A point is inside when its winding number exceeds ``threshold``
(``cfg.eval.winding_threshold`` = 0.5). No embree or ray casting is needed.

The solid angle of triangle (a, b, c) seen from the origin is (Van Oosterom & Strackee 1983)
``Omega = 2 atan2(a . (b x c), |a||b||c| + (a.b)|c| + (b.c)|a| + (c.a)|b|)`` and the winding
number is ``sum Omega / (4 pi)``.
"""
from __future__ import annotations

from collections import defaultdict

import numpy as np

_CHUNK = 1_000_000  # point x face pairs per vectorised block (~15 float64 temporaries: ~120 MB)


def winding_number(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Generalised winding number of each point (N,3) w.r.t. the triangle mesh (V,3), (F,3)
    (numpy reference: every point against every triangle, in blocks)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]  # (F,3,3)
    out = np.zeros(len(points))
    if len(points) == 0 or len(tri) == 0:
        return out
    A, B, C = (tri[:, i, :].T.copy() for i in range(3))    # (3,F) each
    step = max(1, _CHUNK // len(tri))
    for s in range(0, len(points), step):
        p = points[s:s + step]
        ax, ay, az = (A[k][None] - p[:, k:k + 1] for k in range(3))
        bx, by, bz = (B[k][None] - p[:, k:k + 1] for k in range(3))
        cx, cy, cz = (C[k][None] - p[:, k:k + 1] for k in range(3))
        la = np.sqrt(ax * ax + ay * ay + az * az)
        lb = np.sqrt(bx * bx + by * by + bz * bz)
        lc = np.sqrt(cx * cx + cy * cy + cz * cz)
        det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
        den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (bx * cx + by * cy + bz * cz) * la
               + (cx * ax + cy * ay + cz * az) * lb)
        out[s:s + step] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


BACKENDS = ("numpy", "warp")


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"eval.geometry_backend = '{backend}': expected one of {BACKENDS} (configs/base.yaml)")


def inside_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, threshold: float,
                backend: str = "numpy") -> np.ndarray:
    """Boolean (N,): point inside the mesh (winding number > threshold). Points outside the
    mesh's bounding box are outside without computing their winding number. ``backend``:
    'numpy' (reference) or 'warp' (BVH-accelerated, ``geometry_warp``)."""
    _check_backend(backend)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    vertices = np.asarray(vertices, dtype=np.float64)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    cand = np.all((points >= lo) & (points <= hi), axis=1)
    out = np.zeros(len(points), dtype=bool)
    if cand.any():
        if backend == "warp":
            from . import geometry_warp  # lazy: pulls warp only when called

            out[cand] = geometry_warp.inside(points[cand], vertices, faces, threshold)
        else:
            out[cand] = winding_number(points[cand], vertices, faces) > threshold
    return out


def boundary_loops(faces: np.ndarray) -> list[np.ndarray]:
    """Boundary loops of a triangle mesh: ordered vertex ids along edges used by one face, in
    the direction the faces traverse them."""
    faces = np.asarray(faces, dtype=np.int64)
    count: dict = defaultdict(int)
    directed = []
    for f in faces:
        for i in range(3):
            a, b = int(f[i]), int(f[(i + 1) % 3])
            count[(min(a, b), max(a, b))] += 1
            directed.append((a, b))
    nxt = {a: b for a, b in directed if count[(min(a, b), max(a, b))] == 1}
    loops, seen = [], set()
    for start in list(nxt):
        if start in seen:
            continue
        loop, v = [], start
        while v not in seen and v in nxt:
            seen.add(v)
            loop.append(v)
            v = nxt[v]
        if len(loop) >= 3:
            loops.append(np.array(loop, dtype=np.int64))
    return loops


def cap_holes(vertices: np.ndarray, faces: np.ndarray, loops: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Close each boundary loop with a fan of triangles around its centroid (one new vertex per
    loop). The fan traverses each boundary edge opposite to its face, keeping orientation
    consistent. Returns (vertices', faces')."""
    vertices = np.asarray(vertices, dtype=np.float64)
    new_v, new_f = [vertices], [np.asarray(faces, dtype=np.int64)]
    n = len(vertices)
    for loop in loops:
        new_v.append(vertices[loop].mean(axis=0, keepdims=True))
        a, b = loop, np.roll(loop, -1)
        new_f.append(np.stack([b, a, np.full_like(a, n)], axis=1))
        n += 1
    return np.concatenate(new_v), np.concatenate(new_f)


def voxel_centres_inside(vertices: np.ndarray, faces: np.ndarray, pitch: float, threshold: float,
                         backend: str = "numpy") -> np.ndarray:
    """Centres of the cubic voxels (edge ``pitch``) of a regular grid, aligned to the mesh's
    bounding-box corner, whose centre lies inside the mesh: (M,3). Their count x pitch^3 is
    the mesh volume to within the voxelisation error."""
    vertices = np.asarray(vertices, dtype=np.float64)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    n = np.maximum(np.ceil((hi - lo) / pitch).astype(int), 1)
    axes = [lo[i] + pitch * (np.arange(n[i]) + 0.5) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid[inside_mesh(grid, vertices, faces, threshold, backend)]


def surface_distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                     max_distance: float | None = None, backend: str = "numpy") -> np.ndarray:
    """Unsigned distance (N,) from each point to the mesh surface: the exact closest point on
    the triangles ('numpy': ``trimesh.proximity``; 'warp': a BVH query). With ``max_distance``,
    points farther than that from the mesh's bounding box get ``inf`` without a query."""
    _check_backend(backend)
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.full(len(points), np.inf)
    vertices = np.asarray(vertices, dtype=np.float64)
    cand = np.ones(len(points), dtype=bool)
    if max_distance is not None:
        lo, hi = vertices.min(axis=0) - max_distance, vertices.max(axis=0) + max_distance
        cand = np.all((points >= lo) & (points <= hi), axis=1)
    if cand.any():
        if backend == "warp":
            from . import geometry_warp  # lazy: pulls warp only when called

            out[cand] = geometry_warp.distance(points[cand], vertices, faces)
        else:
            import trimesh

            mesh = trimesh.Trimesh(vertices, faces, process=False)
            out[cand] = trimesh.proximity.closest_point(mesh, points[cand])[1]
    return out


def to_object_frame(points: np.ndarray, rot: np.ndarray, transl: np.ndarray) -> np.ndarray:
    """World points (T,N,3) into the object's frame given its pose per frame (T,3,3), (T,3):
    world = p_obj @ R^T + t (GRAB's convention), so p_obj = (world - t) @ R."""
    points = np.asarray(points, dtype=np.float64)
    return np.einsum("tnj,tji->tni", points - np.asarray(transl)[:, None, :], np.asarray(rot))
