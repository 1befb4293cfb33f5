"""The goal-conditioned body-prior environment (paper Sec. 4.1, supp. "Body-Prior Reward Function").

Scene: the full humanoid (no object: table and object parked, ``prior_env.park_position``).
Action: the body DoF (every DoF outside the right hand). The hand DoF are held at the pose the
episode started from (their PD target is that pose; the paper leaves the hand of the body prior
unspecified). Observation: (phi_b(s), t_b, t_h) with the targets as root-relative offsets in the
heading frame; the encoder is conditioned on the same targets (``extras["ase"]["enc_cond"]``).

Targets (``prior_env.target_source``, world frame for the reward):
* ``random`` (default; supp. "randomly sampled" targets, docs/decisions.md "Priors"): per world, a
  root target at a distance ~ U(target_root_min_m, target_root_max_m) from the current root in a
  uniformly random horizontal direction, at the episode's standing root height (the reference
  frame it started from), and a wrist target uniform in the ball of radius
  ``target_wrist_reach_m`` around where the ``target_wrist_center_body`` (the right shoulder)
  would be if the root stood at its target (its root-relative rest offset at the episode's first
  frame, in the current heading frame). Targets are resampled after a random interval
  ~ U(target_resample_min_s, target_resample_max_s) and at every reset. This covers what the
  hand-object policy asks of the frozen prior: root targets 1-2 m away during the approach, near
  ones while grasping, wrist targets anywhere within reach.
* ``reference``: every world follows its reference segment from the frame it was initialised on
  (one frame per policy step); its targets are the reference root and right-wrist positions
  ``prior_env.target_lookahead_s`` ahead (clamped at the segment's end).

Task reward: the term table of ``tasks.body_prior`` (``tasks.terms``), r_xi^b(t_b^i, t_b, t_h^i, t_h) +
r_reg^b(v_wrist) with their blocks of ``body_prior_reward.terms``, against the targets the policy
observed when it acted; v_wrist = the wrist's displacement over the policy step / dt. Termination
(``body_prior.fell``): the root (pelvis) below ``prior_env.fall_height_m``, the NaN guard; time-out after
``prior_env.episode_seconds``. Observation pieces (``OBS_PIECES``): phi_b, (phi_h,) targets.

``FullbodyPriorEnv`` (no-decoupling ablation, Tab. 3 row 1): the same task with one policy over
body *and* hand DoF; observation (phi_b, phi_h, targets), discriminator (phi_b^D, phi_h^D).
"""
from __future__ import annotations

import torch

from .. import body_prior
from ..rotations import heading_quat, quat_rotate, quat_rotate_inverse
from .base import PriorEnv
from .observations import BodySpec, HandSpec, body_features, goals_local, hand_features


TARGET_SOURCES = ("random", "reference")


