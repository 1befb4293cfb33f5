"""Shared rsl-rl ``VecEnv`` machinery of the skill-prior environments.

The interface the ASE algorithm (``rl.ase``) expects: ``get_observations()`` -> TensorDict with a
``policy`` group; ``step(a)`` -> (obs, reward, dones, extras) with auto-reset, where
``extras["ase"]["disc_obs"]`` holds the transition pair (phi^D(s), phi^D(s')) computed *before*
the reset, ``extras["ase"]["enc_cond"]`` the encoder's condition (body prior: the targets),
``extras["time_outs"]`` and ``extras["log"]``; ``sample_demo_pairs(n)`` reference pairs,
``disc_obs_dim`` and ``enc_cond_dim``. ``reward`` is the *task* reward only; ASE adds the style
and encoder rewards.

Step order (``TaskEnv.step``, the skeleton ``HOIEnv`` shares; all worlds at once, no host
synchronisation on CUDA):
1. scene step with the policy's action mapped onto the scene's DoF (``_scene_actions``);
2. features of s' from (s', s) -> disc pair, task reward, terminations (fall, NaN guard), time-outs
   (``prev_*`` hold the body poses of s, the predecessor of s');
3. reference-state initialisation of the done worlds: a reference frame f is drawn for *every*
   world and the scene resets the masked ones (inputs are full-width, the scene picks the rows);
   the reset worlds' predecessor is the reference frame f-1, so their first velocities are the
   reference's;
4. observation features of the (possibly reset) states.
Buffers are allocated once; per step only torch temporaries are created.
"""
from __future__ import annotations

from typing import Optional

import math

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from ..terms import EpisodeSums, ObsGroup, RewardTable, TerminationTable, log_keys, termination_names
from .motion_lib import MotionLib


def check_device(device: str) -> str:
    """The configured ``run.device``; fails clearly when CUDA is asked for and absent."""
    if str(device).startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(f"run.device={device} but CUDA is not available here (torch {torch.__version__}); "
                           "use --set run.device=cpu or the smoke profile")
    return str(device)


class TaskEnv(VecEnv):
    """The one step skeleton of every task env (the priors' ``PriorEnv`` and ``HOIEnv``):

    1. ``scene.step(self._scene_actions(a))``;
    2. ``reward, terminated, extras, log = self._after_physics(s')`` (reward, task terminations and
       the (s, s') pairs, computed before any reset);
    3. the NaN guard's worlds terminate too; ``episode_length_buf`` += 1; time-outs; dones;
       ``extras["time_outs"]``, ``extras["log"]`` (+ ``terminated_log_key()``);
    4. ``self._reset_worlds(dones)`` (always on CUDA: no host synchronisation);
    5. ``self._observe_state(s)`` on the (possibly reset) states: observation buffers and the
       predecessor poses for the next step.
    Subclasses set ``scene``, ``num_envs``, ``device``, ``max_episode_length``,
    ``episode_length_buf``, and the class attributes ``ENV_NAME``, ``TERMS_ENV``, ``LOG_PREFIX``,
    ``EXTRA_LOG_KEYS``."""

    ENV_NAME = ""            # the env's name (``cfg["env"]``)
    TERMS_ENV = ""           # its term tables' env (``tasks.terms``)
    LOG_PREFIX = ""          # of its reward/termination log keys
    EXTRA_LOG_KEYS: tuple = ()   # the env's own log keys (``_after_physics``)
    episode_sums = None      # tasks.terms.EpisodeSums of the reward table (``<LOG_PREFIX>episode/<term>``)

    @classmethod
    def terminated_log_key(cls) -> str:
        """The log key of the share of worlds terminated this step."""
        return f"{cls.LOG_PREFIX}terminated"

    @classmethod
    def log_keys(cls, names) -> tuple:
        """The exact ``extras["log"]`` keys with reward terms ``names``: raw, weighted, the terminations,
        the env's own (``EXTRA_LOG_KEYS``), the episode sums and ``terminated_log_key()``."""
        raw, weighted, episode = log_keys(cls.LOG_PREFIX, names)
        ends = tuple(f"{cls.LOG_PREFIX}{n}" for n in termination_names(cls.TERMS_ENV))
        return raw + weighted + ends + tuple(cls.EXTRA_LOG_KEYS) + episode + (cls.terminated_log_key(),)

    def _scene_actions(self, a: torch.Tensor) -> torch.Tensor:
        return a

    def _after_physics(self, s: dict):
        raise NotImplementedError

    def _reset_worlds(self, mask: torch.Tensor) -> None:
        raise NotImplementedError

    def _observe_state(self, s: dict) -> None:
        raise NotImplementedError

    def step(self, actions: torch.Tensor):
        a = actions.to(self.device, torch.float32)
        self.scene.step(self._scene_actions(a))
        s = self.scene.state()
        reward, terminated, extras, log = self._after_physics(s)
        terminated = terminated | s["reset_by_guard"]
        self.episode_length_buf += 1
        time_out = self.episode_length_buf >= self.max_episode_length
        dones = terminated | time_out
        extras["time_outs"] = time_out & ~terminated
        if self.episode_sums is not None:
            log.update(self.episode_sums.end(dones, self.LOG_PREFIX))
        log[self.terminated_log_key()] = terminated.float().mean()
        extras["log"] = log
        if self.device.type == "cuda" or bool(dones.any()):
            self._reset_worlds(dones)
        self._observe_state(self.scene.state())
        return self.get_observations(), reward, dones.float(), extras


