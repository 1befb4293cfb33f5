"""BVH-accelerated inside tests and surface distances with Warp (CPU), the fast path of
``geometry`` (``cfg.eval.geometry_backend = 'warp'``).

The same quantities as the numpy reference: the inside test is Warp's fast generalised winding
number (Barill et al. 2018, accuracy beta = 2) against ``threshold``; the distance is the exact
closest point on the triangles (a BVH query). About 30x faster than the numpy winding number on
our meshes; the first call compiles the kernels (~10-15 s, then cached in ~/.cache/warp).
Computed in float32 (sub-micrometre at object scale).
"""
from __future__ import annotations

import numpy as np

from ..log import configure_warp

wp = configure_warp()

_DEVICE = "cpu"
_FAR = 1.0e6   # query radius: every point finds its closest face


@wp.kernel
def _inside_kernel(mesh: wp.uint64, pts: wp.array(dtype=wp.vec3), threshold: float,
                   inside: wp.array(dtype=wp.int32)):
    i = wp.tid()
    q = wp.mesh_query_point_sign_winding_number(mesh, pts[i], _FAR, 2.0, threshold)
    inside[i] = 0
    if q.result:
        if q.sign < 0.0:
            inside[i] = 1


@wp.kernel
def _distance_kernel(mesh: wp.uint64, pts: wp.array(dtype=wp.vec3), dist: wp.array(dtype=float)):
    i = wp.tid()
    q = wp.mesh_query_point_no_sign(mesh, pts[i], _FAR)
    dist[i] = _FAR
    if q.result:
        dist[i] = wp.length(wp.mesh_eval_position(mesh, q.face, q.u, q.v) - pts[i])


def _mesh(vertices: np.ndarray, faces: np.ndarray, winding: bool) -> wp.Mesh:
    v = wp.array(np.asarray(vertices, dtype=np.float32), dtype=wp.vec3, device=_DEVICE)
    f = wp.array(np.asarray(faces, dtype=np.int32).ravel(), dtype=wp.int32, device=_DEVICE)
    return wp.Mesh(v, f, support_winding_number=winding)


def inside(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, threshold: float) -> np.ndarray:
    """Boolean (N,): winding number of each point > threshold."""
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    mesh = _mesh(vertices, faces, True)
    pts = wp.array(points, dtype=wp.vec3, device=_DEVICE)
    out = wp.zeros(len(points), dtype=wp.int32, device=_DEVICE)
    wp.launch(_inside_kernel, dim=len(points), inputs=[mesh.id, pts, float(threshold), out], device=_DEVICE)
    return out.numpy().astype(bool)


def distance(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unsigned distance (N,) from each point to the closest point on the mesh."""
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if len(points) == 0:
        return np.zeros(0)
    mesh = _mesh(vertices, faces, False)
    pts = wp.array(points, dtype=wp.vec3, device=_DEVICE)
    out = wp.zeros(len(points), dtype=float, device=_DEVICE)
    wp.launch(_distance_kernel, dim=len(points), inputs=[mesh.id, pts, out], device=_DEVICE)
    return out.numpy().astype(np.float64)
