"""Joint limits of the hinges: the whole dataset's pose range with a margin, joined with wide
anatomical ranges (issue 18: limits from a few training clips clipped the test poses, e.g. thumb
limits +-0.1 rad against test thumbs at 0.26 rad, a wrist at 2.88 rad against 2.565).

Each actuated SMPL-X joint is three hinges about the parent-aligned x, y, z axes applied in that
order, i.e. the joint's local rotation R = Rx(a) Ry(b) Rz(c) (scipy's intrinsic 'XYZ' Euler
angles); a box in (a, b, c) is the limit. The paper limits the joints "based on the distribution
of the GRAB dataset"; we take the per-angle minimum and maximum over every sequence of the
dataset, all splits (``pose_stats.npz`` of the preprocess stage; or its percentiles,
``humanoid.limit_stat``), widen both sides by ``humanoid.limit_margin_rad``, always include 0
(evaluation starts in the T-pose), and clip to the Euler chart (a, c in [-pi, pi], b in
[-pi/2, pi/2]). With ``humanoid.limits_include_anatomical`` (default) the box is then joined
with the wide anatomical defaults (``humanoid.default_limits_deg``), so a small dataset cannot
make a joint stiffer than a human's range; without data those defaults alone are used (written
for the left side; the right side mirrors them: under the x -> -x reflection a rotation about x
keeps its sign and rotations about y and z flip).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

EULER_ORDER = "XYZ"
CHART = np.array([[-np.pi, np.pi], [-np.pi / 2, np.pi / 2], [-np.pi, np.pi]])


def euler_from_axis_angle(aa: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle -> (..., 3) intrinsic XYZ Euler angles (the three hinge angles)."""
    aa = np.asarray(aa, np.float64)
    return Rotation.from_rotvec(aa.reshape(-1, 3)).as_euler(EULER_ORDER).reshape(aa.shape)


def axis_angle_from_euler(eul: np.ndarray) -> np.ndarray:
    eul = np.asarray(eul, np.float64)
    return Rotation.from_euler(EULER_ORDER, eul.reshape(-1, 3)).as_rotvec().reshape(eul.shape)


def limits_from_range(lo: np.ndarray, hi: np.ndarray, margin: float) -> np.ndarray:
    """(J, 3, 2) limits from per-angle data bounds (J, 3): widened by margin, containing 0, in the chart."""
    lo = np.minimum(np.asarray(lo, float) - margin, 0.0)
    hi = np.maximum(np.asarray(hi, float) + margin, 0.0)
    lim = np.stack([lo, hi], axis=-1)
    lim[..., 0] = np.maximum(lim[..., 0], CHART[:, 0])
    lim[..., 1] = np.minimum(lim[..., 1], CHART[:, 1])
    return lim


def limits_from_poses(euler: np.ndarray, margin: float, stat: str = "minmax",
                      percentiles=(1.0, 99.0)) -> np.ndarray:
    """(J, 3, 2) limits from hinge angles of N frames, ``euler`` (N, J, 3)."""
    euler = np.asarray(euler, float)
    if euler.ndim != 3 or euler.shape[-1] != 3 or len(euler) == 0:
        raise ValueError(f"limits_from_poses: expected (N>0, J, 3) Euler angles, got {euler.shape}")
    if stat == "minmax":
        lo, hi = euler.min(0), euler.max(0)
    elif stat == "percentile":
        lo, hi = np.percentile(euler, percentiles[0], axis=0), np.percentile(euler, percentiles[1], axis=0)
    else:
        raise ValueError(f"humanoid.limit_stat = '{stat}': use 'minmax' or 'percentile'")
    return limits_from_range(lo, hi, margin)


def limits_from_pose_stats(path: Path, margin: float, stat: str = "minmax") -> np.ndarray:
    """(55, 3, 2) limits from the preprocess stage's ``pose_stats.npz`` (keys euler_xyz_*)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: pose statistics not found; run the preprocess stage first")
    keys = {"minmax": ("euler_xyz_min", "euler_xyz_max"), "percentile": ("euler_xyz_p_lo", "euler_xyz_p_hi")}
    if stat not in keys:
        raise ValueError(f"humanoid.limit_stat = '{stat}': use 'minmax' or 'percentile'")
    with np.load(path) as z:
        for k in keys[stat]:
            if k not in z.files:
                raise ValueError(f"{path}: key '{k}' missing; rerun the preprocess stage")
        lo, hi = z[keys[stat][0]], z[keys[stat][1]]
    if lo.shape != (55, 3):
        raise ValueError(f"{path}: '{keys[stat][0]}' has shape {lo.shape}, expected (55, 3)")
    return limits_from_range(lo, hi, margin)


def default_limits(names: list, table: dict) -> np.ndarray:
    """(J, 3, 2) anatomical defaults in radians from ``table`` (degrees; keys without side/digit,
    finger keys may carry their digit, e.g. 'thumb1' before 'thumb')."""
    out = np.zeros((len(names), 3, 2))
    for j, n in enumerate(names):
        base = n.removeprefix("left_").removeprefix("right_")
        key = base if base in table else base.rstrip("0123456789")
        if key not in table:
            out[j] = CHART  # joints without an entry (e.g. dropped ones) are unconstrained
            continue
        lim = np.deg2rad(np.asarray(table[key], float))
        if lim.shape != (3, 2):
            raise ValueError(f"humanoid.default_limits_deg['{key}'] must be 3 pairs [lo, hi] (x, y, z)")
        if n.startswith("right_"):
            lim[1:] = -lim[1:, ::-1]
        out[j] = lim
    return out


def join_limits(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(J, 3, 2) the smallest boxes containing both ``a`` and ``b``."""
    return np.stack([np.minimum(a[..., 0], b[..., 0]), np.maximum(a[..., 1], b[..., 1])], axis=-1)


def humanoid_limits(names: list, hc, pose_stats=None) -> tuple[np.ndarray, str]:
    """(55, 3, 2) limits of config ``hc`` (``cfg.humanoid``) and a description of their source:
    the data's range (``pose_stats``) + margin, joined with the anatomical defaults when
    ``hc.limits_include_anatomical``; the anatomical defaults alone without data."""
    anat = default_limits(names, hc.default_limits_deg)
    if pose_stats is None:
        return anat, "anatomical defaults (no data)"
    lim = limits_from_pose_stats(pose_stats, hc.limit_margin_rad, hc.limit_stat)
    src = f"data ({Path(pose_stats).name}, {hc.limit_stat}, margin {hc.limit_margin_rad} rad)"
    if hc.limits_include_anatomical:
        lim, src = join_limits(lim, anat), src + " joined with the anatomical defaults"
    return lim, src
