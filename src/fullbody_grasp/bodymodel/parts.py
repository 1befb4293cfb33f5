"""Procedural body parts of the synthetic SMPL-X stand-in: capsule-like tubes along polylines.

A part is a closed, genus-0 surface swept along a polyline of key points with an elliptical
cross-section (half-widths ``a`` along the projected reference axis, ``b`` across it) that varies
linearly between keys, closed by elliptical caps of length ``cap`` at both ends (ring radii shrink
as sqrt(1 - (u/cap)^2), a half ellipsoid; rings equally spaced in angle there) and one pole vertex per end. Each interval between
consecutive keys is a *bone* owned by one SMPL-X joint (the joint whose rotation moves it, as in
SMPL: the upper arm belongs to the shoulder); skinning weights ramp linearly from one owner to the
next over ``blend`` x local radius either side of a key, which is what makes LBS bend an elbow
into a smooth crease instead of a tear.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Part:
    name: str
    keys: np.ndarray        # (K, 3) centreline key points
    a: np.ndarray           # (K,) half-width along the reference axis
    b: np.ndarray           # (K,) half-width across it
    owners: list            # K-1 joint ids, one per interval
    ref: tuple              # reference axis for the 'a' half-width
    rings: int              # rings between the two poles
    segments: int           # vertices per ring
    cap0: float             # cap lengths at the start / end
    cap1: float
    blend: float = 0.6      # weight ramp half-width, in units of the local radius

    @property
    def n_vertices(self) -> int:
        return self.rings * self.segments + 2


@dataclass
class PartMesh:
    vertices: np.ndarray    # (n, 3)
    faces: np.ndarray       # (m, 3) local indices, outward (counter-clockwise seen from outside)
    centre: np.ndarray      # (n, 3) centreline point of each vertex's ring
    radial: np.ndarray      # (n, 3) unit outward direction from the centreline
    weights: np.ndarray     # (n, 55) skinning weights, rows sum to 1
    arc: np.ndarray         # (n,) arc-length parameter along the part (caps: < 0 or > length)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _key_tangents(keys: np.ndarray) -> np.ndarray:
    seg = _unit(np.diff(keys, axis=0))
    t = np.concatenate([seg[:1], seg[:-1] + seg[1:], seg[-1:]], axis=0)
    return _unit(t)


def _interp(s_keys: np.ndarray, values: np.ndarray, s: np.ndarray) -> np.ndarray:
    if values.ndim == 1:
        return np.interp(s, s_keys, values)
    return np.stack([np.interp(s, s_keys, values[:, d]) for d in range(values.shape[1])], axis=-1)


def bone_weights(part: Part, s: np.ndarray, radius: np.ndarray, n_joints: int) -> np.ndarray:
    """(n, n_joints) weights: owner of the interval containing s, ramped across internal keys."""
    s_keys = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(part.keys, axis=0), axis=1))])
    w = np.zeros((len(s), n_joints))
    idx = np.clip(np.searchsorted(s_keys, s, side="right") - 1, 0, len(part.owners) - 1)
    w[np.arange(len(s)), np.asarray(part.owners)[idx]] = 1.0
    for k in range(1, len(part.owners)):
        prev, nxt = part.owners[k - 1], part.owners[k]
        if prev == nxt:
            continue
        half = part.blend * radius
        t = np.clip((s - (s_keys[k] - half)) / (2 * half), 0.0, 1.0)
        near = (s > s_keys[k] - half) & (s < s_keys[k] + half)
        w[near] = 0.0
        w[near, prev] = 1.0 - t[near]
        w[near, nxt] += t[near]
    return w


def build_part(part: Part, n_joints: int) -> PartMesh:
    keys = np.asarray(part.keys, float)
    s_keys = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(keys, axis=0), axis=1))])
    length = s_keys[-1]
    # rings equally spaced along the profile: quarter arcs (pi/2 cap) over the caps, so they round off
    c0, c1 = 0.5 * np.pi * part.cap0, 0.5 * np.pi * part.cap1
    q = np.linspace(0.0, c0 + length + c1, part.rings + 2)[1:-1]
    u = np.where(q < c0, -part.cap0 * np.cos(q / max(part.cap0, 1e-12)),
                 np.where(q > c0 + length, length + part.cap1 * np.sin((q - c0 - length) / max(part.cap1, 1e-12)),
                          q - c0))
    s = np.clip(u, 0.0, length)
    tang = _unit(_interp(s_keys, _key_tangents(keys), s))
    t_end = np.where(u < 0, u, np.where(u > length, u - length, 0.0))
    centre = _interp(s_keys, keys, s) + t_end[:, None] * tang
    shrink = np.ones_like(u)
    shrink[u < 0] = np.sqrt(np.clip(1 - (u[u < 0] / part.cap0) ** 2, 0, 1))
    shrink[u > length] = np.sqrt(np.clip(1 - ((u[u > length] - length) / part.cap1) ** 2, 0, 1))
    a = np.interp(s, s_keys, part.a) * shrink
    b = np.interp(s, s_keys, part.b) * shrink
    ref = np.asarray(part.ref, float)
    A = _unit(ref[None] - (tang @ ref)[:, None] * tang)
    B = np.cross(tang, A)
    phi = np.linspace(0, 2 * np.pi, part.segments, endpoint=False)
    offs = (a[:, None, None] * np.cos(phi)[None, :, None] * A[:, None, :]
            + b[:, None, None] * np.sin(phi)[None, :, None] * B[:, None, :])
    ring_v = centre[:, None, :] + offs
    p0 = keys[0] - part.cap0 * tang[0]
    p1 = keys[-1] + part.cap1 * tang[-1]
    verts = np.concatenate([p0[None], ring_v.reshape(-1, 3), p1[None]])
    cen = np.concatenate([p0[None], np.repeat(centre, part.segments, axis=0), p1[None]])
    rad = np.concatenate([-tang[:1], _unit(offs.reshape(-1, 3)), tang[-1:]])
    arc = np.concatenate([[-part.cap0], np.repeat(u, part.segments), [length + part.cap1]])
    loc_r = np.concatenate([[a[0] + part.cap0], np.repeat(np.maximum(np.interp(s, s_keys, part.a),
                                                                     np.interp(s, s_keys, part.b)),
                                                          part.segments), [part.cap1]])
    faces = _tube_faces(part.rings, part.segments)
    weights = bone_weights(part, np.clip(arc, 0.0, length), loc_r, n_joints)
    return PartMesh(verts, faces, cen, rad, weights, arc)


def _tube_faces(rings: int, seg: int) -> np.ndarray:
    """Faces of a tube with poles 0 and last, ring k vertex j at 1 + k*seg + j; outward normals."""
    last = rings * seg + 1
    j = np.arange(seg)
    jn = (j + 1) % seg
    out = [np.stack([np.zeros(seg, int), 1 + jn, 1 + j], axis=1)]
    for k in range(rings - 1):
        r0, r1 = 1 + k * seg, 1 + (k + 1) * seg
        out.append(np.stack([r0 + j, r0 + jn, r1 + jn], axis=1))
        out.append(np.stack([r0 + j, r1 + jn, r1 + j], axis=1))
    rl = 1 + (rings - 1) * seg
    out.append(np.stack([np.full(seg, last), rl + j, rl + jn], axis=1))
    return np.concatenate(out).astype(np.int64)
