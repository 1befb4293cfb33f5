"""Preprocessing, part 3: refine the hand pose references against the object (SPEC decision 5).

The paper refines its references with ContactOpt (a learned model, not available offline). We
replace it by a direct optimisation of the right-hand pose (the 45 finger parameters of SMPL-X;
wrist, body and object fixed), minimising

    E(theta) = w_c * sum_{v in C} relu(d_v - tau)            pull target-contact vertices to the surface
             + w_p * sum_{v in H} relu(-s_v)                  push penetrating vertices out
             + w_theta * ||theta - theta_0||^2                stay close to the captured pose

with C the target-contact vertices (GRAB's body contact labels at the reference frame, restricted
to the hand), H all hand vertices, tau the 5 mm contact distance, d_v the distance to the object
surface and s_v the signed distance (negative inside). Distances are in metres; theta in rad.

The object surface is represented by ``refine_surface_points`` area-uniform samples with their
face normals; ``s_v = (v - p) . n_p`` with p the nearest sample (the usual point-plane
approximation, exact near a face; the nearest index is re-found at every step and treated as
constant for the gradient). Adam, ``refine_iterations`` steps of size ``refine_lr``.

Before/after metrics use the mesh itself (``trimesh`` closest points near the surface, sign from
the closest face's normal; see ``mesh_signed_distance``): penetration depth (max over hand vertices inside), contact distance (mean over
target vertices), contact ratio (share of targets within tau).

The refinement never makes a reference worse (issue 18: on a GRAB-format sequence it moved the
contact distance from 2.2 to 9.1 mm and the ratio from 1.0 to 0.32): ``keep_if_not_better``
returns the input pose of every reference whose refined contact distance is larger or whose
contact ratio is lower than before (exact-mesh metrics), so the output is never worse than the
input on either.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class RefineWeights:
    contact: float
    penetration: float
    pose: float
    threshold_m: float
    iterations: int
    lr: float

    @classmethod
    def from_config(cls, pc) -> "RefineWeights":
        return cls(pc.refine_contact_weight, pc.refine_penetration_weight, pc.refine_pose_weight,
                   pc.contact_threshold_m, pc.refine_iterations, pc.refine_lr)


def sample_surface(vertices: np.ndarray, faces: np.ndarray, n: int, seed: int):
    """``n`` area-uniform surface samples and their (outward) face normals, object frame."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False)
    pts, fid = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return np.asarray(pts, np.float32), np.asarray(mesh.face_normals[fid], np.float32)


def signed_distances(verts, points, normals):
    """Point-plane signed distance to the nearest surface sample, and the unsigned distance.
    verts (B, V, 3), points/normals (B, N, 3) -> (s (B, V), d (B, V)) tensors."""
    import torch

    with torch.no_grad():
        idx = torch.cdist(verts, points).argmin(dim=-1)                   # (B, V)
    p = torch.gather(points, 1, idx[..., None].expand(-1, -1, 3))
    n = torch.gather(normals, 1, idx[..., None].expand(-1, -1, 3))
    diff = verts - p
    return (diff * n).sum(-1), diff.norm(dim=-1)


def refinement_energy(s, d, target_mask, pose, pose0, w: RefineWeights):
    """E = w_c sum_C relu(d - tau) + w_p sum_H relu(-s) + w_theta ||theta - theta0||^2, summed over
    the batch. Returns (E, dict of the three terms)."""
    import torch

    e_c = (torch.relu(d - w.threshold_m) * target_mask).sum()
    e_p = torch.relu(-s).sum()
    e_q = ((pose - pose0) ** 2).sum()
    return w.contact * e_c + w.penetration * e_p + w.pose * e_q, {"contact": e_c, "penetration": e_p, "pose": e_q}


