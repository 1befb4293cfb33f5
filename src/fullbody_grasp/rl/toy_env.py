"""A tiny pure-torch VecEnv for ASE tests: a point on the plane imitating circular motions.

State: position p in R^2 and the last velocity v. Action: the velocity command (m/s), clipped to
[-max_speed, max_speed], integrated with step ``dt``. Reference motions: uniform circular motion
on the unit circle, clockwise or counter-clockwise, at one of ``speeds`` (rad/s), so the
demonstrations hold several distinct skills for the encoder to separate. Episodes start on the
circle (reference-state initialisation), time out after ``episode_length`` steps and terminate
when the point leaves the annulus ``fail_radius``.

Discriminator features phi^D(s) = (p, v); the pair (phi^D(s), phi^D(s')) of every step goes in
``extras["ase"]["disc_obs"]``, computed before the auto-reset. The task reward is zero.
"""
from __future__ import annotations

import math

import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict


class CircleToyEnv(VecEnv):
    def __init__(self, num_envs: int = 64, episode_length: int = 64, dt: float = 0.1,
                 speeds: tuple = (0.5, 1.0), max_speed: float = 2.0, fail_radius: tuple = (0.3, 2.0),
                 seed: int = 0, device: str = "cpu"):
        self.num_envs, self.num_actions = num_envs, 2
        self.max_episode_length = episode_length
        self.dt, self.max_speed, self.fail_radius = dt, max_speed, fail_radius
        self.speeds = torch.tensor(speeds, dtype=torch.float)
        self.device = device
        self.cfg = {"toy": "circle", "num_envs": num_envs, "episode_length": episode_length}
        self.gen = torch.Generator(device=device).manual_seed(seed)
        self.p = torch.zeros(num_envs, 2, device=device)
        self.v = torch.zeros(num_envs, 2, device=device)
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long, device=device)
        self.disc_obs_dim = 8
        self.enc_cond_dim = 0
        self._reset(torch.arange(num_envs, device=device))

    # --- reference motion -------------------------------------------------------------------
    def _reference_states(self, n: int):
        """Random reference states (p, v) and their successors: p on the unit circle advancing by w dt
        per step, v the step's displacement / dt (what the integrator of ``step`` produces)."""
        theta = torch.rand(n, generator=self.gen, device=self.device) * 2 * math.pi
        sign = torch.randint(0, 2, (n,), generator=self.gen, device=self.device).float() * 2 - 1
        w = sign * self.speeds.to(self.device)[torch.randint(0, len(self.speeds), (n,), generator=self.gen,
                                                             device=self.device)]
        pts = [torch.stack([torch.cos(theta + k * w * self.dt), torch.sin(theta + k * w * self.dt)], -1)
               for k in (-1, 0, 1)]
        return (pts[1], (pts[1] - pts[0]) / self.dt), (pts[2], (pts[2] - pts[1]) / self.dt)

    def sample_demo_pairs(self, n: int) -> torch.Tensor:
        (p0, v0), (p1, v1) = self._reference_states(n)
        return torch.cat([p0, v0, p1, v1], -1)

    # --- VecEnv -------------------------------------------------------------------------------
    def _reset(self, ids: torch.Tensor) -> None:
        if len(ids) == 0:
            return
        (p, v), _ = self._reference_states(len(ids))
        self.p[ids], self.v[ids] = p, v
        self.episode_length_buf[ids] = 0

    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": torch.cat([self.p, self.v], -1)}, batch_size=[self.num_envs], device=self.device)

    def step(self, actions: torch.Tensor):
        s = torch.cat([self.p, self.v], -1)
        self.v = actions.clamp(-self.max_speed, self.max_speed)
        self.p = self.p + self.dt * self.v
        s_next = torch.cat([self.p, self.v], -1)
        self.episode_length_buf += 1
        r = self.p.norm(dim=-1)
        failed = (r < self.fail_radius[0]) | (r > self.fail_radius[1])
        time_out = self.episode_length_buf >= self.max_episode_length
        dones = failed | time_out
        extras = {
            "time_outs": time_out & ~failed,
            "ase": {"disc_obs": torch.cat([s, s_next], -1)},
            "log": {"/toy/radius_error": (r - 1.0).abs().mean(),
                    "/toy/speed": (self.v.norm(dim=-1)).mean()},
        }
        self._reset(dones.nonzero().squeeze(-1))
        return self.get_observations(), torch.zeros(self.num_envs, device=self.device), dones.float(), extras


