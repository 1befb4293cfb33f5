"""The hand-object interaction (HOI) environment (paper Sec. 4.2, supp. "Hand-object State
Features", "Task Reward Function", "Randomization").

``HOIEnv`` is the *base* VecEnv on the ``sim.Scene`` (humanoid + table + one object, N worlds): it
takes low-level actions (the priors' decoded actions, [a_b, a_h] or the full-body prior's a) and
returns the task reward r_T; ``HOIHierarchicalEnv`` (``rl.hierarchical.HierarchicalVecEnv`` plus
the frozen discriminators) turns the high-level action (z_b, z_h, t~_b, t~_h) into those low-level
actions and adds the style reward: r_HO = w_T r_T + w_S r_S, r_S = -log(1 - D_b) - log(1 - D_h)
(one discriminator over (phi_b^D, phi_h^D) without decoupling). ``build_hoi_env`` wires both from
the pipeline's outputs and the frozen priors.

Observation groups (``HierarchicalVecEnv``'s contract):
  policy       (phi_b, phi_h, phi_ho)
  prior_body   phi_b (decoupled) or (phi_b, phi_h) (full-body prior)
  prior_hand   phi_h
  targets_gt   (t_b^i, t_h^i) the current trajectory targets as the body prior reads them
               (``observations.goals_local``: root-relative, heading frame)
  tguid_active 1 where target guidance applies: a guided episode (every other episode of a world,
               variant.target_guidance only) after the grasp (hand-object contact)

phi_ho = (T_o, T_o_dot, g_x, g_theta, g_c, g_xi, f, x_tab, eta) with, in the root heading frame:
T_o / T_o_dot the object pose (position, 6D) and velocity (``hoi.object_pose_features``); g_x
the reference minus current hand joint positions; g_theta the 6D rotation difference of the hand
joints; g_c = (c_bar, c_bar (-) c); g_xi = (t_b^i - t_b, t_h^i - t_h) with t_h the root-relative
wrist (wrist - root, world axes) and t_h^i = wrist target - root target; f the net contact forces
on the J hand bodies, the object and the table (3 each); x_tab the wrist-table box distance; eta
the phase (``hoi.eta``: six states; in stage 1 the pinned object counts as on the table).
The J = 16 hand joints are the wrist and 15 finger bodies (the paper's 16 contact bodies); the
simulator has no fingertip bodies, so the fingertip points of the reference are not used.

Task reward: ``hoi_reward.task_reward_terms`` on the state after the step against the targets the
policy observed; x and x_bar in the object frame (supp.); contacts c_h from the per-hand-body
hand-object forces (> ``contact_force_threshold``); f_tab = the net force on the table (humanoid-
table collisions are off, so it is the object's); targets advance when the wrist is within
``reach_radius`` of the current wrist target (N_success = targets reached).

Episodes (Sec. 4.2 "Training"): a random train clip, a random frame of its approaching phase
(clip frames before the first contact, at the policy rate), the humanoid at that reference frame
(velocities from finite differences), one random hand pose reference of the clip, the object at
that reference's object pose and the table at the clip's table pose. Noise (supp. Randomization,
Sec. 4.2): a uniform +-``reference_noise_m`` shift per axis of the hand pose reference (one shift
for all its joints, object frame), uniform +-``target_noise_m`` per target and axis, the object
shifted in the horizontal plane by +-``object_pos_noise_m`` and turned about the vertical by
+-``object_yaw_noise_rad``, the table shifted with it. Early termination: a fall (root below
``prior_env.fall_height_m``), the object dropped (``hoi.drop_height_m`` below its start, free
object only), the simulator's NaN guard; time-out after ``hoi.episode_seconds``.

All buffers are allocated once and updated with masked torch ops; on CUDA, ``step`` issues no
host synchronisation of its own (``Scene.reset`` selects the masked rows with ``nonzero``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from ...rl.hierarchical import HierarchicalVecEnv
from .. import hoi as H
from ..hoi_reward import HOIRewardInputs, task_reward_terms
from ..rotations import heading_quat, quat_conj, quat_from_axis_angle, quat_mul, quat_rotate, quat_rotate_inverse
from .motion_lib import MotionLib
from .observations import BodySpec, HandSpec, body_features, goals_local, hand_features


# ---------------------------------------------------------------------------------------------
@dataclass
class HOIReferences:
    """Per-clip references on the device, simulator coordinates, policy rate. C clips, K targets
    (padded with the last), R hand pose references (padded with the first), J hand joints."""
    names: list
    motion: MotionLib            # segment c = clip c (the humanoid's reference motion)
    first_contact: torch.Tensor  # (C,) clip-local policy frame of the first hand-object contact
    root_target: torch.Tensor    # (C, K, 3) world
    wrist_target: torch.Tensor   # (C, K, 3) world
    n_targets: torch.Tensor      # (C,)
    ref_x: torch.Tensor          # (C, R, J, 3) hand joint positions, object frame
    ref_q: torch.Tensor          # (C, R, J, 4) hand joint rotations (x, y, z, w), object frame
    ref_c: torch.Tensor          # (C, R, J) target contacts (0/1)
    ref_object_pose: torch.Tensor  # (C, R, 7) world object pose of each reference
    n_refs: torch.Tensor         # (C,)
    table_pose: torch.Tensor     # (C, 7) table top centre, world

    @property
    def num_clips(self) -> int:
        return len(self.names)

    def check(self, J: int) -> None:
        C = self.num_clips
        if len(self.motion.names) != C:
            raise ValueError(f"HOIReferences: {len(self.motion.names)} motion segments for {C} clips "
                             "(every clip needs >= 3 policy frames)")
        if self.ref_x.shape[2] != J:
            raise ValueError(f"HOIReferences: references have {self.ref_x.shape[2]} hand joints, the scene {J}")
        if bool((self.n_targets < 1).any()) or bool((self.n_refs < 1).any()):
            raise ValueError("HOIReferences: every clip needs >= 1 trajectory target and >= 1 hand pose reference")


def _pad(arrs: list, n: int) -> np.ndarray:
    return np.stack([np.concatenate([a, np.repeat(a[-1:], n - len(a), 0)]) if len(a) < n else a for a in arrs])


def references_from_clips(clips, mapping, fk, dof_names: list, hand_joint_names: list, table_top_local,
                          policy_hz: float, device, seed: int = 0) -> HOIReferences:
    """Preprocessed ``data.Clip`` s (capture rate) -> ``HOIReferences`` through the humanoid's
    SMPL-X mapping (``humanoid.mapping.PoseMapping``) and the MJCF forward kinematics (``fk``):
    hand references are the simulator's hand-body poses of the reference frame's full-body pose
    with the refined hand pose, expressed in that reference's object frame."""
    from scipy.spatial.transform import Rotation

    from .motion_lib import sim_segments
    from ...bodymodel.skeleton import JOINT_NAMES

    dev = torch.device(device)
    hinges = fk.hinge_names(dof_names)
    cols = 7 + np.asarray([mapping.joint_names.index(h) for h in hinges], np.int64)
    rows = [fk.body_names.index(n) for n in hand_joint_names]
    from ...data.preprocess_align import R_HAND_JOINTS
    smplx_hand = [JOINT_NAMES[j] for j in R_HAND_JOINTS]
    missing = [n for n in hand_joint_names if n not in smplx_hand]
    if missing:
        raise ValueError(f"hand bodies {missing} have no SMPL-X joint of that name: rebuild the humanoid")
    c_cols = [smplx_hand.index(n) for n in hand_joint_names]
    top = np.asarray(table_top_local, np.float64)
    segs, fc, rt, wt, nt, rx, rq, rc, ro, nr, tab, names = [], [], [], [], [], [], [], [], [], [], [], []
    for c in clips:
        step = int(round(c.fps / policy_hz))
        if step < 1 or abs(c.fps / policy_hz - step) > 1e-6:
            raise ValueError(f"clip {c.name}: {c.fps} Hz is not a multiple of policy_hz={policy_hz}")
        p = c.at_policy_rate(step)
        if p.n_frames < 3 or len(p.target_frames) < 1 or len(p.ref_frames) < 1:
            continue
        segs.append({"name": c.name, "transl": p.transl, "global_orient": p.global_orient, "body_pose": p.body_pose,
                     "right_hand_pose": p.right_hand_pose})
        fc.append(int(p.first_contact))
        rt.append(np.asarray(c.root_target_pos, np.float32))
        wt.append(np.asarray(c.wrist_target_pos, np.float32))
        nt.append(len(c.target_frames))
        f = np.asarray(c.ref_frames, np.int64)
        q = mapping.smplx_to_qpos(c.global_orient[f], c.body_pose[f], c.ref_right_hand_pose, c.transl[f],
                                  quat_order="xyzw")
        t = lambda a: torch.as_tensor(np.asarray(a, np.float32))  # noqa: E731
        P, Q = fk.fk(t(q[:, :3]), t(q[:, 3:7]), t(q[:, cols]))
        P, Q = P[:, rows], Q[:, rows]
        o_t = t(c.ref_object_transl)
        o_q = t(Rotation.from_rotvec(np.asarray(c.ref_object_global_orient, np.float64)).as_quat())
        oq = o_q[:, None].expand(-1, len(rows), 4)
        rx.append(quat_rotate_inverse(oq, P - o_t[:, None]).numpy())
        rq.append(quat_mul(quat_conj(oq), Q).numpy())
        rc.append(np.asarray(c.ref_contact_joints, np.float32)[:, c_cols])
        ro.append(torch.cat([o_t, o_q], -1).numpy())
        nr.append(len(f))
        tq = Rotation.from_rotvec(np.asarray(c.table_global_orient[0], np.float64))
        tab.append(np.concatenate([c.table_transl[0] + tq.apply(top), tq.as_quat()]).astype(np.float32))
        names.append(c.name)
    if not names:
        raise ValueError("no usable HOI clip (each needs >= 3 policy frames, a target and a hand reference)")
    sims = sim_segments(segs, mapping, hinges)
    motion = MotionLib(sims, fk, 1.0 / policy_hz, dev, seed, min_frames=3)
    K, R = max(nt), max(nr)
    f32 = lambda a: torch.as_tensor(np.asarray(a, np.float32), device=dev)  # noqa: E731
    i64 = lambda a: torch.as_tensor(np.asarray(a, np.int64), device=dev)  # noqa: E731
    return HOIReferences(names, motion, i64(fc), f32(_pad(rt, K)), f32(_pad(wt, K)), i64(nt), f32(_pad(rx, R)),
                         f32(_pad(rq, R)), f32(_pad(rc, R)), f32(_pad(ro, R)), i64(nr), f32(np.stack(tab)))


