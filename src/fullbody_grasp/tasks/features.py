"""State features phi of the priors (paper Sec. 4.1) and their discriminator subsets (supp. A.1).

Frames. "Root-relative" is the root's *heading* frame (yaw about world z only), as in ASE: the
features stay invariant to where the character stands and which way it faces, but still show
the gravity direction (a full root-frame transform would hide the character's tilt, which the
paper's features otherwise do not contain). "Wrist-relative" (hand prior) is the full wrist frame:
the hand prior's wrist is fixed in space, so there is no gravity cue to keep.

Rotations enter as 6D (Zhou et al.); the paper gives their velocities as R^{J x 6}, i.e. the time
derivative of the 6D representation, which ``sixd_rate`` computes by a backward difference.
"""
from __future__ import annotations

import torch

from .rotations import heading_quat, quat_conj, quat_mul, quat_rotate_inverse, quat_to_6d


def sixd_rate(rot6d: torch.Tensor, rot6d_prev: torch.Tensor, dt: float) -> torch.Tensor:
    """theta_dot as printed (R^{J x 6}): backward difference of the 6D rotations, per second."""
    if dt <= 0:
        raise ValueError(f"sixd_rate: dt must be > 0 (policy step in seconds), got {dt}")
    return (rot6d - rot6d_prev) / dt


def wrist_relative(points: torch.Tensor, wrist_pos: torch.Tensor, wrist_quat: torch.Tensor) -> torch.Tensor:
    """x_h: points (N, K, 3) in the wrist frame, R_w^T (p - p_w)."""
    q = wrist_quat.unsqueeze(-2).expand(points.shape[:-1] + (4,))
    return quat_rotate_inverse(q, points - wrist_pos.unsqueeze(-2))


def root_relative(vectors: torch.Tensor, root_quat: torch.Tensor, origin: torch.Tensor | None = None) -> torch.Tensor:
    """Vectors (N, K, 3) (positions when ``origin`` is the root position) in the root heading frame."""
    h = heading_quat(root_quat).unsqueeze(-2).expand(vectors.shape[:-1] + (4,))
    v = vectors - origin.unsqueeze(-2) if origin is not None else vectors
    return quat_rotate_inverse(h, v)


def root_relative_rotations(joint_quat: torch.Tensor, root_quat: torch.Tensor) -> torch.Tensor:
    """theta_b: world joint rotations (N, J, 4) expressed in the root heading frame, as 6D (N, J, 6)."""
    h = heading_quat(root_quat).unsqueeze(-2).expand(joint_quat.shape)
    return quat_to_6d(quat_mul(quat_conj(h), joint_quat))


def local_rotations(joint_quat: torch.Tensor, parent_quat: torch.Tensor) -> torch.Tensor:
    """theta_b^D / theta_h: parent-relative rotations q_parent^-1 q_joint as 6D (N, J, 6)."""
    return quat_to_6d(quat_mul(quat_conj(parent_quat), joint_quat))


def _flat(*parts: torch.Tensor) -> torch.Tensor:
    n = parts[0].shape[0]
    return torch.cat([p.reshape(n, -1) for p in parts], dim=-1)


def phi_h(theta_h: torch.Tensor, theta_h_dot: torch.Tensor, x_h: torch.Tensor) -> torch.Tensor:
    """Hand-prior features (theta_h, theta_h_dot, x_h), flattened to (N, D).

    theta_h (N, J, 6) local hand joint rotations without the global wrist orientation,
    theta_h_dot (N, J, 6) their rates, x_h (N, K, 3) wrist-relative joint positions.
    """
    return _flat(theta_h, theta_h_dot, x_h)


def phi_h_D(theta_h: torch.Tensor, theta_h_dot: torch.Tensor, x_tips: torch.Tensor) -> torch.Tensor:
    """Hand discriminator features (supp. A.1): as phi_h but with wrist-relative fingertip positions only."""
    return _flat(theta_h, theta_h_dot, x_tips)


def phi_b(theta_b: torch.Tensor, theta_b_dot: torch.Tensor, x_b: torch.Tensor, x_b_dot: torch.Tensor,
          h_b: torch.Tensor, t_b_dot: torch.Tensor) -> torch.Tensor:
    """Body-prior features (theta_b, theta_b_dot, x_b, x_b_dot, h_b, t_b_dot), flattened to (N, D).

    theta_b (N, J, 6) root-relative joint rotations (root excluded) and theta_b_dot their rates;
    x_b, x_b_dot (N, K, 3) root-relative joint positions/velocities (root excluded); h_b (N,) root
    height (world z); t_b_dot (N, 3) root linear velocity in the root heading frame.
    """
    return _flat(theta_b, theta_b_dot, x_b, x_b_dot, h_b.reshape(-1, 1), t_b_dot)


def phi_b_D(theta_b_local: torch.Tensor, theta_b_local_dot: torch.Tensor, x_key: torch.Tensor,
            h_b: torch.Tensor, t_b_dot: torch.Tensor) -> torch.Tensor:
    """Body discriminator features (supp. A.1): parent-relative rotations and rates, root-relative
    key-joint positions (L/R elbow, wrist, knee, ankle, foot), root height, root linear velocity."""
    return _flat(theta_b_local, theta_b_local_dot, x_key, h_b.reshape(-1, 1), t_b_dot)


def transition_pair(phi_s: torch.Tensor, phi_s_next: torch.Tensor) -> torch.Tensor:
    """(phi(s), phi(s')) concatenated: the discriminator's and encoder's input (N, 2D)."""
    return torch.cat([phi_s, phi_s_next], dim=-1)
