"""The hand-object interaction (HOI) environment (paper Sec. 4.2, supp. "Hand-object State
Features", "Task Reward Function", "Randomization").

``HOIEnv`` is the *base* VecEnv on the ``sim.Scene`` (humanoid + table + an object, N worlds; with
several train objects each block of worlds holds its own, ``sim.builder.build_model``): it
takes low-level actions (the priors' decoded actions, [a_b, a_h] or the full-body prior's a) and
returns the task reward r_T; ``compose.hierarchical_hoi.HOIHierarchicalEnv`` (``rl.hierarchical.HierarchicalVecEnv``
plus the frozen discriminators, composed above ``tasks`` and ``rl``) turns the high-level action (z_b, z_h, t~_b, t~_h) into those low-level
actions and adds the style reward: r_HO = w_T r_T + w_S r_S, r_S = -log(1 - D_b) - log(1 - D_h)
(one discriminator over (phi_b^D, phi_h^D) without decoupling). ``compose.hierarchical_hoi.build_hoi_env`` wires both from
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
T_o / T_o_dot the object pose (position, 6D) and velocity (``hoi_terms.object_pose_features``); g_x
the reference minus current hand joint positions; g_theta the 6D rotation difference of the hand
joints; g_c = (c_bar, c_bar (-) c); g_xi = (t_b^i - t_b, t_h^i - t_h) with t_h the root-relative
wrist (wrist - root, world axes) and t_h^i = wrist target - root target; f the net contact forces
on the J hand bodies, the object and the table (3 each); x_tab the wrist-table box distance; eta
the phase (``hoi_terms.eta``: six states; in stage 1 the pinned object counts as on the table).
The J = 16 hand joints are the wrist and 15 finger bodies (the paper's 16 contact bodies); the
simulator has no fingertip bodies, so the fingertip points of the reference are not used.

Layout (the seams of mjlab / Isaac Lab manager-based envs, without a manager framework):
``hoi_refs`` (per-clip references, built once), ``hoi_commands.HOICommands`` (per-world clip,
hand pose reference, targets, start poses; public ``resample(mask, clip=None, noise=True)``),
``hoi_observations`` (groups of named pieces, phase), ``hoi_reward_inputs`` + ``tasks.hoi_reward_table`` (r_T's
term table, ``hoi.reward.terms``, and the terminations; ``tasks.terms``), this thin env on ``base.TaskEnv``'s step
skeleton (shared with the priors), and ``compose.hierarchical_hoi.build_hoi_env``.

Task reward: ``hoi_reward_table.task_reward_terms`` on the state after the step against the targets the
policy observed; x and x_bar in the object frame (supp.); contacts c_h from the per-hand-body
hand-object forces (> ``contact_force_threshold``); f_tab = the net force on the table (humanoid-
table collisions are off, so it is the object's); r_x's x_all adds the 5 fingertip points
(``kinematics.fingertip_offsets``); targets follow the TTR schedule (``hoi_commands.advance``:
active after the grasp, reached within ``reach_radius``, dropped after ``eval.ttr_seconds``;
N_success = targets reached).

Episodes (Sec. 4.2 "Training"): a share ``hoi.tpose_start_share`` starts exactly as evaluation does
(``tasks.start_state``: T-pose at rest at the clip's test-time root, clip frame 0); the others: a
random train clip of the world's object, a random frame of its approaching phase (clip frames
before the first contact, at the policy rate), the humanoid at that reference frame (velocities
from finite differences), one random hand pose reference of the clip, the object at that
reference's object pose and the table at the clip's table pose. Noise (supp. Randomization,
Sec. 4.2): +-30 mm on the hand pose reference relative to the object, and one rigid start jitter
per world moving the object, its (noisy) hand pose reference (object frame), the table and the
world-frame targets together, plus +-``target_noise_m`` per target
(``hoi_commands``). Early termination: a fall (root below
``prior_env.fall_height_m``), the object dropped (``hoi.drop_height_m`` below its start, free
object only), the simulator's NaN guard; time-out after ``hoi.episode_seconds``.

All buffers are allocated once and updated with masked torch ops; on CUDA, ``step`` issues no
host synchronisation of its own (``Scene.reset`` selects the masked rows with ``nonzero``).
"""
from __future__ import annotations

