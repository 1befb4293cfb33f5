"""Rigid bodies of the humanoid from an SMPL-X model (paper supp. "Simulation environment").

Every vertex goes to the joint with the largest linear-blend-skinning weight; vertices of a
dropped joint (jaw, eyes, left-hand fingers) go to its nearest kept ancestor (head, left wrist).
Each kept joint's vertices give a convex hull; mass and inertia are the hull's at constant
density (``trimesh`` integrates the closed hull exactly). Body frames sit at the rest joint
positions with the axes of SMPL-X's canonical frame (y up, facing +z), so hinge angles are
SMPL-X's local rotations written as intrinsic x-y-z Euler angles.

Collision geometry approximates the hull by one primitive per body (the paper: boxes, cylinders
and capsules, hulls only for ankles and feet):

* capsule: segment from the joint to its child joint (a leaf: along the hull's principal axis
  to its farthest vertex), radius such that the capsule has the hull's volume V;
* cylinder: same segment, radius sqrt(V / (pi L));
* box: the hull's bounding box in the body frame, stretched along the bone to reach the joint
  and every child joint, its two sides across the bone scaled so the volume is V (boxes of a
  chain, like the spine, meet);
* hull: the convex hull itself (a mesh geom; MuJoCo collides its convex hull).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

MIN_BODY_VERTICES = 4  # a hull needs a tetrahedron


@dataclass
class RigidBody:
    name: str
    smplx_joint: int
    parent: int                    # index into the body list, -1 for the root
    joint_pos: np.ndarray          # (3,) rest joint position, SMPL-X canonical frame
    hull_vertices: np.ndarray      # (n, 3) in the body frame (origin at the joint)
    hull_faces: np.ndarray         # (m, 3)
    volume: float
    mass: float
    com: np.ndarray                # (3,) body frame
    inertia: np.ndarray            # (3, 3) about the com, body-frame axes
    shape: str                     # box | capsule | cylinder | hull
    geom: dict = field(default_factory=dict)  # primitive parameters in the body frame


def kept_joint_map(names: list, parents: np.ndarray, dropped: set) -> np.ndarray:
    """(55,) the kept joint each SMPL-X joint's vertices belong to (itself or nearest kept ancestor)."""
    out = np.arange(len(names))
    for j in range(len(names)):
        k = j
        while names[k] in dropped:
            k = int(parents[k])
            if k < 0:
                raise ValueError(f"joint '{names[j]}' has no kept ancestor; do not drop the root")
        out[j] = k
    return out


def depth_first(kept: list, parents: np.ndarray) -> list:
    """``kept`` joints in depth-first pre-order (a kept joint hangs under its nearest kept ancestor)."""
    kset = set(kept)

    def up(j):
        p = int(parents[j])
        while p >= 0 and p not in kset:
            p = int(parents[p])
        return p

    kids = {j: [] for j in kept}
    roots = []
    for j in sorted(kept):
        (kids[up(j)] if up(j) >= 0 else roots).append(j)
    order, stack = [], list(reversed(roots))
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(kids[j]))
    return order


def assign_vertices(weights: np.ndarray, kept_map: np.ndarray) -> np.ndarray:
    """(V,) kept SMPL-X joint of every vertex: argmax LBS weight, remapped to kept joints."""
    return kept_map[np.argmax(weights, axis=1)]


def capsule_radius(volume: float, length: float, leaf: bool = False) -> float:
    """Radius r of a capsule with volume V whose segment runs from the joint to the child joint
    (length L): pi r^2 L + 4/3 pi r^3 = V; for a leaf body the segment stops r short of the
    farthest vertex at distance L: pi r^2 (L - r) + 4/3 pi r^3 = V. Both sides increase in r:
    bisection."""
    f = lambda r: np.pi * r * r * (length - (r if leaf else 0.0)) + 4.0 / 3.0 * np.pi * r ** 3 - volume  # noqa: E731
    lo, hi = 0.0, (length if leaf else (3.0 * volume / (4.0 * np.pi)) ** (1.0 / 3.0))
    if f(hi) <= 0:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def bone_direction(pts: np.ndarray, child_offsets: list) -> tuple[np.ndarray, float, bool]:
    """(unit direction, length, leaf) of a body's bone: towards the mean child joint, or for a leaf
    along the hull's principal axis (oriented away from the joint) to its farthest vertex."""
    if child_offsets:
        d = np.mean(child_offsets, axis=0)
        return d / np.linalg.norm(d), float(np.linalg.norm(d)), False
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
    a = vt[0] if vt[0] @ c >= 0 else -vt[0]
    return a, float((pts @ a).max()), True