# ---------------------------------------------------------------------------------------------
class HOIEnv(VecEnv):
    """Base HOI env (see module docstring). ``action_cols``: for each low-level action column, the
    scene DoF it drives (body prior's DoF then hand prior's, or the full-body prior's)."""

    def __init__(self, cfg, scene, refs: HOIReferences, parent_of, action_cols: torch.Tensor, *, pinned: bool,
                 decoupled: bool = True, seed: int = 0):
        if scene.hand_only:
            raise ValueError("HOIEnv needs the full humanoid scene (hand_only=False)")
        pe, h, dev = cfg.prior_env, cfg.hoi, scene.device
        self.cfg_full, self.scene, self.refs, self.decoupled = cfg, scene, refs, decoupled
        self.rw = h.reward
        self.num_envs = W = scene.W
        self.device = dev
        self.dt = 1.0 / cfg.sim.policy_hz
        self.max_episode_length = int(math.ceil(h.episode_seconds * cfg.sim.policy_hz))
        self.action_cols = torch.as_tensor(action_cols, device=dev, dtype=torch.long)
        self.num_actions = int(self.action_cols.numel())
        if self.num_actions != scene.num_actions or torch.unique(self.action_cols).numel() != scene.num_actions:
            raise ValueError(f"the priors' DoF ({self.num_actions}) must cover each of the scene's "
                             f"{scene.num_actions} DoF exactly once (prior env.json dof_names vs the humanoid)")
        self.cfg = {"env": "hoi", "num_envs": W, "num_actions": self.num_actions,
                    "max_episode_length": self.max_episode_length, "pinned": pinned}
        names = scene.body_names
        self.bspec = BodySpec.build(names, scene.hand_body_names, parent_of, pe.root_body, cfg.sim.hand_root_body,
                                    list(pe.body_key_bodies), dev)
        self.hspec = HandSpec.build(names, scene.hand_body_names, parent_of, cfg.sim.hand_root_body,
                                    list(pe.hand_tip_bodies), dev)
        self.hand_joint_names = [cfg.sim.hand_root_body] + [names[i] for i in self.hspec.fingers.tolist()]
        self.J = len(self.hand_joint_names)
        self.hand_rows = torch.tensor([names.index(n) for n in self.hand_joint_names], device=dev)
        hb = scene.hand_body_names
        self.hand_cols = torch.tensor([hb.index(n) for n in self.hand_joint_names], device=dev)
        refs.check(self.J)
        self.fall_height = float(pe.fall_height_m)
        self.gen = torch.Generator(device=dev).manual_seed(int(seed))
        self.guidance = bool(cfg.variant.target_guidance)
        self.m_o = torch.full((W,), float(scene.object_mass), device=dev)
        self.table_half = torch.tensor(scene.info.table_half_extents, dtype=torch.float32, device=dev)
        K = refs.root_target.shape[1]
        J, B = self.J, len(names)
        z = lambda *s: torch.zeros(*s, device=dev)  # noqa: E731
        self.episode_length_buf = torch.zeros(W, dtype=torch.long, device=dev)
        self.clip = torch.zeros(W, dtype=torch.long, device=dev)
        self.ref_frame = torch.zeros(W, dtype=torch.long, device=dev)
        self.tgt_idx = torch.zeros(W, dtype=torch.long, device=dev)
        self.n_tgt = torch.ones(W, dtype=torch.long, device=dev)
        self.guided = torch.zeros(W, dtype=torch.bool, device=dev)
        self.x_bar, self.q_bar, self.c_bar = z(W, J, 3), z(W, J, 4), z(W, J)
        self.root_traj, self.wrist_traj = z(W, K, 3), z(W, K, 3)
        self.c_prev = z(W, J)
        self.obj_start_z = z(W)
        self.table_centre = z(W, 3)
        self.table_quat = z(W, 4)
        self.hist = z(W, self.rw.hand_fd_order + 1, 3)
        self.prev_pos, self.prev_quat = z(W, B, 3), z(W, B, 4)
        self.grasped = torch.zeros(W, dtype=torch.bool, device=dev)
        self._full_a = z(W, scene.num_actions)
        self._zero_vel = z(W, 6)
        self._up = torch.tensor([0.0, 0.0, 1.0], device=dev).expand(W, 3)
        self._table_down = (-self._up * self.table_half[2]).contiguous()   # top centre -> box centre
        self._all = torch.ones(W, dtype=torch.bool, device=dev)
        scene.set_object_pinned(bool(pinned))
        self.pinned = bool(pinned)
        self._reset_worlds(self._all)
        s = scene.state()
        self._compute_obs(s)
        self.disc_b_dim, self.disc_h_dim = self.disc_cur_b.shape[-1] * 2, self.disc_cur_h.shape[-1] * 2
        self._advance_prev(s)

    # ---- episodes ----------------------------------------------------------------------
    def _rand(self, *shape):
        return torch.rand(*shape, generator=self.gen, device=self.device)

    def _reset_worlds(self, mask: torch.Tensor) -> None:
        R, W, h = self.refs, self.num_envs, self.cfg_full.hoi
        m = R.motion
        c = torch.randint(0, R.num_clips, (W,), generator=self.gen, device=self.device)
        seg_len = m.seg_len[c]
        n_app = torch.clamp(torch.minimum(R.first_contact[c], seg_len - 1) - 1, min=1)
        local = 1 + (self._rand(W) * n_app).long().clamp(max=n_app - 1)
        local = torch.minimum(local, seg_len - 2)
        g = m.seg_start[c] + local
        r = (self._rand(W) * R.n_refs[c]).long().clamp(max=R.n_refs[c] - 1)
        st = m.state(g)
        # object (reference pose) and table, moved together in the horizontal plane; object yaw
        op = R.ref_object_pose[c, r]
        shift = torch.zeros(W, 3, device=self.device)
        shift[:, :2] = (2 * self._rand(W, 2) - 1) * h.object_pos_noise_m
        yaw = (2 * self._rand(W) - 1) * h.object_yaw_noise_rad
        qy = quat_from_axis_angle(self._up, yaw)
        obj = torch.cat([op[:, :3] + shift, quat_mul(qy, op[:, 3:7])], -1)
        tab = R.table_pose[c].clone()
        tab[:, :3] += shift
        root = {"root_pose": st["root_pose"], "root_vel": st["root_vel"]} if self.scene.root_q is not None else {}
        self.scene.reset(mask, joint_q=st["joint_q"], joint_qd=st["joint_qd"], object_pose=obj, table_pose=tab,
                         object_vel=self._zero_vel, **root)
        m1 = mask.view(-1, 1)
        m2, m3 = mask.view(-1, 1, 1), mask.view(-1, 1, 1)
        nz = lambda n, scale: (2 * self._rand(*n) - 1) * scale  # noqa: E731
        J, K = self.J, R.root_target.shape[1]
        x_bar = R.ref_x[c, r] + nz((W, 1, 3), h.reference_noise_m)
        self.x_bar.copy_(torch.where(m3, x_bar, self.x_bar))
        self.q_bar.copy_(torch.where(m3, R.ref_q[c, r], self.q_bar))
        self.c_bar.copy_(torch.where(m1, R.ref_c[c, r], self.c_bar))
        self.root_traj.copy_(torch.where(m2, R.root_target[c] + nz((W, K, 3), h.target_noise_m), self.root_traj))
        self.wrist_traj.copy_(torch.where(m2, R.wrist_target[c] + nz((W, K, 3), h.target_noise_m), self.wrist_traj))
        self.n_tgt.copy_(torch.where(mask, R.n_targets[c], self.n_tgt))
        self.tgt_idx.masked_fill_(mask, 0)
        self.clip.copy_(torch.where(mask, c, self.clip))
        self.ref_frame.copy_(torch.where(mask, g, self.ref_frame))
        self.obj_start_z.copy_(torch.where(mask, obj[:, 2], self.obj_start_z))
        tq = tab[:, 3:7] / tab[:, 3:7].norm(dim=-1, keepdim=True)
        down = quat_rotate(tq, self._table_down)
        self.table_centre.copy_(torch.where(m1, tab[:, :3] + down, self.table_centre))
        self.table_quat.copy_(torch.where(m1, tq, self.table_quat))
        self.c_prev.masked_fill_(m1, 0.0)
        self.grasped.masked_fill_(mask, False)
        pp, pq = m.bodies(g - 1)
        self.prev_pos.copy_(torch.where(m3, pp, self.prev_pos))
        self.prev_quat.copy_(torch.where(m3, pq, self.prev_quat))
        bp, _ = m.bodies(g)
        th = (bp[:, self.bspec.wrist] - bp[:, self.bspec.root]).unsqueeze(1).expand_as(self.hist)
        self.hist.copy_(torch.where(m3, th, self.hist))
        if self.guidance:
            self.guided.copy_(torch.where(mask, ~self.guided, self.guided))
        self.episode_length_buf.masked_fill_(mask, 0)

    def set_pinned(self, pinned: bool) -> None:
        """Pin (stage 1) or free (stage 2) the object in every world."""
        self.scene.set_object_pinned(bool(pinned))
        self.pinned = bool(pinned)
        self.cfg["pinned"] = self.pinned

    # ---- features ----------------------------------------------------------------------
    def _targets(self):
        i = H.current_targets
        return i(self.root_traj, self.tgt_idx), i(self.wrist_traj, self.tgt_idx)

    def _hand(self, s):
        pos, quat = s["body_pos"][:, self.hand_rows], s["body_quat"][:, self.hand_rows]
        op, oq = s["object_pos"], s["object_quat"]
        oqJ = oq.unsqueeze(1).expand(-1, self.J, 4)
        x_obj = quat_rotate_inverse(oqJ, pos - op.unsqueeze(1))
        q_obj = quat_mul(quat_conj(oqJ), quat)
        f_h = s["contact_hand_object"][:, self.hand_cols].norm(dim=-1)
        return pos, quat, x_obj, q_obj, f_h

    def _phase(self, s, wrist, c):
        on_table = s["contact_object_table"].norm(dim=-1) > self.rw.contact_force_threshold
        if self.pinned:
            on_table = torch.ones_like(on_table)
        d = (wrist - s["object_pos"]).norm(dim=-1)
        rise = s["object_pos"][:, 2] - self.obj_start_z
        return H.eta(d, c.amax(-1), on_table, rise, far=self.rw.eta_far, near=self.rw.eta_near,
                     rise=self.rw.eta_rise, n_states=self.rw.eta_states)

    def _compute_obs(self, s) -> None:
        pos, quat = s["body_pos"], s["body_quat"]
        phi_b, d_b = body_features(pos, quat, self.prev_pos, self.prev_quat, self.bspec, self.dt)
        phi_h, d_h = hand_features(pos, quat, self.prev_pos, self.prev_quat, self.hspec, self.dt)
        self.disc_cur_b = d_b if self.decoupled else torch.cat([d_b, d_h], -1)
        self.disc_cur_h = d_h
        b, w = self.bspec.root, self.bspec.wrist
        rp, rq, wp = pos[:, b], quat[:, b], pos[:, w]
        hq = heading_quat(rq)
        hpos, hquat, _, _, f_h = self._hand(s)
        c = H.contacts(f_h, self.rw.contact_force_threshold)
        op, oq = s["object_pos"], s["object_quat"]
        oqJ = oq.unsqueeze(1).expand(-1, self.J, 4)
        hqJ = hq.unsqueeze(1).expand(-1, self.J, 4)
        x_bar_w = quat_rotate(oqJ, self.x_bar) + op.unsqueeze(1)
        q_bar_w = quat_mul(oqJ, self.q_bar)
        g_x = quat_rotate_inverse(hqJ, H.g_x(x_bar_w, hpos))
        g_th = H.g_theta(quat_mul(quat_conj(hqJ), q_bar_w), quat_mul(quat_conj(hqJ), hquat))
        tb, tw = self._targets()
        g_xi = H.g_xi(quat_rotate_inverse(hq, tb), quat_rotate_inverse(hq, rp),
                      quat_rotate_inverse(hq, tw - tb), quat_rotate_inverse(hq, wp - rp))
        forces = torch.cat([s["contact_body"][:, self.hand_rows], s["contact_object"].unsqueeze(1),
                            s["contact_table"].unsqueeze(1)], 1)
        f = quat_rotate_inverse(hq.unsqueeze(1).expand(-1, forces.shape[1], 4), forces)
        x_tab = H.point_box_distance(wp, self.table_centre, self.table_quat, self.table_half)
        eta_ = self._phase(s, wp, c)
        T_o = H.object_pose_features(op, oq, s["object_lin_vel"], s["object_ang_vel"], rp, rq)
        phi_ho = H.phi_ho(T_o, g_x, g_th, H.g_c(self.c_bar, c), g_xi, f, x_tab, eta_)
        self.obs_policy = torch.cat([phi_b, phi_h, phi_ho], -1)
        self.obs_prior_body = phi_b if self.decoupled else torch.cat([phi_b, phi_h], -1)
        self.obs_prior_hand = phi_h
        self.obs_targets = goals_local(tb, tw, rp, rq)
        self.grasped |= c.amax(-1) > 0
        self.obs_tguid = (self.guided & self.grasped).float().unsqueeze(-1)
        self.eta_buf = eta_

    def _advance_prev(self, s) -> None:
        self.prev_pos.copy_(s["body_pos"])
        self.prev_quat.copy_(s["body_quat"])

    # ---- VecEnv ------------------------------------------------------------------------
    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": self.obs_policy, "prior_body": self.obs_prior_body,
                           "prior_hand": self.obs_prior_hand, "targets_gt": self.obs_targets,
                           "tguid_active": self.obs_tguid}, batch_size=[self.num_envs], device=self.device)

    def reward_terms(self, s) -> dict:
        """Every r_T term of state ``s`` against the current references/targets (per world)."""
        b, w = self.bspec.root, self.bspec.wrist
        pos = s["body_pos"]
        _, _, x_obj, q_obj, f_h = self._hand(s)
        tb, tw = self._targets()
        rp, wp = pos[:, b], pos[:, w]
        t_h = wp - rp
        hist = torch.cat([self.hist[:, 1:], t_h.unsqueeze(1)], 1)
        inp = HOIRewardInputs(x_bar=self.x_bar, x=x_obj, q_bar=self.q_bar, q=q_obj, c_bar=self.c_bar, f_h=f_h,
                              c_prev=self.c_prev, m_o=self.m_o, f_tab=s["contact_table"].norm(dim=-1),
                              t_b_target=tb, t_b=rp, t_h_target=tw - tb, t_h=t_h, n_success=self.tgt_idx.float(),
                              v_o=s["object_lin_vel"], t_h_history=hist)
        terms = task_reward_terms(inp, self.rw, self.dt)
        terms["_hist"], terms["_f_h"] = hist, f_h
        return terms

    def step(self, actions: torch.Tensor):
        a = actions.to(self.device, torch.float32)
        self._full_a[:, self.action_cols] = a
        self.scene.step(self._full_a)
        s = self.scene.state()
        pos = s["body_pos"]
        b, w = self.bspec.root, self.bspec.wrist
        terms = self.reward_terms(s)
        hist, f_h = terms.pop("_hist"), terms.pop("_f_h")
        c = H.contacts(f_h, self.rw.contact_force_threshold)
        reward = terms["r_T"]
        # discriminator pairs (s, s') before any reset
        _, d_b = body_features(pos, s["body_quat"], self.prev_pos, self.prev_quat, self.bspec, self.dt)
        _, d_h = hand_features(pos, s["body_quat"], self.prev_pos, self.prev_quat, self.hspec, self.dt)
        nb = d_b if self.decoupled else torch.cat([d_b, d_h], -1)
        extras = {"hoi": {"disc_body": torch.cat([self.disc_cur_b, nb], -1),
                          "disc_hand": torch.cat([self.disc_cur_h, d_h], -1)}}
        # bookkeeping after the reward: contacts, wrist history, targets
        self.c_prev.copy_(c)
        self.hist.copy_(hist)
        _, tw = self._targets()
        self.tgt_idx.copy_(H.advance_targets(self.tgt_idx, tw, pos[:, w], self.n_tgt, self.rw.reach_radius))
        fell = pos[:, b, 2] < self.fall_height
        dropped = (s["object_pos"][:, 2] < self.obj_start_z - self.cfg_full.hoi.drop_height_m) & (not self.pinned)
        terminated = fell | dropped | s["reset_by_guard"]
        self.episode_length_buf += 1
        time_out = self.episode_length_buf >= self.max_episode_length
        dones = terminated | time_out
        extras["time_outs"] = time_out & ~terminated
        eta_state = self._phase(s, pos[:, w], c) * (self.rw.eta_states - 1)
        n_tc = self.c_bar.sum(-1).clamp_min(1.0)
        log = {f"HOI/{k}": v.mean() for k, v in terms.items()}
        log.update({"HOI/contact_ratio": ((self.c_bar * c).sum(-1) / n_tc).mean(),
                    "HOI/hand_object_contact": (c.amax(-1) > 0).float().mean(),
                    "HOI/eta": eta_state.mean() / (self.rw.eta_states - 1),
                    "HOI/held_raised": (eta_state > self.rw.eta_states - 1.5).float().mean(),
                    "HOI/targets_reached": self.tgt_idx.float().mean(),
                    "HOI/fell": fell.float().mean(), "HOI/dropped": dropped.float().mean(),
                    "HOI/terminated": terminated.float().mean()})
        extras["log"] = log
        if self.device.type == "cuda" or bool(dones.any()):
            self._reset_worlds(dones)
        s = self.scene.state()
        self._compute_obs(s)
        self._advance_prev(s)
        return self.get_observations(), reward, dones.float(), extras


