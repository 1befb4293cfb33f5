"""The paper's evaluation metrics (Sec. 5.2 and supp. "Metric details"), one pure function each.

All inputs are numpy arrays in SI units (metres, seconds); all thresholds are arguments that the
callers take from ``cfg.eval``. Outputs are SI too (m, m^3, fractions); the conversion to the
paper's printed units (mm, %, cm^3) happens once, in ``eval.aggregate``.

Conventions: world z-up, floor at ``ground_z``; a sequence has T frames at ``fps``.
"""
from __future__ import annotations

import math

import numpy as np

from .geometry import inside_mesh, surface_distance
from ..tasks.hoi_terms import target_schedule_step   # the schedule training follows (issue 24)


# --------------------------------------------------------------------------- ground distance, GD
def lowest_z(vertices: np.ndarray) -> np.ndarray:
    """z_i = min_z(V_i): height of the lowest vertex of each frame, vertices (T,V,3) -> (T,)."""
    return np.asarray(vertices)[..., 2].min(axis=-1)


def ground_distance(z_low: np.ndarray, ground_z: float = 0.0) -> float:
    """GD (supp. Metric details, eq. for GD), in metres:

        GD = sum_i z_i I[z_i > 0] / sum_i I[z_i > 0]  -  sum_i z_i I[z_i < 0] / sum_i I[z_i < 0]

    i.e. the mean floating height over floating frames plus the mean penetration depth over
    penetrating frames (each term 0 when no frame falls in it), with z_i the lowest vertex
    height relative to the floor. The same function gives GD in the simulator when ``z_low``
    is the lowest point of the humanoid's collision geometry.
    """
    z = np.asarray(z_low, dtype=np.float64) - ground_z
    if z.size == 0:
        raise ValueError("ground_distance: empty sequence")
    up, down = z > 0, z < 0
    floating = z[up].mean() if up.any() else 0.0
    penetrating = z[down].mean() if down.any() else 0.0
    return float(floating - penetrating)


# ------------------------------------------------------------------------------ foot skating, FS
def foot_skating(vertices: np.ndarray, threshold_m_per_frame: float, fps: float, reference_fps: float) -> float:
    """FS (supp. Metric details, after GOAL): share of frames whose foot-ground contact point
    slides horizontally faster than ``threshold_m_per_frame`` (1 cm per frame at GOAL's 30 fps).

    The foot in contact in frame i is, as in the paper, the body's lowest vertex
    j = argmin_z(V_i) (no height threshold: floating is what GD scores). Its velocity is the
    forward difference of *that vertex* between frames i and i+1, z ignored:
    ||(v_j(i+1) - v_j(i))_xy||. N_tot = T - 1 velocity frames. For a sequence at another rate
    the threshold keeps its speed, threshold x reference_fps / fps per frame. Returns a fraction
    (x 100 for the paper's %).
    """
    v = np.asarray(vertices, dtype=np.float64)
    if v.ndim != 3 or v.shape[0] < 2:
        raise ValueError(f"foot_skating: need vertices (T>=2, V, 3), got {v.shape}")
    j = v[:-1, :, 2].argmin(axis=1)
    t = np.arange(v.shape[0] - 1)
    step = np.linalg.norm(v[t + 1, j, :2] - v[t, j, :2], axis=-1)
    thr = threshold_m_per_frame * reference_fps / fps
    return float((step > thr).mean())


# ---------------------------------------------------------------- interpenetration, IV and ID
def interpenetration_volume(object_voxel_centres: np.ndarray, hand_vertices: np.ndarray,
                            hand_faces: np.ndarray, pitch: float, threshold: float, backend: str = "numpy") -> float:
    """IV of one frame, m^3 (GraspTTA lineage, NOTES "Metric references"): the object's voxel
    centres (pitch 5 mm, see ``geometry.voxel_centres_inside``) that lie inside the closed hand
    mesh, times pitch^3. Both in the same (object) frame."""
    inside = inside_mesh(object_voxel_centres, hand_vertices, hand_faces, threshold, backend)
    return float(inside.sum() * pitch ** 3)


def interpenetration_depth(hand_vertices: np.ndarray, object_vertices: np.ndarray,
                           object_faces: np.ndarray, threshold: float, backend: str = "numpy") -> float:
    """ID of one frame, m (supp. Metric details): the largest distance to the object surface
    among hand vertices inside the object (winding number > threshold); 0 if none is inside."""
    inside = inside_mesh(hand_vertices, object_vertices, object_faces, threshold, backend)
    if not inside.any():
        return 0.0
    return float(surface_distance(np.asarray(hand_vertices)[inside], object_vertices, object_faces,
                                  backend=backend).max())


# ------------------------------------------------------------------------------ contact ratio, CR
def contact_ratio(hand_vertices: np.ndarray, object_vertices: np.ndarray, object_faces: np.ndarray,
                  contact_m: float, backend: str = "numpy") -> float:
    """CR (Sec. 5.2, supp.): fraction of hand vertices within ``contact_m`` (5 mm, unsigned
    distance to the object surface) per frame, averaged over the frames. hand_vertices (T,H,3)
    in the object frame."""
    h = np.asarray(hand_vertices, dtype=np.float64)
    if h.ndim == 2:
        h = h[None]
    per_frame = [(surface_distance(f, object_vertices, object_faces, contact_m, backend) <= contact_m).mean()
                 for f in h]
    return float(np.mean(per_frame))