import math
from typing import Optional

import torch
from tensordict import TensorDict

from .. import hoi_terms as H
from ..hoi_reward_table import ENV as TERMS_ENV
from ..hoi_reward_table import TERMS, table_of
from ..terms import EpisodeSums, TerminationTable
from .base import TaskEnv
from .hoi_commands import HOICommands
from .hoi_observations import HOIObservations, hand_in_object_frame, phase
from .hoi_refs import HOIReferences, references_from_clips  # noqa: F401  (re-exported)
from .hoi_reward_inputs import reward_terms as _reward_terms
from .kinematics import fingertip_offsets, points_in_frames
from .observations import BodySpec, HandSpec

_OBS_GROUPS = ("policy", "prior_body", "prior_hand", "targets_gt", "tguid_active")


class HOIEnv(TaskEnv):
    """Base HOI env (see module docstring). ``action_cols``: for each low-level action column, the
    scene DoF it drives (body prior's DoF then hand prior's, or the full-body prior's).

    Public API besides the VecEnv's: ``reset(mask, clip=, ref=, noise=, start=, guided=)``,
    ``reward_terms(state)``, ``set_pinned``, ``set_time_limit``, ``cmd`` (``HOICommands``),
    ``LOG_KEYS`` (exactly the keys of ``extras["log"]``)."""

    ENV_NAME = "hoi"
    TERMS_ENV = TERMS_ENV
    LOG_PREFIX = "HOI/"      # the terminated key: HOI/terminated
    EXTRA_LOG_KEYS = ("HOI/r_c", "HOI/r_T", "HOI/contact_ratio", "HOI/hand_object_contact", "HOI/wrist_object_dist",
                      "HOI/eta", "HOI/held_raised", "HOI/targets_reached", "HOI/targets_active", "HOI/tpose_start")

    def __init__(self, cfg, scene, refs: HOIReferences, parent_of, action_cols: torch.Tensor, *, pinned: bool,
                 decoupled: bool = True, seed: int = 0):
        if scene.hand_only:
            raise ValueError("HOIEnv needs the full humanoid scene (hand_only=False)")
        pe, h, dev = cfg.prior_env, cfg.hoi, scene.device
        self.cfg_full, self.scene, self.refs, self.decoupled = cfg, scene, refs, decoupled
        self.rw = h.reward
        self.reward_table = table_of(self.rw)                 # hoi.reward.terms (tasks.terms)
        self.termination_table = TerminationTable(TERMS_ENV)
        self.LOG_KEYS = self.log_keys(self.reward_table.names)
        self.episode_sums = EpisodeSums(self.reward_table.names, scene.W, dev)
        self.num_envs = W = scene.W
        self.device = dev
        self.dt = 1.0 / cfg.sim.policy_hz
        self.max_episode_length = int(math.ceil(h.episode_seconds * cfg.sim.policy_hz))
        self.action_cols = torch.as_tensor(action_cols, device=dev, dtype=torch.long)
        self.num_actions = int(self.action_cols.numel())
        if self.num_actions != scene.num_actions or torch.unique(self.action_cols).numel() != scene.num_actions:
            raise ValueError(f"the priors' DoF ({self.num_actions}) must cover each of the scene's "
                             f"{scene.num_actions} DoF exactly once (prior env.json dof_names vs the humanoid)")
        self.cfg = {"env": self.ENV_NAME, "num_envs": W, "num_actions": self.num_actions,
                    "max_episode_length": self.max_episode_length, "pinned": pinned}
        names = scene.body_names
        self.bspec = BodySpec.build(names, scene.hand_body_names, parent_of, pe.root_body, cfg.sim.hand_root_body,
                                    list(pe.body_key_bodies), dev)
        self.hspec = HandSpec.build(names, scene.hand_body_names, parent_of, cfg.sim.hand_root_body,
                                    list(pe.hand_tip_bodies), dev)
        self.hand_joint_names = [cfg.sim.hand_root_body] + [names[i] for i in self.hspec.fingers.tolist()]
        self.J = J = len(self.hand_joint_names)
        self.hand_rows = torch.tensor([names.index(n) for n in self.hand_joint_names], device=dev)
        hb = scene.hand_body_names
        self.hand_cols = torch.tensor([hb.index(n) for n in self.hand_joint_names], device=dev)
        refs.check(J)
        self.fall_height = float(pe.fall_height_m)
        self.drop_height = float(h.drop_height_m)
        self.gen = torch.Generator(device=dev).manual_seed(int(seed))
        self.guidance = bool(cfg.variant.target_guidance)
        self.m_o = scene.object_mass_w.to(dev)
        self.cmd = HOICommands(refs, h, scene.object_index, scene.info.table_half_extents, self.gen, dev)
        self.tpose_share = float(h.tpose_start_share)
        if not 0.0 <= self.tpose_share <= 1.0:
            raise ValueError(f"hoi.tpose_start_share = {self.tpose_share}: a share in [0, 1] (configs/base.yaml)")
        if self.tpose_share > 0 and not refs.has_tpose_start:
            raise ValueError("hoi.tpose_start_share > 0 needs the references' T-pose starts "
                             "(references_from_clips(start_state=tasks.start_state.tpose_start_state ...)); "
                             "or set hoi.tpose_start_share: 0")
        self.window_steps = int(round(cfg.eval.ttr_seconds * cfg.sim.policy_hz))   # TTR's 0.2 s
        self.tip_rows = torch.tensor([names.index(n) for n in pe.hand_tip_bodies], device=dev) \
            if refs.ref_tips is not None else None
        if refs.ref_tips is not None:
                self.tip_offsets = fingertip_offsets(scene.info.mjcf, list(pe.hand_tip_bodies)).to(dev)
        else:
            self.tip_offsets = None
        self.tpose = torch.zeros(W, dtype=torch.bool, device=dev)   # episodes started in the T-pose
        self.obs = HOIObservations(self.bspec, self.hspec, self.hand_rows, self.hand_cols, decoupled, self.dt, self.rw)
        B = len(names)
        z = lambda *s: torch.zeros(*s, device=dev)  # noqa: E731
        self.episode_length_buf = torch.zeros(W, dtype=torch.long, device=dev)
        self.ref_frame = torch.zeros(W, dtype=torch.long, device=dev)
        self.guided = torch.zeros(W, dtype=torch.bool, device=dev)
        self.grasped = torch.zeros(W, dtype=torch.bool, device=dev)
        self.c_prev = z(W, J)
        self.obj_start_z = z(W)
        self.hist = z(W, int(self.reward_table.params("r_reg").get("order", 1)) + 1, 3)   # r_reg's D^order t_h
        self.prev_pos, self.prev_quat = z(W, B, 3), z(W, B, 4)
        self._full_a = z(W, scene.num_actions)
        self._zero_vel = z(W, 6)
        self._all = torch.ones(W, dtype=torch.bool, device=dev)
        self._false = torch.zeros(W, dtype=torch.bool, device=dev)
        self._groups: dict = {}
        scene.set_object_pinned(bool(pinned))
        self.pinned = bool(pinned)
        self._reset_worlds(self._all)
        self._observe_state(scene.state())
        self.disc_b_dim, self.disc_h_dim = self.disc_cur_b.shape[-1] * 2, self.disc_cur_h.shape[-1] * 2

    # ---- convenience views ----------------------------------------------------------------
    @property
    def obs_policy(self):
        return self._groups["policy"]

    @property
    def obs_prior_body(self):
        return self._groups["prior_body"]

    @property
    def obs_prior_hand(self):
        return self._groups["prior_hand"]

    @property
    def eta_buf(self):
        return self._groups["eta"]

    # ---- episodes ----------------------------------------------------------------------
    def _rand(self, *shape):
        return torch.rand(*shape, generator=self.gen, device=self.device)

    def _approach_frames(self, c: torch.Tensor) -> torch.Tensor:
        """A random frame of each clip's approach (1 .. first contact - 1; it needs a predecessor)."""
        m = self.refs.motion
        seg_len = m.seg_len[c]
        n_app = torch.clamp(torch.minimum(self.refs.first_contact[c], seg_len - 1) - 1, min=1)
        local = 1 + (self._rand(self.num_envs) * n_app).long().clamp(max=n_app - 1)
        return m.seg_start[c] + torch.minimum(local, seg_len - 2)

    def _reset_worlds(self, mask: torch.Tensor, clip=None, ref=None, noise: bool = True, start: Optional[dict] = None,
                      guided: Optional[bool] = None, tpose=None) -> None:
        cmd, m, W = self.cmd, self.refs.motion, self.num_envs
        start = start or {}
        sc = self.scene
        m1, m3 = mask.view(-1, 1), mask.view(-1, 1, 1)
        if "root_pose" in start:            # a given humanoid state, at rest (evaluation)
            cmd.resample(mask, clip=clip, noise=noise, ref=ref, object_pose=start.get("object_pose"),
                         table_pose=start.get("table_pose"), frame0=torch.zeros(W, dtype=torch.long, device=self.device))
            sc.reset(mask, root_pose=start["root_pose"], joint_q=start["joint_q"], object_pose=cmd.object_pose,
                     table_pose=cmd.table_pose, object_vel=self._zero_vel)
            s = sc.state()
            pp, pq = s["body_pos"], s["body_quat"]
            bp = pp
            self.tpose.masked_fill_(mask, True)
        else:
            # a share of the resets starts as evaluation does (tasks.start_state: T-pose, standing at
            # rest at the clip's test-time root, clip frame 0); the rest from a random approach frame
            if tpose is None:
                tp = self._rand(W) < self.tpose_share
            else:
                tp = torch.as_tensor(tpose, device=self.device).bool().expand(W).clone()
            c = cmd.sample_clips() if clip is None else torch.as_tensor(clip, dtype=torch.long, device=self.device)
            g = self._approach_frames(c)
            f0 = torch.where(tp, torch.zeros_like(g), g - m.seg_start[c])
            cmd.resample(mask, clip=c, noise=noise, ref=ref, object_pose=start.get("object_pose"),
                         table_pose=start.get("table_pose"), tpose=tp if bool(tp.any()) else None, frame0=f0)
            st = m.state(g)
            root = {}
            if sc.root_q is not None:
                rp, rv = st["root_pose"], st["root_vel"]
                if bool(tp.any()):
                    rp = torch.where(tp.view(-1, 1), self.refs.start_root_pose[c], rp)
                    rv = torch.where(tp.view(-1, 1), torch.zeros_like(rv), rv)
                root = {"root_pose": rp, "root_vel": rv}
            tp2 = tp.view(-1, 1)
            jq = torch.where(tp2, torch.zeros_like(st["joint_q"]), st["joint_q"])
            jqd = torch.where(tp2, torch.zeros_like(st["joint_qd"]), st["joint_qd"])
            sc.reset(mask, joint_q=jq, joint_qd=jqd, object_pose=cmd.object_pose,
                     table_pose=cmd.table_pose, object_vel=self._zero_vel, **root)
            self.ref_frame.copy_(torch.where(mask, g, self.ref_frame))
            pp, pq = m.bodies(g - 1)
            bp, _ = m.bodies(g)
            if bool(tp.any()):                # at rest: the previous state is the state itself
                s = sc.state()
                tp3 = tp.view(-1, 1, 1)
                pp = torch.where(tp3, s["body_pos"], pp)
                pq = torch.where(tp3, s["body_quat"], pq)
                bp = torch.where(tp3, s["body_pos"], bp)
            self.tpose.copy_(torch.where(mask, tp, self.tpose))
        self.prev_pos.copy_(torch.where(m3, pp, self.prev_pos))
        self.prev_quat.copy_(torch.where(m3, pq, self.prev_quat))
        th = (bp[:, self.bspec.wrist] - bp[:, self.bspec.root]).unsqueeze(1).expand_as(self.hist)
        self.hist.copy_(torch.where(m3, th, self.hist))
        self.obj_start_z.copy_(torch.where(mask, cmd.object_pose[:, 2], self.obj_start_z))
        self.c_prev.masked_fill_(m1, 0.0)
        self.grasped.masked_fill_(mask, False)
        if guided is not None:
            self.guided.masked_fill_(mask, bool(guided) and self.guidance)
        elif self.guidance:
            self.guided.copy_(torch.where(mask, ~self.guided, self.guided))
        self.episode_length_buf.masked_fill_(mask, 0)

    def reset(self, mask: Optional[torch.Tensor] = None, *, clip=None, ref=None, noise: bool = True,
              start: Optional[dict] = None, guided: Optional[bool] = None, tpose=None) -> TensorDict:
        """Start new episodes in the worlds of ``mask`` (None = all) and return the observations.
        ``clip``/``ref`` (W,) force clip and hand pose reference, ``noise`` the randomisation
        (``HOICommands.resample``); ``start`` = {root_pose, joint_q, object_pose, table_pose} (W, ...)
        puts the humanoid at rest there instead of a reference frame (evaluation's T-pose start);
        ``guided`` forces target guidance on/off for these episodes (default: alternate); ``tpose``
        (bool or (W,)) forces the evaluation's T-pose start (True) or an approach frame (False)
        instead of drawing it with ``hoi.tpose_start_share``."""
        mask = self._all if mask is None else torch.as_tensor(mask, device=self.device).bool()
        self._reset_worlds(mask, clip=clip, ref=ref, noise=noise, start=start, guided=guided, tpose=tpose)
        self._observe_state(self.scene.state())
        return self.get_observations()

    def set_pinned(self, pinned: bool) -> None:
        """Pin (stage 1) or free (stage 2) the object in every world."""
        self.scene.set_object_pinned(bool(pinned))
        self.pinned = bool(pinned)
        self.cfg["pinned"] = self.pinned

    def set_time_limit(self, steps: Optional[int]) -> None:
        """Episode time-out in policy steps (None: never; evaluation rolls out whole clips)."""
        self.max_episode_length = 2 ** 62 if steps is None else int(steps)
        self.cfg["max_episode_length"] = self.max_episode_length

    # ---- observations ------------------------------------------------------------------
    def _observe_state(self, s: dict) -> None:
        g = self.obs.compute(s, self.prev_pos, self.prev_quat, self.cmd, self.guided, self.grasped, self.obj_start_z,
                             self.pinned)
        self.disc_cur_b, self.disc_cur_h = g.pop("disc_b"), g.pop("disc_h")
        self.grasped.copy_(g.pop("grasped"))
        self._groups = g
        self.prev_pos.copy_(s["body_pos"])
        self.prev_quat.copy_(s["body_quat"])

    def obs_layout(self, group: str = "policy") -> dict:
        """{piece: slice} of observation group ``group`` (``hoi_observations.observation_groups``)."""
        return self.obs.groups[group].layout()

    def get_observations(self) -> TensorDict:
        return TensorDict({k: self._groups[k] for k in _OBS_GROUPS}, batch_size=[self.num_envs], device=self.device)

    # ---- rewards and terminations ------------------------------------------------------------
    def reward_terms(self, s) -> dict:
        """Every r_T term of state ``s`` against the current references/targets (per world), the
        weighted terms (``weighted/<term>``) and r_T."""
        t = _reward_terms(s, self.cmd, root=self.bspec.root, wrist=self.bspec.wrist, hand_rows=self.hand_rows,
                          hand_cols=self.hand_cols, c_prev=self.c_prev, hist=self.hist, m_o=self.m_o, rw=self.rw,
                          dt=self.dt, tips=self._tips(s), table=self.reward_table)
        t.pop("_hist"), t.pop("_f_h")
        return t

    def hand_state(self, s):
        """(hand positions, rotations (world), the same in the object frame, f_h) of state ``s``."""
        return hand_in_object_frame(s, self.hand_rows, self.hand_cols)

    def _tips(self, s):
        """Simulated fingertip points (W, T, 3), world frame (None without reference tips)."""
        if self.tip_rows is None:
            return None
        return points_in_frames(s["body_pos"][:, self.tip_rows], s["body_quat"][:, self.tip_rows], self.tip_offsets)

    def _scene_actions(self, a: torch.Tensor) -> torch.Tensor:
        self._full_a[:, self.action_cols] = a
        return self._full_a

    def _after_physics(self, s: dict):
        pos = s["body_pos"]
        b, w = self.bspec.root, self.bspec.wrist
        terms = _reward_terms(s, self.cmd, root=b, wrist=w, hand_rows=self.hand_rows, hand_cols=self.hand_cols,
                              c_prev=self.c_prev, hist=self.hist, m_o=self.m_o, rw=self.rw, dt=self.dt,
                              tips=self._tips(s), table=self.reward_table)
        hist, f_h = terms.pop("_hist"), terms.pop("_f_h")
        names = self.reward_table.names
        raw, weighted = {n: terms[n] for n in names}, {n: terms[f"weighted/{n}"] for n in names}
        self.episode_sums.add(weighted)
        c = H.contacts(f_h, self.rw.contact_force_threshold)
        # discriminator pairs (s, s') before any reset
        nb, nh = self.obs.disc_features(pos, s["body_quat"], self.prev_pos, self.prev_quat)
        extras = {"hoi": {"disc_body": torch.cat([self.disc_cur_b, nb], -1),
                          "disc_hand": torch.cat([self.disc_cur_h, nh], -1)}}
        # bookkeeping after the reward: contacts, wrist history, targets
        self.c_prev.copy_(c)
        self.hist.copy_(hist)
        n = self.rw.eta_states - 1
        eta_state = phase(s, pos[:, w], c, self.obj_start_z, self.pinned, self.rw) * n
        self.cmd.advance(pos[:, w], eta_state > H.ETA_CONTACT_STATE - 0.5, self.rw.reach_radius, self.window_steps)
        terminated, ends = self.termination_table.compute(
            {"root_z": pos[:, b, 2], "fall_height": self.fall_height, "object_z": s["object_pos"][:, 2],
             "object_start_z": self.obj_start_z, "drop_height": self.drop_height, "pinned": self.pinned},
            self._false)
        n_tc = self.cmd.c_bar.sum(-1).clamp_min(1.0)
        log = self.reward_table.log(self.LOG_PREFIX, raw, weighted)
        log.update(self.termination_table.log(self.LOG_PREFIX, ends))
        if "r_c" in terms:
            log["HOI/r_c"] = terms["r_c"].mean()
        log["HOI/r_T"] = terms["r_T"].mean()
        log.update({"HOI/contact_ratio": ((self.cmd.c_bar * c).sum(-1) / n_tc).mean(),
                    "HOI/hand_object_contact": (c.amax(-1) > 0).float().mean(),
                    "HOI/wrist_object_dist": (pos[:, w] - s["object_pos"]).norm(dim=-1).mean(),
                    "HOI/eta": eta_state.mean() / n, "HOI/held_raised": (eta_state > n - 0.5).float().mean(),
                    "HOI/targets_reached": self.cmd.n_reached.float().mean(),
                    "HOI/targets_active": self.cmd.tgt_started.float().mean(),
                    "HOI/tpose_start": self.tpose.float().mean()})
        return terms["r_T"], terminated, extras, log


HOIEnv.LOG_KEYS = HOIEnv.log_keys(TERMS)   # the shipped terms (an instance: its table's, ``hoi.reward.terms``)