# ---------------------------------------------------------------------------------------------
class HOIHierarchicalEnv(HierarchicalVecEnv):
    """``HierarchicalVecEnv`` over a ``HOIEnv`` whose reward is r_HO = w_T r_T + w_S r_S, with r_S
    from the frozen priors' discriminators on the (s, s') pairs the base env passes in
    ``extras["hoi"]`` (``hand``/``disc_hand`` None for the full-body prior: r_S = its one term).
    Logs ``HOI/r_S``, ``HOI/r_S_body``, ``HOI/r_S_hand`` and ``HOI/r_HO`` besides the r_T terms."""

    def __init__(self, base: "HOIEnv", body, hand, disc_body, disc_hand, w_task: float, w_style: float,
                 eps: float):
        super().__init__(base, body, hand, body_takes_targets=True)
        self.disc_body, self.disc_hand = disc_body, disc_hand
        self.w_task, self.w_style, self.eps = float(w_task), float(w_style), float(eps)

    def step(self, actions):
        obs, r_T, dones, extras = super().step(actions)
        pairs = extras.pop("hoi")
        s_b = self.disc_body.style(pairs["disc_body"], self.eps)
        s_h = self.disc_hand.style(pairs["disc_hand"], self.eps) if self.disc_hand is not None else torch.zeros_like(s_b)
        r_S = s_b + s_h
        reward = H.r_HO(r_T, r_S, self.w_task, self.w_style)
        extras["log"].update({"HOI/r_S": r_S.mean(), "HOI/r_S_body": s_b.mean(), "HOI/r_S_hand": s_h.mean(),
                              "HOI/r_HO": reward.mean()})
        return obs, reward, dones, extras


