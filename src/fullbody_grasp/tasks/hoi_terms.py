"""Hand-object task: goal features g_* (Sec. 4.2, supp. A.3) and the task reward (supp. B).

Shapes: N worlds, J hand joints (wrist first, index 0), T trajectory targets. Every reward term
is per world (N,). Printed constants of the formulas (0.5, 1.25, 1.5, 2.5, 1.6, 0.25) are passed
in from ``configs/base.yaml`` (each term's block of hoi.reward.terms), never written here.

Choices where the supplementary is silent (cited in the config):
- r_c,force: the printed exp(0.25 min(|f_h|, beta_c m_o)) I[c_bar = c = 1] multiplies a scalar by a
  per-joint indicator; we use each joint's own hand-object force and average over the target
  contacts (the same normaliser c_bar^T c_bar as the contact-mask term), so the term stays in
  [0, exp(0.25 beta_c m_o)] whatever the number of target contacts; m_o is the mass in kg.
- worlds without target contacts get c_mask = 0 and r_c,force = 0 (no division by zero).
- trajectory targets follow one schedule with the TTR metric (``target_schedule_step``): active
  after the grasp, reached within ``reach_radius`` (12 cm), dropped after 0.2 s; N_success counts
  the reached ones (issue 24, SPEC d.11).
- eta: "in contact" = any hand-object contact; "lifted" = in contact and no object-table force;
  "raised" = lifted and the object's z above its start by more than ``rise``.
"""
from __future__ import annotations

import torch

from .body_prior import r_xi_b
from .band_kernel import band_excess
from .rotations import quat_conj, quat_geodesic_angle, quat_mul, quat_to_6d
from .rotations import heading_quat, quat_mul, quat_rotate_inverse, quat_to_6d


