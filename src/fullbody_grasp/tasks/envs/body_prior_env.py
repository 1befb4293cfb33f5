"""The goal-conditioned body-prior environment (paper Sec. 4.1, supp. "Body-Prior Reward Function").

Scene: the full humanoid (no object: table and object parked, ``prior_env.park_position``).
Action: the body DoF (every DoF outside the right hand). The hand DoF are held at the pose the
episode started from (their PD target is that pose; the paper leaves the hand of the body prior
unspecified). Observation: (phi_b(s), t_b, t_h) with the targets as root-relative offsets in the
heading frame; the encoder is conditioned on the same targets (``extras["ase"]["enc_cond"]``).

Targets: every world follows its reference segment from the frame it was initialised on (one
frame per policy step); its targets are the reference root and right-wrist positions
``prior_env.target_lookahead_s`` ahead (1/15 s, the spacing of the preprocessed target
trajectories; clamped at the segment's end), i.e. root/wrist targets taken along the clips' own
trajectories, in the world frame for the reward.

Task reward: r_xi^b(t_b^i, t_b, t_h^i, t_h) + r_reg^b(v_wrist) with ``body_prior_reward``'s
constants, against the targets the policy observed when it acted; v_wrist = the wrist's
displacement over the policy step / dt. Termination: the root (pelvis) below
``prior_env.fall_height_m`` (a fall), the NaN guard; time-out after ``prior_env.episode_seconds``.

``FullbodyPriorEnv`` (no-decoupling ablation, Tab. 3 row 1): the same task with one policy over
body *and* hand DoF; observation (phi_b, phi_h, targets), discriminator (phi_b^D, phi_h^D).
"""
from __future__ import annotations

import torch

from ..body_prior import r_reg_b, r_xi_b
from .base import PriorEnv
from .observations import BodySpec, HandSpec, body_features, goals_local, hand_features


class BodyPriorEnv(PriorEnv):
    enc_cond_dim = 6
    include_hand = False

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
        self.act_idx = torch.arange(scene.num_actions, device=dev) if self.include_hand else \
            (~scene.is_hand).nonzero().squeeze(-1)
        W = scene.W
        self.hold_q = torch.zeros(W, scene.num_actions, device=dev)
        self.target_root = torch.zeros(W, 3, device=dev)
        self.target_wrist = torch.zeros(W, 3, device=dev)
        self.goal_buf = torch.zeros(W, 6, device=dev)
        self._full_a = torch.zeros(W, scene.num_actions, device=dev)
        super().__init__(cfg, scene, motion, self.act_idx.numel(),
                         "fullbody_prior" if self.include_hand else "body_prior")

    def features(self, pos, quat, prev_pos, prev_quat):
        phi, phi_D = body_features(pos, quat, prev_pos, prev_quat, self.bspec, self.dt)
        if self.hspec is None:
            return phi, phi_D
        h, h_D = hand_features(pos, quat, prev_pos, prev_quat, self.hspec, self.dt)
        return torch.cat([phi, h], -1), torch.cat([phi_D, h_D], -1)

    def _on_reset(self, mask, frames):
        self.hold_q.copy_(torch.where(mask[:, None], self.motion.joint_q[frames], self.hold_q))

    def _scene_actions(self, a):
        sc = self.scene
        theta = sc.state()["joint_q"]
        # hand DoF: theta_hat = theta + k_s a = hold pose; body DoF: the policy's action
        self._full_a.copy_((self.hold_q - theta) / sc.k_s)
        self._full_a[:, self.act_idx] = a
        return self._full_a

    def _task(self, pos, quat, prev_pos, prev_quat):
        b, w, rw = self.bspec.root, self.bspec.wrist, self.rw
        r_xi = r_xi_b(self.target_root, pos[:, b], self.target_wrist, pos[:, w],
                      rw.beta_b, rw.beta_h, rw.alpha_b, rw.alpha_h, rw.kernel_as_printed)
        r_reg = r_reg_b((pos[:, w] - prev_pos[:, w]) / self.dt, rw.v_wrist_ref, rw.r_reg_cap)
        fell = pos[:, b, 2] < self.fall_height
        log = {"/body/r_xi": r_xi.mean(), "/body/r_reg": r_reg.mean(),
               "/body/root_target_dist": (self.target_root - pos[:, b]).norm(dim=-1).mean(),
               "/body/wrist_target_dist": (self.target_wrist - pos[:, w]).norm(dim=-1).mean(),
               "/body/fall_rate": fell.float().mean()}
        return r_xi + r_reg, fell, log

    def _observe(self, phi, pos, quat):
        tgt = self.motion.offset(self.ref_frame, self.lookahead)
        tp, _ = self.motion.bodies(tgt)
        self.target_root.copy_(tp[:, self.bspec.root])
        self.target_wrist.copy_(tp[:, self.bspec.wrist])
        b = self.bspec.root
        self.goal_buf.copy_(goals_local(self.target_root, self.target_wrist, pos[:, b], quat[:, b]))
        return torch.cat([phi, self.goal_buf], -1)

    def enc_cond(self):
        return self.goal_buf


class FullbodyPriorEnv(BodyPriorEnv):
    include_hand = True