# ---------------------------------------------------------------------------------------------
def _prior_dir(results: Path, kind: str) -> Path:
    d = Path(results) / "priors" / kind
    if not (d / "env.json").is_file():
        raise FileNotFoundError(f"{d}/env.json missing: train the {kind} prior first "
                                f"(snakemake {d}); the HOI policy drives it frozen")
    return d


def load_frozen_prior(prior_dir: Path, cfg_section, device):
    """(env.json dict, FrozenPrior, FrozenDiscriminator) of a trained prior folder; network sizes
    from its own ``config.yaml`` (the config it was trained with), else ``cfg_section``."""
    import yaml

    from ...rl.hierarchical import FrozenDiscriminator, FrozenPrior
    from ...rl.train import latest_checkpoint

    prior_dir = Path(prior_dir)
    info = json.loads((prior_dir / "env.json").read_text())
    ck = latest_checkpoint(prior_dir)
    if ck is None:
        raise FileNotFoundError(f"{prior_dir}: no model_<it>.pt checkpoint; retrain the {info.get('kind')} prior")
    ppo = cfg_section.ppo
    p = {"actor_hidden": ppo.actor_hidden_dims, "activation": ppo.activation, "obs_normalization": ppo.obs_normalization,
         **{f: getattr(cfg_section, f) for f in ("disc_hidden", "disc_normalize_input", "latent_dim")}}
    cy = prior_dir / "config.yaml"
    if cy.is_file():   # the prior's own trained config wins (a prior trained before the ppo section: flat keys)
        trained = yaml.safe_load(cy.read_text()) or {}
        sec = trained.get(f"{info['kind']}_prior") or trained.get("prior") or {}
        tp = sec.get("ppo") or {}
        flat = {"actor_hidden": tp.get("actor_hidden_dims", sec.get("actor_hidden")),
                "activation": tp.get("activation", sec.get("activation")),
                "obs_normalization": tp.get("obs_normalization", sec.get("obs_normalization")),
                **{k: sec.get(k) for k in ("disc_hidden", "disc_normalize_input", "latent_dim")}}
        p.update({k: v for k, v in flat.items() if v is not None})
    prior = FrozenPrior.from_checkpoint(ck, info["num_obs"], info["latent_dim"], info["num_actions"],
                                        p["actor_hidden"], p["activation"], p["obs_normalization"], map_location="cpu")
    disc = FrozenDiscriminator.from_checkpoint(ck, info["disc_obs_dim"], p["disc_hidden"], info["latent_dim"],
                                               info.get("enc_cond_dim", 0), p["disc_normalize_input"], "cpu")
    return info, prior.to(device), disc.to(device)