def fit_primitive(shape: str, hull, child_offsets: list) -> dict:
    """Primitive parameters (body frame, origin at the joint) approximating a convex ``hull``:
    capsules and cylinders along the bone (joint -> child joint, so a limb's capsules meet at
    its joints), radius matching the hull's volume; boxes axis-aligned in the body frame (the
    canonical T-pose axes), the hull's bounding box with the two cross-bone sides scaled by
    sqrt(V_hull / V_box) so the volume matches without opening gaps along the chain."""
    V = float(hull.volume)
    pts = np.asarray(hull.vertices)
    if shape in ("capsule", "cylinder"):
        a, L, leaf = bone_direction(pts, child_offsets)
        if shape == "cylinder":
            return {"radius": float(np.sqrt(V / (np.pi * L))), "fromto": [0.0, 0.0, 0.0] + (a * L).tolist()}
        r = capsule_radius(V, L, leaf)
        end = a * (L - r if leaf else L)
        return {"radius": r, "fromto": [0.0, 0.0, 0.0] + end.tolist()}
    if shape == "box":
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if child_offsets:  # the bone axis: the one along which the joint and its children spread most
            span = np.ptp(np.vstack([np.zeros(3)] + list(child_offsets)), axis=0)
            keep = int(np.argmax(span))
        else:
            keep = int(np.argmax(np.abs(bone_direction(pts, child_offsets)[0])))
        along = [0.0] + [float(c[keep]) for c in child_offsets]  # reach the joint and every child joint
        lo[keep], hi[keep] = min(lo[keep], min(along)), max(hi[keep], max(along))
        ext = hi - lo
        s = np.full(3, np.sqrt(V / float(np.prod(ext))))
        s[keep] = 1.0
        return {"half_extents": (0.5 * s * ext).tolist(), "pos": (0.5 * (lo + hi)).tolist(), "rot": np.eye(3).tolist()}
    if shape == "hull":
        return {}
    raise ValueError(f"unknown collision shape '{shape}' (humanoid.collision_shapes): use box, capsule, cylinder or hull")


def shape_of(name: str, table: dict) -> str:
    """Collision shape of a body from ``humanoid.collision_shapes`` (keys without side and digit)."""
    key = name.removeprefix("left_").removeprefix("right_").rstrip("0123456789")
    if key not in table:
        raise ValueError(f"humanoid.collision_shapes has no entry for '{key}' (body '{name}'); add one "
                         f"(box, capsule, cylinder or hull) in configs/base.yaml")
    return table[key]


def build_bodies(v_template: np.ndarray, weights: np.ndarray, joints: np.ndarray, names: list,
                 parents: np.ndarray, dropped: set, density: float, shapes: dict) -> list[RigidBody]:
    """One ``RigidBody`` per kept joint, in depth-first order of the kinematic tree (children by
    SMPL-X index): the order MuJoCo and Newton give the bodies and joints of the nested MJCF."""
    import trimesh

    kept = depth_first([j for j in range(len(names)) if names[j] not in dropped], parents)
    kmap = kept_joint_map(names, parents, dropped)
    owner = assign_vertices(weights, kmap)
    index = {j: i for i, j in enumerate(kept)}

    def up(c):  # nearest kept ancestor
        p = int(parents[c])
        while p >= 0 and p not in index:
            p = int(parents[p])
        return p
    bodies = []
    for j in kept:
        pts = v_template[owner == j] - joints[j]
        if len(pts) < MIN_BODY_VERTICES:
            raise ValueError(f"SMPL-X joint '{names[j]}' owns {len(pts)} vertices (largest LBS weight); a "
                             f"body needs >= {MIN_BODY_VERTICES}. Is the model file's 'weights' array valid?")
        hull = trimesh.convex.convex_hull(pts)
        hull.density = density
        shape = shape_of(names[j], shapes)
        p = int(parents[j])
        while p >= 0 and p not in index:
            p = int(parents[p])
        bodies.append(RigidBody(
            name=names[j], smplx_joint=j, parent=index[p] if p >= 0 else -1, joint_pos=joints[j].copy(),
            hull_vertices=np.asarray(hull.vertices), hull_faces=np.asarray(hull.faces), volume=float(hull.volume),
            mass=float(hull.mass), com=np.asarray(hull.center_mass), inertia=np.asarray(hull.moment_inertia),
            shape=shape, geom=fit_primitive(shape, hull, [joints[c] - joints[j] for c in kept if up(c) == j])))
    return bodies
