"""The hand-prior environment (paper Sec. 4.1): the right hand detached and fixed in space.

Scene: ``Scene(..., hand_only=True)`` (the wrist's subtree welded to the world at its rest pose,
finger self-collision on, ``sim.hand_prior_self_collision``). Action: every actuated finger DoF
(residual on the current finger pose, ``sim.pd``), the wrist's three hinges included. Observation:
phi_h = (theta_h, theta_h_dot, x_h) over the paper's 16 hand joints, the wrist included
(``observations.hand_features``). Discriminator / encoder input: (phi_h^D(s), phi_h^D(s')). Task reward: none (the prior is
trained with the ASE style and encoder rewards only, Eq. 1): its term table (``tasks.terms``, env
``hand_prior``, blocks ``hand_prior_reward.terms``) is empty unless a user adds a term. Episodes start from reference
finger states (joint angles and rates of a random training frame) and end by time-out or when
the simulator's NaN guard had to reset the world.
"""
from __future__ import annotations

from ..terms import reward_terms
from .base import PriorEnv
from .observations import HandSpec, hand_features


ENV = "hand_prior"   # the hand prior's term table (tasks.terms): no term in the paper


class HandPriorEnv(PriorEnv):
    TERMS_ENV = ENV
    REWARD_SECTION = "hand_prior_reward"
    LOG_PREFIX = "/hand/"
    ENV_NAME = "hand_prior"
    OBS_PIECES = ("phi_h",)

    def __init__(self, cfg, scene, motion, parent_of):
        if not scene.hand_only:
            raise ValueError("HandPriorEnv needs Scene(..., hand_only=True): the detached, fixed hand")
        self.spec = HandSpec.build(scene.body_names, scene.hand_body_names, parent_of, cfg.sim.hand_root_body,
                                   list(cfg.prior_env.hand_tip_bodies), scene.device)
        super().__init__(cfg, scene, motion, scene.num_actions)

    def feature_pieces(self, pos, quat, prev_pos, prev_quat):
        phi, phi_D = hand_features(pos, quat, prev_pos, prev_quat, self.spec, self.dt)
        return {"phi_h": phi}, phi_D

    def _reset_state(self, frames):
        st = self.motion.state(frames)
        return {"joint_q": st["joint_q"], "joint_qd": st["joint_qd"]}

    def _scene_actions(self, a):
        return a


HandPriorEnv.LOG_KEYS = HandPriorEnv.log_keys(tuple(reward_terms(ENV)))   # the shipped terms: none
