"""Gaussian smoothing of an output motion (Sec. 5.1: applied as post-processing; the sigma is
not given, ``cfg.eval.smoothing_sigma_frames``).

Translations are filtered directly. Rotations are not filtered as axis-angle (it wraps at pi and
is not linear): each joint rotation becomes its 6D representation (the first two columns of
the rotation matrix, Zhou et al. 2019, which the paper uses), the 6D sequence is filtered, and
Gram-Schmidt maps it back to a rotation. Frame-to-frame sign flips cannot occur in 6D (unlike
quaternions). Boundaries use 'nearest' padding, so a constant sequence is unchanged.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation


def smooth_translation(transl: np.ndarray, sigma: float) -> np.ndarray:
    """(T,3) -> (T,3), Gaussian filter along time."""
    if sigma <= 0:
        return np.asarray(transl, float).copy()
    return gaussian_filter1d(np.asarray(transl, float), sigma, axis=0, mode="nearest")


def _gram_schmidt(six: np.ndarray) -> np.ndarray:
    a, b = six[..., 0], six[..., 1]
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b - (x * b).sum(-1, keepdims=True) * x
    y = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.stack([x, y, np.cross(x, y)], axis=-1)


def smooth_rotations(axis_angle: np.ndarray, sigma: float) -> np.ndarray:
    """Axis-angle poses (T, J*3) or (T, J, 3) -> same shape, smoothed in the 6D representation."""
    aa = np.asarray(axis_angle, float)
    shape = aa.shape
    if sigma <= 0:
        return aa.copy()
    flat = aa.reshape(shape[0], -1, 3)
    T, J = flat.shape[:2]
    mats = Rotation.from_rotvec(flat.reshape(-1, 3)).as_matrix().reshape(T, J, 3, 3)
    six = gaussian_filter1d(mats[..., :2], sigma, axis=0, mode="nearest")
    out = Rotation.from_matrix(_gram_schmidt(six).reshape(-1, 3, 3)).as_rotvec()
    return out.reshape(shape)


def smooth_smplx_params(params: dict, sigma: float) -> dict:
    """Smooth a dict of SMPL-X parameter sequences: 'transl' as a translation, every other
    (T, 3k) pose key ('global_orient', 'body_pose', '*_hand_pose', ...) as rotations; keys that
    are not per-frame pose arrays (betas, expression) are copied."""
    out = {}
    for k, v in params.items():
        v = np.asarray(v)
        if k == "transl":
            out[k] = smooth_translation(v, sigma)
        elif (k == "global_orient" or k.endswith("_pose")) and v.ndim == 2 and v.shape[1] % 3 == 0:
            out[k] = smooth_rotations(v, sigma)
        else:
            out[k] = v.copy()
    return out