def pick_train_object(clips, wanted: str = "") -> str:
    """The object whose train clips the scene holds: ``wanted`` or the one with most clips (ties: name)."""
    counts: dict = {}
    for c in clips:
        counts[c.object_name] = counts.get(c.object_name, 0) + 1
    if not counts:
        raise ValueError("no train clips (rerun the preprocess stage)")
    if wanted:
        if wanted not in counts:
            raise ValueError(f"hoi.train_object='{wanted}' has no train clip; objects: {sorted(counts)}")
        return wanted
    return sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[0][0]


def build_hoi_env(cfg, variant, results_dir, device, num_envs: int, stage: int, *, split: str = "train",
                  object_name: Optional[str] = None, max_clips: Optional[int] = None, seed: Optional[int] = None):
    """The HOI env of ``stage`` (1 or 2) for ``variant`` (a ``VariantConfig`` or a name; its flags
    decide the priors and the object): frozen priors from ``results_dir/priors/{body,hand}`` (or
    ``fullbody`` without decoupling), the humanoid, the object folder and the preprocessed clips of
    ``split`` for one object (``object_name`` or ``cfg.hoi.train_object`` or the most frequent).
    Stage 1 pins the object when ``variant.two_stage`` (else it is free in both stages).
    Returns the ``HierarchicalVecEnv`` (reward r_HO; ``.base`` is the ``HOIEnv``)."""
    from ...data.preprocess_io import load_clips
    from ...humanoid.mapping import PoseMapping
    from ...sim import Scene
    from ...sim.builder import find_mjcf
    from .kinematics import ChainFK

    if isinstance(variant, str):
        from ...config import load_config
        variant = load_config(cfg.profile, variant).variant
    res = Path(results_dir)
    hum, pre, objs = res / "humanoid", res / "preprocessed", res / "objects"
    for d, st in ((hum, "build_humanoid"), (pre, "preprocess"), (objs, "prepare_objects")):
        if not d.is_dir():
            raise FileNotFoundError(f"{d} missing; run the {st} stage first (snakemake {d})")
    dev = torch.device(device)
    if variant.decoupling:
        bi, body, db = load_frozen_prior(_prior_dir(res, "body"), cfg.body_prior, dev)
        hi, hand, dh = load_frozen_prior(_prior_dir(res, "hand"), cfg.hand_prior, dev)
        dof_order = list(bi["dof_names"]) + list(hi["dof_names"])
    else:
        bi, body, db = load_frozen_prior(_prior_dir(res, "fullbody"), cfg.fullbody_prior, dev)
        hand = dh = None
        dof_order = list(bi["dof_names"])
    clips = load_clips(pre, split)
    obj = object_name or pick_train_object(clips, cfg.hoi.train_object)
    clips = [c for c in clips if c.object_name == obj]
    n = cfg.hoi.max_clips if max_clips is None else max_clips
    if n:
        clips = clips[:n]
    if not clips:
        raise ValueError(f"{pre}/{split}.npz has no clip of object '{obj}'")
    obj_dir = objs / obj
    if not (obj_dir / "info.json").is_file():
        raise FileNotFoundError(f"{obj_dir}/info.json missing: run the prepare_objects stage")
    scene = Scene(cfg, hum, obj_dir, num_envs, str(device))
    missing = [d for d in scene.dof_names if d not in dof_order]
    if missing or len(dof_order) != scene.num_actions:
        raise ValueError(f"the priors' dof_names do not match the humanoid's DoF (missing {missing[:4]}); "
                         "retrain the priors on this humanoid")
    cols = torch.tensor([scene.dof_names.index(d) for d in dof_order])
    mjcf = find_mjcf(hum)
    fk = ChainFK(mjcf, scene.dof_names, scene.body_names)
    mapping = PoseMapping.from_summary(hum)
    tj = objs / "table.json"
    top = json.loads(tj.read_text()).get("top_center_local", [0.0, 0.0, 0.0]) if tj.is_file() else [0.0, 0.0, 0.0]
    wrist = cfg.sim.hand_root_body
    hand_names = [wrist] + [nm for nm in scene.hand_body_names if nm != wrist]
    seed = cfg.run.seed if seed is None else seed
    refs = references_from_clips(clips, mapping, fk, scene.dof_names, hand_names, top, cfg.sim.policy_hz, dev, seed)
    pinned = object_pinned(variant, stage)
    c2 = _with_variant(cfg, variant)
    base = HOIEnv(c2, scene, refs, fk.parent_name, cols, pinned=pinned, decoupled=bool(variant.decoupling), seed=seed)
    for what, got, want in (("body prior obs", base.obs_prior_body.shape[-1] + 6, bi["num_obs"]),
                            ("body disc", base.disc_b_dim, bi["disc_obs_dim"])):
        if got != want:
            raise ValueError(f"{what}: the HOI env gives {got} features, the trained prior expects {want}; "
                             "retrain the priors with this humanoid/config")
    r = cfg.hoi.reward
    env = HOIHierarchicalEnv(base, body, hand, db, dh, r.w_task, r.w_style, r.style_eps)
    env.meta = {"object": obj, "clips": refs.names, "pinned": pinned, "decoupled": bool(variant.decoupling),
                "dof_order": dof_order, "latent_b": env.latent_b, "latent_h": env.latent_h,
                "num_obs": int(base.obs_policy.shape[-1]), "num_actions": env.num_actions}
    return env


def object_pinned(variant, stage: int) -> bool:
    """The object is fixed to the table in stage 1 of the two-stage variants only (Sec. 4.2; the
    one-stage variants train with a free object throughout, docs/decisions.md)."""
    if int(stage) not in (1, 2):
        raise ValueError(f"HOI stage must be 1 or 2, got {stage}")
    return bool(variant.two_stage) and int(stage) == 1


def _with_variant(cfg, variant):
    import copy

    c = copy.copy(cfg)
    c.variant = variant
    return c
