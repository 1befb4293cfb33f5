"""Signed-distance primitives and a marching-tetrahedra mesher: watertight meshes without a
boolean engine (trimesh has none installed here).

An object is an SDF (negative inside) built from primitives with ``union``/``subtract``; the
mesher samples it on a regular grid, splits every cube into the 6 tetrahedra of the Kuhn
triangulation (which is conforming across neighbouring cubes), puts one vertex on each
sign-changing grid edge (shared by every tetrahedron using that edge) and emits 1 triangle
(one vertex on the other side) or 2 (two and two) per tetrahedron. Shared edge vertices plus a
conforming triangulation make the surface closed and manifold by construction; each triangle is
oriented so that its normal points from the inside corners to the outside ones.
"""
from __future__ import annotations

import numpy as np

# ---------------------------------------------------------------- primitives: f(points (N,3)) -> (N,)


def sphere(c, r):
    c = np.asarray(c, float)
    return lambda p: np.linalg.norm(p - c, axis=-1) - r


def ellipsoid(c, radii):
    """Approximate SDF (exact on the axes): scaled sphere distance times the smallest radius."""
    c, radii = np.asarray(c, float), np.asarray(radii, float)
    return lambda p: (np.linalg.norm((p - c) / radii, axis=-1) - 1.0) * radii.min()


def box(c, half, round_r=0.0):
    c, half = np.asarray(c, float), np.asarray(half, float) - round_r

    def f(p):
        q = np.abs(p - c) - half
        return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0) - round_r
    return f


def _frame(axis):
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(a, t)
    u /= np.linalg.norm(u)
    return a, u, np.cross(a, u)


def cylinder(c, axis, r, h):
    """Capped cylinder of radius r and length h centred at c along ``axis``."""
    c = np.asarray(c, float)
    a, _, _ = _frame(axis)

    def f(p):
        d = p - c
        along = d @ a
        radial = np.linalg.norm(d - along[:, None] * a, axis=-1)
        q = np.stack([radial - r, np.abs(along) - h / 2], -1)
        return np.linalg.norm(np.maximum(q, 0), axis=-1) + np.minimum(q.max(-1), 0)
    return f


def capsule(a, b, r):
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a

    def f(p):
        t = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
        return np.linalg.norm(p - (a + t[:, None] * ab), axis=-1) - r
    return f


def torus(c, axis, R, r):
    c = np.asarray(c, float)
    a, _, _ = _frame(axis)

    def f(p):
        d = p - c
        along = d @ a
        radial = np.linalg.norm(d - along[:, None] * a, axis=-1)
        return np.sqrt((radial - R) ** 2 + along ** 2) - r
    return f


def tube(points, r):
    """A tube of radius r along a closed polyline (union of capsules)."""
    pts = np.asarray(points, float)
    segs = [capsule(pts[i], pts[(i + 1) % len(pts)], r) for i in range(len(pts))]
    return union(*segs)


def halfspace(normal, offset):
    """Points with normal . p <= offset are inside."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    return lambda p: p @ n - offset


def union(*fs):
    return lambda p: np.min([f(p) for f in fs], axis=0)


def intersect(*fs):
    return lambda p: np.max([f(p) for f in fs], axis=0)


def subtract(a, b):
    return lambda p: np.maximum(a(p), -b(p))


# ---------------------------------------------------------------- mesher
def mesh_sdf(f, lo, hi, pitch):
    """Mesh the zero level set of ``f`` inside the box [lo, hi] at grid spacing ``pitch``.

    Surface nets: one vertex per grid cube whose corners change sign (the mean of the
    zero crossings on its edges), one quad (two triangles) per sign-changing grid edge, joining
    the four cubes around it and oriented from the inside corner to the outside one. Each
    crossing edge is shared by exactly four cubes, so the surface is closed. Returns
    (vertices (V, 3) float64, faces (F, 3) int64); the caller checks watertightness (a
    feature thinner than ~2 pitches can pinch).
    """
    lo, hi = np.asarray(lo, float) - 2 * pitch, np.asarray(hi, float) + 2 * pitch
    n = np.ceil((hi - lo) / pitch).astype(int) + 1
    axes = [lo[i] + pitch * np.arange(n[i]) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    s = f(grid.reshape(-1, 3)).reshape(n)
    s[s == 0] = 1e-12
    border = np.concatenate([s[[0, -1]].ravel(), s[:, [0, -1]].ravel(), s[:, :, [0, -1]].ravel()])
    if (border < 0).any():
        raise ValueError("mesh_sdf: the shape reaches the grid boundary; enlarge [lo, hi]")
    nc = n - 1
    acc = np.zeros(tuple(nc) + (3,))
    cnt = np.zeros(tuple(nc))
    quads = []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        sl0 = [slice(None)] * 3
        sl1 = [slice(None)] * 3
        sl0[a], sl1[a] = slice(0, -1), slice(1, None)
        s0, s1 = s[tuple(sl0)], s[tuple(sl1)]
        cross = (s0 < 0) != (s1 < 0)
        idx = np.argwhere(cross)                              # edge start points p (E, 3)
        t = (s0[cross] / (s0[cross] - s1[cross]))[:, None]
        e = np.zeros(3, int)
        e[a] = 1
        pt = grid[tuple(idx.T)] + t * pitch * e
        eb, ec = np.eye(3, dtype=int)[b], np.eye(3, dtype=int)[c]
        ring = [idx, idx - eb, idx - eb - ec, idx - ec]      # the 4 cubes around the edge, +e_a winding
        for q in ring:
            np.add.at(acc, tuple(q.T), pt)
            np.add.at(cnt, tuple(q.T), 1)
        ring = np.stack(ring, 1)                              # (E, 4, 3)
        inward = s0[cross] > 0                                # inside at the far end: normal -e_a
        ring[inward] = ring[inward][:, ::-1]
        quads.append(ring)
    quads = np.concatenate(quads)                             # (Q, 4, 3) cube indices
    cube_id = np.full(tuple(nc), -1, np.int64)
    used = cnt > 0
    cube_id[used] = np.arange(used.sum())
    verts = acc[used] / cnt[used][:, None]
    q = cube_id[tuple(quads.reshape(-1, 3).T)].reshape(-1, 4)
    faces = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    return verts, faces.astype(np.int64)