# ------------------------------------------------------------- trajectory targets reached, TTR
def ttr_sequential(wrist: np.ndarray, targets: np.ndarray, start_frame: int, fps: float,
                   radius_m: float, window_s: float) -> tuple[int, int]:
    """TTR counts (Sec. 5.2 + supp.): targets are pursued in order. The first becomes active at
    ``start_frame``; an active target is *reached* at the first frame with ||wrist - target|| <=
    radius (12 cm), *failed* when it has been active for ``window_s`` (0.2 s) without being
    reached; either way the next target becomes active on the following frame. Targets still
    pending when the sequence ends fail. Returns (N_success, N_tot = number of targets). The step is
    ``tasks.hoi_terms.target_schedule_step``, the one the training env's targets follow."""
    import torch


    wrist, targets = np.asarray(wrist, float), np.asarray(targets, float).reshape(-1, 3)
    window = int(round(window_s * fps))
    L = lambda v: torch.tensor([int(v)])  # noqa: E731
    idx, n_ok, since, started = L(0), L(0), L(start_frame), torch.tensor([False])
    n_t, yes = L(len(targets)), torch.tensor([True])
    for f in range(max(int(start_frame), 0), len(wrist)):
        k = int(idx)
        if k >= len(targets):
            break
        dist = torch.tensor([float(np.linalg.norm(wrist[f] - targets[k]))])
        idx, n_ok, since, started = target_schedule_step(idx, n_ok, since, started, dist, L(f), yes, n_t,
                                                         float(radius_m), window)
    return int(n_ok), len(targets)


def ttr_timed(wrist: np.ndarray, targets: np.ndarray, target_frames: np.ndarray, fps: float,
              radius_m: float, window_s: float) -> tuple[int, int]:
    """TTR counts, schedule variant: target k (due at frame ``target_frames[k]``) is reached when
    the wrist is within ``radius_m`` of it in some frame of [due, due + window_s]."""
    wrist, targets = np.asarray(wrist, float), np.asarray(targets, float).reshape(-1, 3)
    window = int(round(window_s * fps))
    n_ok = 0
    for tgt, f0 in zip(targets, np.asarray(target_frames, int)):
        seg = wrist[max(f0, 0):f0 + window + 1]
        n_ok += int(len(seg) > 0 and (np.linalg.norm(seg - tgt, axis=1) <= radius_m).any())
    return n_ok, len(targets)


# ----------------------------------------------------------------------------- grasp success
def support_height(object_xy: np.ndarray, table: dict | None, ground_z: float) -> np.ndarray:
    """Height of the surface under the object per frame (T,): the table top where the object's
    xy lies over the table footprint ``table = {xmin, xmax, ymin, ymax, top}``, else the floor."""
    xy = np.asarray(object_xy, float).reshape(-1, 2)
    h = np.full(len(xy), float(ground_z))
    if table is not None:
        over = ((xy[:, 0] >= table["xmin"]) & (xy[:, 0] <= table["xmax"])
                & (xy[:, 1] >= table["ymin"]) & (xy[:, 1] <= table["ymax"]))
        h[over] = float(table["top"])
    return h


def held_mask(object_low_z: np.ndarray, support_z: np.ndarray, tol_m: float,
              hand_contact: np.ndarray | None = None) -> np.ndarray:
    """Frames in which the object is held (T,) bool: its lowest point is more than ``tol_m``
    above the surface beneath it (not resting on, i.e. not dropped to, table or ground) and,
    when ``hand_contact`` is given (sim finger-object contact force > 0), the hand touches it."""
    held = np.asarray(object_low_z, float) > np.asarray(support_z, float) + tol_m
    if hand_contact is not None:
        held &= np.asarray(hand_contact, bool)
    return held


def held_from_contacts(hand_contact: np.ndarray, support_contact: np.ndarray) -> np.ndarray:
    """Frames in which the object is held, from the simulator's contact sensor: a hand-object
    contact force and no object-floor or object-table contact force (the object has not dropped
    to the ground or the table). Arrays of equal shape, bool."""
    return np.asarray(hand_contact, bool) & ~np.asarray(support_contact, bool)


def grasp_success(held: np.ndarray, fps: float, hold_s: float) -> bool:
    """Grasp success (Sec. 5.2, supp.): the object is held, not dropped to the ground or the
    table, for at least ``hold_s`` (0.5 s) = ceil(hold_s x fps) consecutive frames. For our
    policy this includes approaching and lifting the object off the table; for kinematic
    sequences the held pose is replayed with PD for exactly ``hold_s`` without a table, so
    success means every frame of that replay is held."""
    need = max(1, math.ceil(hold_s * fps - 1e-9))
    run = best = 0
    for h in np.asarray(held, bool):
        run = run + 1 if h else 0
        best = max(best, run)
    return best >= need