class PriorEnv(TaskEnv):
    """Subclasses define ``feature_pieces(pos, quat, prev_pos, prev_quat) -> ({piece: phi_*}, phi_D)``,
    ``_scene_actions(a)``, ``_task_inputs(pos, quat, prev_pos, prev_quat) -> {input: value}`` (the reward and
    termination terms' inputs beyond the body poses and dt), ``OBS_PIECES`` (the policy group's pieces: the
    feature pieces and ``_observe_pieces``'), and optionally ``_observe_pieces(pos, quat) -> {piece: ...}``,
    ``_on_reset(mask, frames)``, ``enc_cond()``, ``_extra_log(pos, inputs) -> log``.

    Task reward and terminations: the term table of ``TERMS_ENV`` (``tasks.terms``; the reward blocks at
    ``REWARD_SECTION``.terms of the config), logged under ``LOG_PREFIX``."""

    enc_cond_dim = 0
    REWARD_SECTION = ""
    OBS_PIECES: tuple = ()

    def __init__(self, cfg, scene, motion: MotionLib, num_actions: int):
        self.cfg_full, self.scene, self.motion = cfg, scene, motion
        self.reward_table = RewardTable(self.TERMS_ENV, getattr(cfg, self.REWARD_SECTION).terms,
                                        f"{self.REWARD_SECTION}.terms")
        self.termination_table = TerminationTable(self.TERMS_ENV)
        self.obs_group = ObsGroup("policy", tuple(self.OBS_PIECES))
        self.episode_sums = EpisodeSums(self.reward_table.names, scene.W, scene.device)
        self.LOG_KEYS = self.log_keys(self.reward_table.names)
        self.num_envs = scene.W
        self.num_actions = int(num_actions)
        self.device = scene.device
        self.dt = 1.0 / cfg.sim.policy_hz
        self.max_episode_length = int(math.ceil(cfg.prior_env.episode_seconds * cfg.sim.policy_hz))
        self.cfg = {"env": self.ENV_NAME, "num_envs": self.num_envs, "num_actions": self.num_actions,
                    "max_episode_length": self.max_episode_length}
        W, dev = self.num_envs, self.device
        B = len(scene.body_names)
        self.episode_length_buf = torch.zeros(W, dtype=torch.long, device=dev)
        self.prev_pos = torch.zeros(W, B, 3, device=dev)
        self.prev_quat = torch.zeros(W, B, 4, device=dev)
        self.prev_quat[..., 3] = 1.0
        self.ref_frame = torch.zeros(W, dtype=torch.long, device=dev)
        self._all = torch.ones(W, dtype=torch.bool, device=dev)
        self._zero = torch.zeros(W, device=dev)
        self._false = torch.zeros(W, dtype=torch.bool, device=dev)
        park = torch.tensor(list(cfg.prior_env.park_position), dtype=torch.float32, device=dev)
        top = cfg.sim.table_height
        self._park_table = torch.cat([park + torch.tensor([0.0, 0.0, top], device=dev),
                                      torch.tensor([0.0, 0.0, 0.0, 1.0], device=dev)])
        self._park_object = torch.cat([park + torch.tensor([0.0, 0.0, top + 0.3], device=dev),
                                       torch.tensor([0.0, 0.0, 0.0, 1.0], device=dev)])
        # the priors have no object: table and object out of the way, the object pinned there
        scene.reset(None, object_pose=self._park_object, table_pose=self._park_table)
        scene.set_object_pinned(True)
        self._reset_worlds(self._all)
        s = scene.state()
        pieces, phi_D = self.feature_pieces(s["body_pos"], s["body_quat"], self.prev_pos, self.prev_quat)
        self.disc_feat_dim = phi_D.shape[-1]
        self.disc_obs_dim = 2 * self.disc_feat_dim
        self.disc_cur = phi_D.clone()
        self.obs_buf = self._observe(pieces, s["body_pos"], s["body_quat"]).clone()
        self.prev_pos.copy_(s["body_pos"])
        self.prev_quat.copy_(s["body_quat"])

    # ---- public API for evaluation (eval/priors.py): no writes to env internals ------------
    @property
    def park_table_pose(self) -> torch.Tensor:
        """(7,) pose the prior scenes park the table at (the prior tasks have no table)."""
        return self._park_table

    def reset_worlds(self, mask: Optional[torch.Tensor] = None) -> None:
        """Start fresh episodes (reference-state initialisation) in the masked worlds (None = all)."""
        self._reset_worlds(self._all if mask is None else mask.to(self.device).bool())

    # ---- reference-state initialisation ---------------------------------------------------
    def _reset_worlds(self, mask: torch.Tensor) -> None:
        frames = self.motion.sample_frames(self.num_envs)
        st = self._reset_state(frames)
        self.scene.reset(mask, object_pose=self._park_object, **st)
        m = mask.view(-1, 1, 1)
        pp, pq = self.motion.bodies(frames - 1)
        self.prev_pos.copy_(torch.where(m, pp, self.prev_pos))
        self.prev_quat.copy_(torch.where(m, pq, self.prev_quat))
        self.ref_frame.copy_(torch.where(mask, frames, self.ref_frame))
        self.episode_length_buf.masked_fill_(mask, 0)
        self._on_reset(mask, frames)

    def _reset_state(self, frames: torch.Tensor) -> dict:
        return self.motion.state(frames)

    def _on_reset(self, mask: torch.Tensor, frames: torch.Tensor) -> None:
        pass

    def enc_cond(self):
        return None

    # ---- features, observation, task (the term tables) -----------------------------------------
    def features(self, pos, quat, prev_pos, prev_quat):
        """(phi (N, D): the feature pieces concatenated, phi^D (N, D_D))."""
        pieces, phi_D = self.feature_pieces(pos, quat, prev_pos, prev_quat)
        parts = list(pieces.values())
        return (parts[0] if len(parts) == 1 else torch.cat(parts, -1)), phi_D

    def _observe_pieces(self, pos, quat) -> dict:
        return {}

    def _observe(self, pieces: dict, pos, quat):
        return self.obs_group.assemble({**pieces, **self._observe_pieces(pos, quat)})

    def obs_layout(self) -> dict:
        """{piece: slice} of the policy observation."""
        return self.obs_group.layout()

    def _task_inputs(self, pos, quat, prev_pos, prev_quat) -> dict:
        return {}

    def _extra_log(self, pos, inputs) -> dict:
        return {}

    def _task(self, pos, quat, prev_pos, prev_quat):
        inputs = {"body_pos": pos, "body_quat": quat, "prev_body_pos": prev_pos, "prev_body_quat": prev_quat,
                  "dt": self.dt, **self._task_inputs(pos, quat, prev_pos, prev_quat)}
        reward, raw, weighted = self.reward_table.compute(inputs, self._zero)
        terminated, ends = self.termination_table.compute(inputs, self._false)
        self.episode_sums.add(weighted)
        log = self.reward_table.log(self.LOG_PREFIX, raw, weighted)
        log.update(self.termination_table.log(self.LOG_PREFIX, ends))
        log.update(self._extra_log(pos, inputs))
        return reward, terminated, log

    # ---- VecEnv ------------------------------------------------------------------------
    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": self.obs_buf}, batch_size=[self.num_envs], device=self.device)

    def sample_demo_pairs(self, n: int) -> torch.Tensor:
        """``n`` reference transition pairs (phi^D(f), phi^D(f+1)), (n, disc_obs_dim)."""
        f = self.motion.sample_frames(n)
        pos = [self.motion.bodies(f + k) for k in (-1, 0, 1)]
        _, d0 = self.features(pos[1][0], pos[1][1], pos[0][0], pos[0][1])
        _, d1 = self.features(pos[2][0], pos[2][1], pos[1][0], pos[1][1])
        return torch.cat([d0, d1], -1)

    # ---- the step skeleton's hooks (``TaskEnv.step``) -----------------------------------------
    @classmethod
    def terminated_log_key(cls) -> str:
        return f"/{cls.ENV_NAME}/terminated"


    def _after_physics(self, s: dict):
        pos, quat = s["body_pos"], s["body_quat"]
        self.ref_frame.copy_(self.motion.offset(self.ref_frame, 1))
        _, phi_D = self.features(pos, quat, self.prev_pos, self.prev_quat)
        reward, terminated, log = self._task(pos, quat, self.prev_pos, self.prev_quat)
        cond = self.enc_cond()
        extras = {"ase": {"disc_obs": torch.cat([self.disc_cur, phi_D], -1)}}
        if cond is not None:
            extras["ase"]["enc_cond"] = cond.clone()
        return reward, terminated, extras, log

    def _observe_state(self, s: dict) -> None:
        # prev_* still hold s (reset worlds: the reference frame f-1, their predecessor)
        pieces, self.disc_cur = self.feature_pieces(s["body_pos"], s["body_quat"], self.prev_pos, self.prev_quat)
        self.obs_buf = self._observe(pieces, s["body_pos"], s["body_quat"])
        self.prev_pos.copy_(s["body_pos"])
        self.prev_quat.copy_(s["body_quat"])
