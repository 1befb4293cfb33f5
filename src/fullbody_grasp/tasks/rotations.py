"""Rotation helpers: quaternion algebra, the continuous 6D representation, geodesic angles.

Quaternions are (x, y, z, w) as in warp/Newton. The 6D representation (Zhou et al. 2019) keeps
the first two columns of the rotation matrix; converting back orthonormalises them with
Gram-Schmidt, so any 6-vector with independent halves maps to a valid rotation.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F


def quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hamilton product a * b of (x, y, z, w) quaternions (rotate by b first, then a)."""
    ax, ay, az, aw = a.unbind(-1)
    bx, by, bz, bw = b.unbind(-1)
    return torch.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], dim=-1)


def quat_conj(q: torch.Tensor) -> torch.Tensor:
    """Conjugate (= inverse for unit quaternions)."""
    return torch.cat([-q[..., :3], q[..., 3:]], dim=-1)


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4): v' = v + 2w (u x v) + 2 u x (u x v)."""
    u, w = q[..., :3], q[..., 3:]
    uv = torch.cross(u, v, dim=-1)
    return v + 2.0 * (w * uv + torch.cross(u, uv, dim=-1))


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Express world vectors v in the frame rotated by q: R(q)^T v."""
    return quat_rotate(quat_conj(q), v)


def quat_from_axis_angle(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Unit quaternion of a rotation by ``angle`` (rad, shape (...)) about ``axis`` (..., 3)."""
    axis = F.normalize(axis, dim=-1)
    half = 0.5 * angle.unsqueeze(-1)
    return torch.cat([axis * torch.sin(half), torch.cos(half)], dim=-1)


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrix (..., 3, 3) of unit quaternions (x, y, z, w)."""
    x, y, z, w = F.normalize(q, dim=-1).unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    ], dim=-1).reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(m: torch.Tensor) -> torch.Tensor:
    """Unit quaternion (x, y, z, w) with w >= 0 of rotation matrices (..., 3, 3).

    Uses the largest of the four candidate denominators per element (numerically stable for
    rotations near 180 degrees).
    """
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    cand = torch.stack([1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22], -1)
    best = cand.argmax(-1, keepdim=True)
    s = torch.sqrt(cand.clamp_min(1e-12))  # s_k = 2 |q_k| for candidate component k
    # candidate k: q = (numerators of row k) / (4 |q_k|) = (row k) / (2 s_k)
    qx = torch.stack([s[..., 0] ** 2, m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0], m[..., 2, 1] - m[..., 1, 2]], -1)
    qy = torch.stack([m[..., 0, 1] + m[..., 1, 0], s[..., 1] ** 2, m[..., 1, 2] + m[..., 2, 1], m[..., 0, 2] - m[..., 2, 0]], -1)
    qz = torch.stack([m[..., 0, 2] + m[..., 2, 0], m[..., 1, 2] + m[..., 2, 1], s[..., 2] ** 2, m[..., 1, 0] - m[..., 0, 1]], -1)
    qw = torch.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1], s[..., 3] ** 2], -1)
    allq = torch.stack([qx, qy, qz, qw], dim=-2) / (2.0 * s.unsqueeze(-1))  # (..., 4 cand, 4 comp)
    q = torch.gather(allq, -2, best.unsqueeze(-1).expand(best.shape[:-1] + (1, 4))).squeeze(-2)
    q = F.normalize(q, dim=-1)
    return torch.where(q[..., 3:] < 0, -q, q)


def matrix_to_6d(m: torch.Tensor) -> torch.Tensor:
    """First two columns of R, concatenated: (..., 6) = [R[:, 0], R[:, 1]]."""
    return torch.cat([m[..., :, 0], m[..., :, 1]], dim=-1)


def sixd_to_matrix(d6: torch.Tensor) -> torch.Tensor:
    """Gram-Schmidt: b1 = a1/|a1|, b2 = unit(a2 - <b1, a2> b1), b3 = b1 x b2; columns of R."""
    a1, a2 = d6[..., :3], d6[..., 3:6]
    b1 = F.normalize(a1, dim=-1)
    b2 = F.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def quat_to_6d(q: torch.Tensor) -> torch.Tensor:
    """Quaternion (x, y, z, w) -> 6D rotation."""
    return matrix_to_6d(quat_to_matrix(q))


def sixd_to_quat(d6: torch.Tensor) -> torch.Tensor:
    """6D rotation -> unit quaternion (x, y, z, w), w >= 0."""
    return matrix_to_quat(sixd_to_matrix(d6))


def quat_geodesic_angle(q1: torch.Tensor, q2: torch.Tensor) -> torch.Tensor:
    """Geodesic angle between rotations: arccos(2 <q1, q2>^2 - 1) in [0, pi] (SPEC decision 2).

    The supplementary prints (q o q_bar) inside arccos(2 x^2 - 1); that identity holds for the
    quaternion *inner product* (cos(angle/2) = |<q1, q2>|), so this is what we use. The argument
    is clamped to [-1, 1] against round-off.
    """
    dot = (F.normalize(q1, dim=-1) * F.normalize(q2, dim=-1)).sum(-1)
    return torch.arccos((2.0 * dot * dot - 1.0).clamp(-1.0, 1.0))


def heading_quat(q: torch.Tensor) -> torch.Tensor:
    """Yaw-only part of a rotation: rotation about world z by the heading of the body x axis."""
    ex = torch.tensor([1.0, 0.0, 0.0], dtype=q.dtype, device=q.device).expand(q.shape[:-1] + (3,))
    ez = torch.tensor([0.0, 0.0, 1.0], dtype=q.dtype, device=q.device).expand(q.shape[:-1] + (3,))
    fwd = quat_rotate(q, ex)
    return quat_from_axis_angle(ez, torch.atan2(fwd[..., 1], fwd[..., 0]))
