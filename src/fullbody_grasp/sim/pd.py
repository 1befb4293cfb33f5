"""The paper's PD law with residual actions (Sec. 3.1, Eq. "pd_target").

    tau = k_p (theta_hat - theta) - k_d theta_dot,      theta_hat = theta_ref + k_s a

with ``theta_ref`` = the current finger pose for the hand DoF (the hand policy acts as a
residual on where the fingers are) and the centre of the joint limits for the body DoF. The
torque itself is applied by MuJoCo's position actuators (gain k_p, bias -k_p theta - k_d
theta_dot), integrated implicitly; ``pd_torque`` is the same law written out, for tests and docs.
"""
from __future__ import annotations

import torch


def theta_ref(theta: torch.Tensor, limit_centre: torch.Tensor, is_hand: torch.Tensor) -> torch.Tensor:
    """Reference pose: current angle for hand DoF, centre of the limits for body DoF. (W, n)."""
    return torch.where(is_hand, theta, limit_centre.expand_as(theta))


def theta_hat(theta: torch.Tensor, limit_centre: torch.Tensor, is_hand: torch.Tensor,
              k_s: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
    """PD target theta_hat = theta_ref + k_s a (per-DoF action scale k_s)."""
    return theta_ref(theta, limit_centre, is_hand) + k_s * a


def pd_torque(theta_hat_: torch.Tensor, theta: torch.Tensor, theta_dot: torch.Tensor,
              k_p: torch.Tensor, k_d: torch.Tensor) -> torch.Tensor:
    """tau = k_p (theta_hat - theta) - k_d theta_dot."""
    return k_p * (theta_hat_ - theta) - k_d * theta_dot