class CircleTaskEnv(CircleToyEnv):
    """High-level toy task on top of the circle env: move counter-clockwise at ``target_rate`` rad/s.

    Task reward exp(-(omega - target_rate)^2 / width^2), omega = (p x v) / |p|^2. Observation groups
    for ``HierarchicalVecEnv``: ``policy`` and ``prior_body`` = (p, v); ``targets_gt`` = the ideal
    next position on the unit circle (padded to 6); ``tguid_active`` = 1 (guidance always on).
    """

    def __init__(self, *args, target_rate: float = 1.0, width: float = 0.5, **kw):
        self.target_rate, self.width = target_rate, width
        super().__init__(*args, **kw)

    def _ideal_next(self) -> torch.Tensor:
        th = torch.atan2(self.p[:, 1], self.p[:, 0]) + self.target_rate * self.dt
        t = torch.zeros(self.num_envs, 6, device=self.device)
        t[:, 0], t[:, 1] = torch.cos(th), torch.sin(th)
        return t

    def get_observations(self) -> TensorDict:
        s = torch.cat([self.p, self.v], -1)
        return TensorDict({"policy": s, "prior_body": s, "targets_gt": self._ideal_next(),
                           "tguid_active": torch.ones(self.num_envs, 1, device=self.device)},
                          batch_size=[self.num_envs], device=self.device)

    def step(self, actions: torch.Tensor):
        obs, _, dones, extras = super().step(actions)
        s_next = extras["ase"]["disc_obs"][:, 4:]
        p, v = s_next[:, :2], s_next[:, 2:]
        omega = (p[:, 0] * v[:, 1] - p[:, 1] * v[:, 0]) / p.pow(2).sum(-1).clamp_min(1e-6)
        r = torch.exp(-((omega - self.target_rate) / self.width) ** 2)
        extras["log"]["/toy/task_reward"] = r.mean()
        return obs, r, dones, extras


class ShapeEnv(VecEnv):
    """A learner benchmark env: random features of the real tasks' sizes at negligible cost.

    Observations, demo and policy (s, s') pairs are cheap random walks of dimension ``obs_dim`` /
    ``disc_obs_dim``; the reward is a smooth function of the action. It measures what ASE's PPO,
    discriminator and encoder updates cost at a given scale, apart from the simulator.
    """

    def __init__(self, num_envs: int, obs_dim: int, num_actions: int, disc_obs_dim: int, episode_length: int = 300,
                 seed: int = 0, device: str = "cpu"):
        self.num_envs, self.num_actions, self.device = num_envs, num_actions, device
        self.max_episode_length, self.cfg = episode_length, {"shape_env": True}
        self.disc_obs_dim, self.enc_cond_dim = disc_obs_dim, 0
        self.gen = torch.Generator(device=device).manual_seed(seed)
        self.obs = torch.zeros(num_envs, obs_dim, device=device)
        self.episode_length_buf = torch.zeros(num_envs, dtype=torch.long, device=device)

    def sample_demo_pairs(self, n: int) -> torch.Tensor:
        return torch.randn(n, self.disc_obs_dim, generator=self.gen, device=self.device)

    def get_observations(self) -> TensorDict:
        return TensorDict({"policy": self.obs}, batch_size=[self.num_envs], device=self.device)

    def step(self, actions: torch.Tensor):
        self.obs = 0.9 * self.obs + 0.1 * torch.randn(self.obs.shape, generator=self.gen, device=self.device)
        self.episode_length_buf += 1
        dones = self.episode_length_buf >= self.max_episode_length
        self.episode_length_buf[dones] = 0
        pair = torch.randn(self.num_envs, self.disc_obs_dim, generator=self.gen, device=self.device)
        extras = {"time_outs": dones, "ase": {"disc_obs": pair}, "log": {}}
        return self.get_observations(), -actions.pow(2).mean(-1), dones.float(), extras