class BodyPriorEnv(PriorEnv):
    enc_cond_dim = 6
    include_hand = False
    TERMS_ENV = body_prior.ENV
    REWARD_SECTION = "body_prior_reward"
    LOG_PREFIX = "/body/"
    ENV_NAME = "body_prior"
    OBS_PIECES = ("phi_b", "targets")      # targets: (t_b, t_h) root-relative, heading frame (goals_local)
    EXTRA_LOG_KEYS = ("/body/root_target_dist", "/body/wrist_target_dist")

    def __init__(self, cfg, scene, motion, parent_of):
        if scene.hand_only:
            raise ValueError(f"{type(self).__name__} needs the full humanoid scene (hand_only=False)")
        pe, dev = cfg.prior_env, scene.device
        self.bspec = BodySpec.build(scene.body_names, scene.hand_body_names, parent_of, pe.root_body,
                                    cfg.sim.hand_root_body, list(pe.body_key_bodies), dev)
        self.hspec = HandSpec.build(scene.body_names, scene.hand_body_names, parent_of, cfg.sim.hand_root_body,
                                    list(pe.hand_tip_bodies), dev) if self.include_hand else None
        if motion.body_names != scene.body_names:
            raise ValueError("motion library bodies differ from the scene's (build both from one humanoid)")
        self.rw = cfg.body_prior_reward
        self.fall_height = float(pe.fall_height_m)
        self.lookahead = max(1, int(round(pe.target_lookahead_s * cfg.sim.policy_hz)))
        if pe.target_source not in TARGET_SOURCES:
            raise ValueError(f"prior_env.target_source='{pe.target_source}' (configs/base.yaml): "
                             f"use one of {', '.join(TARGET_SOURCES)}")
        self.target_source = pe.target_source
        if not (0 <= pe.target_root_min_m <= pe.target_root_max_m and pe.target_wrist_reach_m >= 0
                and 0 < pe.target_resample_min_s <= pe.target_resample_max_s):
            raise ValueError("prior_env.target_*: need 0 <= target_root_min_m <= target_root_max_m, "
                             "target_wrist_reach_m >= 0, 0 < target_resample_min_s <= target_resample_max_s "
                             "(configs/base.yaml)")
        if pe.target_wrist_center_body not in scene.body_names:
            raise ValueError(f"prior_env.target_wrist_center_body='{pe.target_wrist_center_body}' is not a body "
                             f"of the humanoid ({scene.body_names[:6]}...); fix configs/base.yaml")
        self.shoulder = scene.body_names.index(pe.target_wrist_center_body)
        hz = cfg.sim.policy_hz
        self.resample_steps = (max(1, int(round(pe.target_resample_min_s * hz))),
                               max(1, int(round(pe.target_resample_max_s * hz))))
        self.root_dist = (float(pe.target_root_min_m), float(pe.target_root_max_m))
        self.reach = float(pe.target_wrist_reach_m)
        self.target_gen = torch.Generator(device=dev).manual_seed(int(cfg.run.seed) + 7919)
        self.act_idx = torch.arange(scene.num_actions, device=dev) if self.include_hand else \
            (~scene.is_hand).nonzero().squeeze(-1)
        W = scene.W
        self.hold_q = torch.zeros(W, scene.num_actions, device=dev)
        self.target_root = torch.zeros(W, 3, device=dev)
        self.target_wrist = torch.zeros(W, 3, device=dev)
        self.goal_buf = torch.zeros(W, 6, device=dev)
        self.target_timer = torch.zeros(W, dtype=torch.long, device=dev)   # steps until the next resample
        self.stand_height = torch.zeros(W, device=dev)                      # root height of the start frame
        self.shoulder_offset = torch.zeros(W, 3, device=dev)                 # start frame, root heading frame
        self._full_a = torch.zeros(W, scene.num_actions, device=dev)
        super().__init__(cfg, scene, motion, self.act_idx.numel())

    def feature_pieces(self, pos, quat, prev_pos, prev_quat):
        phi, phi_D = body_features(pos, quat, prev_pos, prev_quat, self.bspec, self.dt)
        if self.hspec is None:
            return {"phi_b": phi}, phi_D
        h, h_D = hand_features(pos, quat, prev_pos, prev_quat, self.hspec, self.dt)
        return {"phi_b": phi, "phi_h": h}, torch.cat([phi_D, h_D], -1)

    def _on_reset(self, mask, frames):
        self.hold_q.copy_(torch.where(mask[:, None], self.motion.joint_q[frames], self.hold_q))
        pos, quat = self.motion.bodies(frames)
        b = self.bspec.root
        off = quat_rotate_inverse(heading_quat(quat[:, b]), pos[:, self.shoulder] - pos[:, b])
        self.shoulder_offset.copy_(torch.where(mask[:, None], off, self.shoulder_offset))
        self.stand_height.copy_(torch.where(mask, pos[:, b, 2], self.stand_height))
        self.target_timer.masked_fill_(mask, 0)

    def _uniform(self, *shape) -> torch.Tensor:
        return torch.rand(*shape, generator=self.target_gen, device=self.device)

    def sample_targets(self, mask: torch.Tensor, root_pos: torch.Tensor, root_quat: torch.Tensor) -> None:
        """Draw new random targets for the worlds in ``mask`` (see the module docstring) and their
        next resampling interval. Draws for every world (fixed random-stream use per step), keeps the masked."""
        W = self.num_envs
        lo, hi = self.root_dist
        d = lo + (hi - lo) * self._uniform(W)
        ang = 2 * torch.pi * self._uniform(W)
        root_t = torch.stack([root_pos[:, 0] + d * torch.cos(ang), root_pos[:, 1] + d * torch.sin(ang),
                              self.stand_height], -1)
        u = torch.nn.functional.normalize(torch.randn(W, 3, generator=self.target_gen, device=self.device), dim=-1)
        ball = u * (self.reach * self._uniform(W, 1).pow(1.0 / 3.0))
        centre = root_t + quat_rotate(heading_quat(root_quat), self.shoulder_offset)
        wrist_t = centre + ball
        m = mask[:, None]
        self.target_root.copy_(torch.where(m, root_t, self.target_root))
        self.target_wrist.copy_(torch.where(m, wrist_t, self.target_wrist))
        a, b = self.resample_steps
        steps = torch.randint(a, b + 1, (W,), generator=self.target_gen, device=self.device)
        self.target_timer.copy_(torch.where(mask, steps, self.target_timer))

    def _scene_actions(self, a):
        sc = self.scene
        theta = sc.state()["joint_q"]
        # hand DoF: theta_hat = theta + k_s a = hold pose; body DoF: the policy's action
        self._full_a.copy_((self.hold_q - theta) / sc.k_s)
        self._full_a[:, self.act_idx] = a
        return self._full_a

    def _task_inputs(self, pos, quat, prev_pos, prev_quat):
        b, w = self.bspec.root, self.bspec.wrist
        return {"t_b_target": self.target_root, "t_b": pos[:, b], "t_h_target": self.target_wrist, "t_h": pos[:, w],
                "v_wrist": (pos[:, w] - prev_pos[:, w]) / self.dt, "as_printed": self.rw.kernel_as_printed,
                "root_z": pos[:, b, 2], "fall_height": self.fall_height}

    def _extra_log(self, pos, inputs):
        return {"/body/root_target_dist": (self.target_root - inputs["t_b"]).norm(dim=-1).mean(),
                "/body/wrist_target_dist": (self.target_wrist - inputs["t_h"]).norm(dim=-1).mean()}

    def _observe_pieces(self, pos, quat):
        b = self.bspec.root
        if self.target_source == "reference":
            tgt = self.motion.offset(self.ref_frame, self.lookahead)
            tp, _ = self.motion.bodies(tgt)
            self.target_root.copy_(tp[:, b])
            self.target_wrist.copy_(tp[:, self.bspec.wrist])
        else:
            self.sample_targets(self.target_timer <= 0, pos[:, b], quat[:, b])
            self.target_timer.sub_(1)
        self.goal_buf.copy_(goals_local(self.target_root, self.target_wrist, pos[:, b], quat[:, b]))
        return {"targets": self.goal_buf}

    def enc_cond(self):
        return self.goal_buf


BodyPriorEnv.LOG_KEYS = BodyPriorEnv.log_keys(body_prior.TERMS)   # the shipped terms (an instance: its table's)


class FullbodyPriorEnv(BodyPriorEnv):
    include_hand = True
    ENV_NAME = "fullbody_prior"
    OBS_PIECES = ("phi_b", "phi_h", "targets")


FullbodyPriorEnv.LOG_KEYS = FullbodyPriorEnv.log_keys(body_prior.TERMS)