def refine_hand_pose(hand_fn: Callable, pose0, points, normals, target_mask, w: RefineWeights):
    """Minimise ``refinement_energy`` over the hand pose, starting at ``pose0`` (B, P).

    ``hand_fn(pose) -> (B, V, 3)`` hand vertices (differentiable, torch); ``points``/``normals``
    (B, N, 3) the object surface in the same frame; ``target_mask`` (B, V) 0/1.
    Returns the refined pose (B, P) as a detached tensor and the energy trace (list of floats).
    """
    import torch

    pose0 = torch.as_tensor(pose0, dtype=torch.float32)
    pts = torch.as_tensor(points, dtype=torch.float32)
    nrm = torch.as_tensor(normals, dtype=torch.float32)
    mask = torch.as_tensor(target_mask, dtype=torch.float32)
    pose = pose0.clone().requires_grad_(True)
    opt = torch.optim.Adam([pose], lr=w.lr)
    trace = []
    for _ in range(w.iterations):
        opt.zero_grad()
        s, d = signed_distances(hand_fn(pose), pts, nrm)
        e, _ = refinement_energy(s, d, mask, pose, pose0, w)
        e.backward()
        opt.step()
        trace.append(float(e.detach()))
    return pose.detach(), trace


def mesh_signed_distance(verts: np.ndarray, vertices: np.ndarray, faces: np.ndarray, near_m: float = 0.02,
                         n_samples: int = 20000):
    """Distance from points (V, 3) to a mesh, signed by the closest face's normal (negative
    inside): returns (s (V,), d (V,)). Exact (``trimesh`` closest point) for points within
    ``near_m`` of the surface; farther points (irrelevant for contact, rare for penetration) get
    the distance and normal sign of the nearest of ``n_samples`` surface samples (fixed seed)."""
    import trimesh
    from scipy.spatial import cKDTree

    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False)
    v = np.asarray(verts, np.float64)
    pts, fid = trimesh.sample.sample_surface(mesh, n_samples, seed=0)
    d, nn = cKDTree(pts).query(v)
    s = np.where(((v - pts[nn]) * mesh.face_normals[fid[nn]]).sum(-1) < 0, -d, d)
    near = np.flatnonzero(d < near_m)
    if near.size:
        closest, dn, tri = trimesh.proximity.closest_point(mesh, v[near])
        sign = np.sign(((v[near] - closest) * mesh.face_normals[tri]).sum(-1))
        d[near] = dn
        s[near] = np.where(sign < 0, -dn, dn)
    return s, d


def surface_metrics(verts: np.ndarray, vertices: np.ndarray, faces: np.ndarray, target_ids: np.ndarray,
                    threshold_m: float) -> dict:
    """Exact-mesh metrics for one posed hand (V, 3) against the object mesh (world frame):
    penetration depth (m, max over inside vertices, 0 if none), contact distance (m, mean over
    targets; NaN without targets), contact ratio (share of targets within ``threshold_m``)."""
    s, dist = mesh_signed_distance(verts, vertices, faces)
    depth = float(max(0.0, -s.min())) if len(s) else 0.0
    t = np.asarray(target_ids, np.int64)
    cd = float(dist[t].mean()) if t.size else float("nan")
    cr = float((dist[t] < threshold_m).mean()) if t.size else float("nan")
    return {"penetration_depth_m": depth, "contact_distance_m": cd, "contact_ratio": cr}


def no_worse(before: dict, after: dict, tol: float = 1e-6) -> bool:
    """True when ``after`` has no larger contact distance and no lower contact ratio than
    ``before`` (``surface_metrics`` dicts). Without targets (NaN) the penetration depth decides."""
    cd0, cd1 = before["contact_distance_m"], after["contact_distance_m"]
    if np.isnan(cd0) or np.isnan(cd1):
        return bool(after["penetration_depth_m"] <= before["penetration_depth_m"] + tol)
    return bool(cd1 <= cd0 + tol and after["contact_ratio"] >= before["contact_ratio"] - tol)


def keep_if_not_better(pose0, pose, before: list, after: list):
    """Per reference: the refined pose when ``no_worse(before, after)``, else the input pose.
    Returns (poses (R, P) numpy, metrics after (the input's where kept), kept (R,) bool)."""
    p0, p1 = np.asarray(pose0, np.float32), np.asarray(pose, np.float32)
    kept = np.array([not no_worse(b, a) for b, a in zip(before, after)], bool)
    out = np.where(kept[:, None], p0, p1)
    metrics = [dict(b) if k else dict(a) for b, a, k in zip(before, after, kept)]
    return out, metrics, kept
