"""Procedural stand-ins for GRAB's objects: watertight meshes at realistic, one-hand sizes.

Each object is a signed-distance function built from primitives (``sdf_mesh``), meshed by
surface nets at ``pitch`` and decimated to at most ``max_faces`` faces (quadric decimation;
kept only if the result is still watertight). The mesh frame follows GRAB's object meshes:
metres, z up in the object's resting pose on the table, origin at the bounding-box centre.
Sizes (m) are those of the everyday objects (GRAB's are real-world scans of the same kind);
they are a stand-in, not GRAB's meshes.

The table is a box (GRAB's table is a flat top; the paper simulates it as a floating box): its
mesh has its top face at local z = 0, so ``table transl z = table_height`` puts the top there.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import trimesh

from . import sdf_mesh as S


def _apple():
    body = S.union(S.ellipsoid([0, 0, 0], [0.040, 0.040, 0.036]))
    dimples = S.union(S.sphere([0, 0, 0.043], 0.012), S.sphere([0, 0, -0.042], 0.010))
    stem = S.capsule([0, 0, 0.028], [0.003, 0, 0.047], 0.0025)
    return S.union(S.subtract(body, dimples), stem), ([-0.045] * 2 + [-0.04], [0.045] * 2 + [0.05])


def _binoculars():
    barrels = [S.cylinder([0.0, y, 0], [1, 0, 0], 0.030, 0.110) for y in (-0.036, 0.036)]
    eyepieces = [S.cylinder([-0.065, y, 0.0], [1, 0, 0], 0.018, 0.030) for y in (-0.036, 0.036)]
    bridge = S.box([-0.01, 0, 0.005], [0.03, 0.03, 0.015], 0.004)
    return S.union(*barrels, *eyepieces, bridge), ([-0.09, -0.075, -0.035], [0.065, 0.075, 0.035])


def _camera():
    body = S.box([0, 0, 0], [0.060, 0.035, 0.040], 0.006)
    lens = S.cylinder([0, -0.055, -0.003], [0, 1, 0], 0.030, 0.050)
    grip = S.box([0.045, -0.03, -0.003], [0.017, 0.012, 0.035], 0.006)
    prism = S.box([0, 0.0, 0.045], [0.022, 0.020, 0.012], 0.004)
    return S.union(body, lens, grip, prism), ([-0.07, -0.09, -0.045], [0.07, 0.045, 0.06])


def _mug():
    outer = S.cylinder([0, 0, 0], [0, 0, 1], 0.040, 0.100)
    inner = S.cylinder([0, 0, 0.056], [0, 0, 1], 0.034, 0.100)     # 6 mm bottom, 6 mm wall
    handle = S.intersect(S.torus([0.042, 0, 0.002], [0, 1, 0], 0.026, 0.0065), S.halfspace([-1, 0, 0], -0.038))
    return S.union(S.subtract(outer, inner), handle), ([-0.045, -0.045, -0.055], [0.08, 0.045, 0.055])


def _toothpaste():
    tube = S.ellipsoid([0, 0, 0], [0.085, 0.024, 0.016])
    flat = S.intersect(tube, S.halfspace([1, 0, 0], 0.07))
    cap = S.cylinder([0.078, 0, 0], [1, 0, 0], 0.012, 0.022)
    crimp = S.box([-0.074, 0, 0], [0.006, 0.022, 0.004], 0.002)
    return S.union(flat, cap, crimp), ([-0.09, -0.03, -0.02], [0.095, 0.03, 0.02])


def _cylinder():
    return S.cylinder([0, 0, 0], [0, 0, 1], 0.030, 0.120), ([-0.035] * 2 + [-0.065], [0.035] * 2 + [0.065])


def _cube():
    return S.box([0, 0, 0], [0.030] * 3, 0.002), ([-0.035] * 3, [0.035] * 3)


def _torusknot():
    t = np.linspace(0, 2 * np.pi, 96, endpoint=False)
    p, q, R, r = 2, 3, 0.030, 0.012               # (2,3) trefoil knot
    curve = np.stack([(R + r * np.cos(q * t)) * np.cos(p * t), (R + r * np.cos(q * t)) * np.sin(p * t),
                      -r * np.sin(q * t)], -1)
    return S.tube(curve, 0.008), ([-0.055] * 2 + [-0.025], [0.055] * 2 + [0.025])


def _wineglass():
    base = S.cylinder([0, 0, -0.085], [0, 0, 1], 0.035, 0.006)
    stem = S.capsule([0, 0, -0.085], [0, 0, -0.02], 0.005)
    bowl = S.intersect(S.subtract(S.sphere([0, 0, 0.02], 0.042), S.sphere([0, 0, 0.02], 0.035)),
                       S.halfspace([0, 0, 1], 0.05))
    return S.union(base, stem, bowl), ([-0.045] * 2 + [-0.095], [0.045] * 2 + [0.06])


def _flashlight():
    body = S.cylinder([-0.02, 0, 0], [1, 0, 0], 0.018, 0.13)
    head = S.cylinder([0.065, 0, 0], [1, 0, 0], 0.026, 0.04)
    neck = S.capsule([0.035, 0, 0], [0.05, 0, 0], 0.022)
    return S.union(body, head, neck), ([-0.095, -0.03, -0.03], [0.09, 0.03, 0.03])


def _stapler():
    base = S.box([0, 0, -0.012], [0.075, 0.020, 0.008], 0.003)
    arm = S.box([0.005, 0, 0.010], [0.070, 0.017, 0.011], 0.004)
    hinge = S.box([-0.065, 0, 0.0], [0.010, 0.018, 0.016], 0.003)
    return S.union(base, arm, hinge), ([-0.085, -0.025, -0.025], [0.085, 0.025, 0.03])


SHAPES = {"apple": _apple, "binoculars": _binoculars, "camera": _camera, "mug": _mug,
          "toothpaste": _toothpaste, "cylinder": _cylinder, "cube": _cube, "torusknot": _torusknot,
          "wineglass": _wineglass, "flashlight": _flashlight, "stapler": _stapler}


def available_objects() -> list[str]:
    return sorted(SHAPES)


@lru_cache(maxsize=None)
def _make(name: str, pitch: float, max_faces: int) -> tuple:
    import fast_simplification

    f, (lo, hi) = SHAPES[name]()
    for p in (pitch, 0.75 * pitch, 1.25 * pitch, 0.6 * pitch):   # surface nets can pinch at one pitch
        v, fc = S.mesh_sdf(f, lo, hi, p)
        mesh = trimesh.Trimesh(v, fc, process=False)
        if mesh.is_watertight and mesh.body_count == 1:
            break
    else:
        raise ValueError(f"object '{name}': mesh not watertight near pitch {pitch} m; change "
                         f"data.synthetic.object_pitch_m")
    for target in (max_faces, int(1.5 * max_faces), 2 * max_faces, 3 * max_faces):
        if len(mesh.faces) <= target:
            break
        v2, f2 = fast_simplification.simplify(np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.int32),
                                              target_reduction=1.0 - target / len(mesh.faces))
        dec = trimesh.Trimesh(np.asarray(v2, np.float64), np.asarray(f2, np.int64), process=False)
        if dec.is_watertight and dec.is_winding_consistent and dec.volume > 0:
            mesh = dec
            break
    mesh.remove_unreferenced_vertices()
    centre = mesh.bounds.mean(0)
    return (np.asarray(mesh.vertices - centre, np.float32), np.asarray(mesh.faces, np.int64), centre)


def object_mesh(name: str, pitch: float = 0.002, max_faces: int = 3000) -> trimesh.Trimesh:
    """The procedural mesh of ``name`` (a fresh copy; cached per (name, pitch, max_faces))."""
    if name not in SHAPES:
        raise ValueError(f"unknown synthetic object '{name}'; known: {', '.join(available_objects())} "
                         f"(fix data.synthetic.train_objects/test_objects)")
    v, f, _ = _make(name, float(pitch), int(max_faces))
    return trimesh.Trimesh(v.copy(), f.copy(), process=False)


def object_sdf(name: str, pitch: float = 0.002, max_faces: int = 3000):
    """The analytic signed distance (m, negative inside) of ``name`` in its mesh frame: the
    surface the mesh approximates (to about half a pitch)."""
    object_mesh(name, pitch, max_faces)
    _, _, centre = _make(name, float(pitch), int(max_faces))
    f, _ = SHAPES[name]()
    return lambda p: f(np.asarray(p, float).reshape(-1, 3) + centre)


def surface_points(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Deterministic dense surface samples: vertices, edge midpoints and face centroids (spacing
    about half an edge: a nearest-sample distance overestimates the surface distance by less
    than that)."""
    v = np.asarray(verts, np.float64)
    tri = v[np.asarray(faces)]
    mids = 0.5 * (tri + np.roll(tri, -1, axis=1)).reshape(-1, 3)
    return np.unique(np.concatenate([v, mids, tri.mean(1)]).round(7), axis=0)


def table_mesh(size) -> trimesh.Trimesh:
    """Box of ``size`` = (x, y, thickness) with its top face at z = 0 (origin at the top centre)."""
    sx, sy, sz = (float(x) for x in size)
    m = trimesh.creation.box((sx, sy, sz))
    m.apply_translation([0, 0, -sz / 2])
    return trimesh.Trimesh(np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int64), process=False)