# --- goal features ---------------------------------------------------------------------------
def g_x(x_bar: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """g_x = x_bar_h - x_h (N, J, 3): target minus current joint positions (same frame)."""
    return x_bar - x


def g_theta(q_bar: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """g_theta = theta_bar_h (-) theta_h as 6D of the rotation difference q_bar q^-1 (N, J, 6)."""
    return quat_to_6d(quat_mul(q_bar, quat_conj(q)))


def contacts(force_norm: torch.Tensor, threshold: float) -> torch.Tensor:
    """Binary contact vector c_h (float): 1 where a body's net contact force exceeds ``threshold``."""
    return (force_norm > threshold).to(force_norm.dtype)


def achieved_contacts(c_bar: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """c_bar (-) c = I[c_bar = c = 1] (N, J)."""
    return c_bar * c


def g_c(c_bar: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
    """g_c = (c_bar, c_bar (-) c), (N, 2J)."""
    return torch.cat([c_bar, achieved_contacts(c_bar, c)], dim=-1)


def g_xi(t_b_target: torch.Tensor, t_b: torch.Tensor, t_h_target: torch.Tensor, t_h: torch.Tensor) -> torch.Tensor:
    """g_xi = (t_b^i - t_b, t_h^i - t_h), (N, 6)."""
    return torch.cat([t_b_target - t_b, t_h_target - t_h], dim=-1)


# --- static grasp reward ---------------------------------------------------------------------
def delta_x(x_bar: torch.Tensor, x: torch.Tensor, beta_x: float, as_printed: bool = False) -> torch.Tensor:
    """Delta x_{a:b} = sum_j band_excess(||x_bar^j - x^j||, beta_x) over the joints given (N,) (SPEC d.8)."""
    return band_excess(torch.linalg.norm(x_bar - x, dim=-1), beta_x, as_printed).sum(-1)


def r_x(x_bar: torch.Tensor, x: torch.Tensor, beta_x: float, w_all: float, alpha_all: float,
        alpha_wrist: float, as_printed: bool = False) -> torch.Tensor:
    """r_x = w_all exp(-alpha_all Delta x_{1:J}) + exp(-alpha_wrist Delta x_{1:1}); joint 0 = wrist.

    Positions in the object frame (the caller transforms them). Paper: w_all 0.5, alpha 1.25, 1.5.
    """
    return (w_all * torch.exp(-alpha_all * delta_x(x_bar, x, beta_x, as_printed))
            + torch.exp(-alpha_wrist * delta_x(x_bar[:, :1], x[:, :1], beta_x, as_printed)))


def r_theta(q_bar: torch.Tensor, q: torch.Tensor, beta_theta: float, alpha: float,
            as_printed: bool = False) -> torch.Tensor:
    """r_theta = exp(-alpha band_excess(mean_j angle(q^j, q_bar^j), beta_theta)); paper alpha 2.5 (SPEC d.8).

    angle = arccos(2 <q, q_bar>^2 - 1), the geodesic angle (SPEC decision 2).
    """
    mean_angle = quat_geodesic_angle(q, q_bar).mean(-1)
    return torch.exp(-alpha * band_excess(mean_angle, beta_theta, as_printed))


def c_mask(c_bar: torch.Tensor, c: torch.Tensor, c_prev: torch.Tensor) -> torch.Tensor:
    """c_mask = c_bar^T c / c_bar^T c_bar + c_bar^T c_prev / c_bar^T c_bar; 0 without target contacts."""
    n_target = (c_bar * c_bar).sum(-1)
    num = (c_bar * c).sum(-1) + (c_bar * c_prev).sum(-1)
    return torch.where(n_target > 0, num / n_target.clamp_min(1.0), torch.zeros_like(num))


def r_c_mask(c_bar: torch.Tensor, c: torch.Tensor, c_prev: torch.Tensor, alpha: float) -> torch.Tensor:
    """r_c,mask = 1 - exp(-alpha c_mask); paper alpha 1.6."""
    return 1.0 - torch.exp(-alpha * c_mask(c_bar, c, c_prev))


def r_c_force(f_h: torch.Tensor, c_bar: torch.Tensor, c: torch.Tensor, m_o: torch.Tensor, beta_c: float,
              alpha: float) -> torch.Tensor:
    """r_c,force: mean over target contacts of exp(alpha min(|f_h^j|, beta_c m_o)) I[c_bar^j = c^j = 1].

    f_h (N, J) per-joint hand-object force magnitudes (N), m_o (N,) object mass (kg); paper alpha 0.25.
    """
    eta_force = torch.minimum(f_h, (beta_c * m_o).unsqueeze(-1))
    per_joint = torch.exp(alpha * eta_force) * achieved_contacts(c_bar, c)
    n_target = c_bar.sum(-1)
    return torch.where(n_target > 0, per_joint.sum(-1) / n_target.clamp_min(1.0), torch.zeros_like(n_target))


def r_c_tab(f_h_total: torch.Tensor, f_tab: torch.Tensor, contact_force_threshold: float) -> torch.Tensor:
    """r_c,tab = I[f_h > 0] I[f_tab = 0]: hand touches the object and nothing presses on the table.

    ``contact_force_threshold`` (N) is the force treated as zero (paper: exactly 0).
    """
    return ((f_h_total > contact_force_threshold) & (f_tab <= contact_force_threshold)).to(f_h_total.dtype)


def r_c(c_bar, c, c_prev, f_h, m_o, f_tab, *, alpha_mask: float, beta_c: float, alpha_force: float,
        force_threshold: float) -> torch.Tensor:
    """r_c = r_c,mask + r_c,force + r_c,tab (f_h (N, J) per-joint force magnitudes)."""
    return (r_c_mask(c_bar, c, c_prev, alpha_mask)
            + r_c_force(f_h, c_bar, c, m_o, beta_c, alpha_force)
            + r_c_tab(f_h.sum(-1), f_tab, force_threshold))


# --- trajectory reward and targets -----------------------------------------------------------
def r_xi(t_b_target, t_b, t_h_target, t_h, n_success: torch.Tensor, *, beta_b: float, beta_h: float,
         alpha_b: float, alpha_h: float, alpha_s: float, as_printed: bool = False) -> torch.Tensor:
    """r_xi = exp(-alpha_b Delta t_b) + exp(-alpha_h Delta t_h) + alpha_s N_success."""
    return (r_xi_b(t_b_target, t_b, t_h_target, t_h, beta_b, beta_h, alpha_b, alpha_h, as_printed)
            + alpha_s * n_success)


def current_targets(trajectory: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """The i-th target of each world: trajectory (N, T, D), idx (N,) in [0, T] (T = all reached -> last)."""
    last = trajectory.shape[1] - 1
    i = idx.clamp(max=last).long()
    return trajectory[torch.arange(trajectory.shape[0], device=trajectory.device), i]


def target_schedule_step(idx, n_ok, since, started, dist, frame, start_now, n_targets, radius: float,
                         window: int):
    """One frame of the trajectory-target schedule, shared by training (``hoi_commands.advance``)
    and the TTR metric (``eval.metrics.ttr_sequential``), all (N,) tensors:

    ``idx`` targets resolved so far (the current one), ``n_ok`` reached so far (N_success),
    ``since`` the frame the current target became current, ``started`` whether the schedule runs,
    ``dist`` wrist distance to the current target at ``frame``, ``start_now`` where the schedule
    may start at ``frame``. A running schedule's current target is *reached* when ``dist <=
    radius``, *dropped* when it has been current for ``window`` frames without that; either way
    the next target is current from the following frame. Returns (idx, n_ok, since, started)."""
    begin = start_now & ~started
    started = started | start_now
    since = torch.where(begin, frame, since)
    pending = started & (idx < n_targets)
    reached = pending & (dist <= radius)
    dropped = pending & ~reached & (frame - since + 1 >= window)
    done = reached | dropped
    return (idx + done.long(), n_ok + reached.long(), torch.where(done, frame + 1, since), started)


# --- regularisation --------------------------------------------------------------------------
def finite_difference(history: torch.Tensor, dt: float, order: int) -> torch.Tensor:
    """order-th backward difference of the newest sample; history (N, K, 3) oldest first, K > order."""
    if history.shape[1] <= order:
        raise ValueError(f"finite_difference: need more than {order} samples, got {history.shape[1]}")
    return torch.diff(history, n=order, dim=1)[:, -1] / dt ** order


def r_reg(v_o: torch.Tensor, t_h_history: torch.Tensor, dt: float, order: int) -> torch.Tensor:
    """r_reg = exp(-||t_dot_o||) + exp(-||D^order t_h||): object speed and hand acceleration/jerk.

    The supplementary prints the second derivative (t_ddot_h) and calls it jerk; ``order`` comes
    from the config (2 = as printed).
    """
    return torch.exp(-torch.linalg.norm(v_o, dim=-1)) + torch.exp(
        -torch.linalg.norm(finite_difference(t_h_history, dt, order), dim=-1))


# --- phase variable --------------------------------------------------------------------------
ETA_CONTACT_STATE = 3   # eta's "hand in contact" state: the grasp that starts targets and guidance


def eta(wrist_obj_dist: torch.Tensor, hand_contact: torch.Tensor, obj_table_contact: torch.Tensor,
        obj_rise: torch.Tensor, *, far: float, near: float, rise: float, n_states: int) -> torch.Tensor:
    """Phase variable in [0, 1]: the highest of the six states reached, quantised k / (n_states - 1).

    0: distance > far; 1: near < distance <= far; 2: distance <= near; 3: hand-object contact;
    4: in contact and the object off the table; 5: that, and raised more than ``rise`` above its start.
    """
    s = torch.zeros_like(wrist_obj_dist, dtype=torch.long)
    s = torch.where(wrist_obj_dist <= far, 1, s)
    s = torch.where(wrist_obj_dist <= near, 2, s)
    contact = hand_contact.bool()
    lifted = contact & ~obj_table_contact.bool()
    s = torch.where(contact, 3, s)
    s = torch.where(lifted, 4, s)
    s = torch.where(lifted & (obj_rise > rise), 5, s)
    return s.to(wrist_obj_dist.dtype) / (n_states - 1)


# --- total (the style reward r_S: rl.style) ----------------------------------------------------
def r_T(r_x_: torch.Tensor, r_theta_: torch.Tensor, r_c_: torch.Tensor, r_xi_: torch.Tensor,
        r_reg_: torch.Tensor) -> torch.Tensor:
    """r_T = r_x + r_theta + r_c + r_xi + r_reg."""
    return r_x_ + r_theta_ + r_c_ + r_xi_ + r_reg_


def r_HO(r_T_: torch.Tensor, r_S_: torch.Tensor, w_T: float, w_S: float) -> torch.Tensor:
    """r_HO = w_T r_T + w_S r_S."""
    return w_T * r_T_ + w_S * r_S_


# --- hand-object feature vector phi_ho (Sec. 4.2) -------------------------------------------
def point_box_distance(p: torch.Tensor, box_pos: torch.Tensor, box_quat: torch.Tensor,
                       half_extents: torch.Tensor) -> torch.Tensor:
    """Euclidean distance (N,) from points (N, 3) to oriented boxes (0 inside): x_tab for the table."""
    local = quat_rotate_inverse(box_quat, p - box_pos)
    return torch.linalg.norm(torch.clamp(local.abs() - half_extents, min=0.0), dim=-1)


def object_pose_features(obj_pos, obj_quat, obj_lin_vel, obj_ang_vel, root_pos, root_quat) -> torch.Tensor:
    """(T_o, T_o_dot) in the root heading frame: position (3), rotation 6D (6), linear and angular
    velocity (3 + 3), (N, 15)."""
    h = heading_quat(root_quat)
    return torch.cat([quat_rotate_inverse(h, obj_pos - root_pos), quat_to_6d(quat_mul(quat_conj(h), obj_quat)),
                      quat_rotate_inverse(h, obj_lin_vel), quat_rotate_inverse(h, obj_ang_vel)], dim=-1)


def phi_ho(T_o: torch.Tensor, g_x_: torch.Tensor, g_theta_: torch.Tensor, g_c_: torch.Tensor,
           g_xi_: torch.Tensor, f: torch.Tensor, x_tab: torch.Tensor, eta_: torch.Tensor) -> torch.Tensor:
    """phi_ho = (T_o, T_o_dot, g_x, g_theta, g_c, g_xi, f_h, x_tab, eta) flattened to (N, D).

    ``T_o`` from ``object_pose_features``; ``f`` the net contact forces on the hand bodies, the
    object and the table (N, K) or (N, K, 3); ``x_tab`` (N,), ``eta_`` (N,).
    """
    n = T_o.shape[0]
    parts = [T_o, g_x_, g_theta_, g_c_, g_xi_, f, x_tab.reshape(n, 1), eta_.reshape(n, 1)]
    return torch.cat([t.reshape(n, -1) for t in parts], dim=-1)
