"""The hand-object policy over frozen priors (paper Sec. 4.2): decoding, target guidance, HOI PPO.

High-level action layout (per world): [z_b (L_b), z_h (L_h), t~_b (3), t~_h (3)]; z_b and z_h are
normalised onto the unit sphere before the priors see them (ASE's high-level controller drives
the low-level policy's *mean* with the normalised latent).

``HierarchicalVecEnv`` wraps a base env (the simulator task) that exposes these observation groups:
- ``policy``: the high-level features (phi_b, phi_h, phi_ho),
- ``prior_body``: phi_b (without targets), ``prior_hand``: phi_h,
- ``targets_gt``: (N, 6) the ground-truth root and wrist targets (t_b^i, t_h^i) the body prior is
  conditioned on, in the frame the body prior was trained with,
- ``tguid_active``: (N, 1) 1 where target guidance applies now (a guided episode, after the grasp).
Per step it picks the body prior's targets (``guided_targets``: predicted where guidance is
active, else ground truth), decodes both priors' mean actions, concatenates [a_b, a_h] and steps
the base env. Without the two last groups (the full-body prior of the no-decoupling ablation) it
decodes a single prior; ``decoupled=False`` selects that.

``HOIPPO`` is rsl-rl's PPO plus the auxiliary target loss L_xi = ||xi_bar - xi~||^2 on the
predicted-target outputs of the actor's mean, averaged over samples where guidance is active,
added to PPO's loss through the same optimiser seam as ASE's diversity loss.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from rsl_rl.env import VecEnv
from rsl_rl.models import MLPModel
from tensordict import TensorDict

from .ase import LATENT_GROUP, AuxLossAdam
from .networks import DiscEncoder
from .perf import BatchedPriors, DeferredPPO
from .style import style_reward

TARGET_DIM = 6  # root (3) + wrist (3)


def split_high_level_action(a: torch.Tensor, latent_b: int, latent_h: int):
    """-> (z_b on the sphere, z_h on the sphere, predicted targets (N, 6))."""
    z_b = F.normalize(a[:, :latent_b], dim=-1)
    z_h = F.normalize(a[:, latent_b:latent_b + latent_h], dim=-1) if latent_h else a[:, :0]
    t_pred = a[:, latent_b + latent_h:latent_b + latent_h + TARGET_DIM]
    return z_b, z_h, t_pred


def guided_targets(t_gt: torch.Tensor, t_pred: torch.Tensor, active: torch.Tensor) -> torch.Tensor:
    """Targets given to the body prior: predicted where guidance is active (after the grasp in a
    guided episode), ground truth elsewhere."""
    return torch.where(active.reshape(-1, 1).bool(), t_pred, t_gt)


def alternate_on_reset(guided: torch.Tensor, dones: torch.Tensor) -> torch.Tensor:
    """Per-world flag of guided episodes, flipped at every reset: episodes alternate between the
    ground-truth and the predicted trajectory (paper: "we alternate ... during training")."""
    return guided ^ dones.bool()


def target_guidance_loss(t_pred: torch.Tensor, t_gt: torch.Tensor, active: torch.Tensor) -> torch.Tensor:
    """L_xi = ||xi_bar - xi~||^2, the mean over samples with active guidance (0 if there are none)."""
    m = active.reshape(-1).float()
    return ((t_gt - t_pred).pow(2).sum(-1) * m).sum() / m.sum().clamp_min(1.0)


class FrozenPrior(torch.nn.Module):
    """A trained prior's actor (mean only), frozen: decode(features, z) -> low-level action."""

    def __init__(self, obs_dim: int, latent_dim: int, num_actions: int, hidden: list, activation: str,
                 obs_normalization: bool):
        super().__init__()
        dummy = TensorDict({"policy": torch.zeros(1, obs_dim), LATENT_GROUP: torch.zeros(1, latent_dim)}, batch_size=[1])
        self.actor = MLPModel(dummy, {"actor": ["policy", LATENT_GROUP]}, "actor", num_actions, hidden, activation,
                              obs_normalization)
        self.latent_dim = latent_dim
        self.requires_grad_(False)
        self.eval()

    @classmethod
    def from_checkpoint(cls, path, obs_dim: int, latent_dim: int, num_actions: int, hidden, activation,
                        obs_normalization: bool, map_location="cpu") -> "FrozenPrior":
        prior = cls(obs_dim, latent_dim, num_actions, list(hidden), activation, obs_normalization)
        state = torch.load(path, map_location=map_location, weights_only=False)["actor_state_dict"]
        state = {k: v for k, v in state.items() if not k.startswith("distribution.")}
        prior.actor.load_state_dict(state, strict=True)
        prior.eval()
        return prior

    @torch.no_grad()
    def decode(self, features: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        td = TensorDict({"policy": features, LATENT_GROUP: z}, batch_size=[features.shape[0]])
        return self.actor(td)


class FrozenDiscriminator(torch.nn.Module):
    """A trained prior's discriminator, frozen: style(pair) = -log(max(1 - D, eps))."""

    def __init__(self, disc_obs_dim: int, hidden: list, latent_dim: int, cond_dim: int = 0, normalize: bool = True):
        super().__init__()
        self.net = DiscEncoder(disc_obs_dim, list(hidden), latent_dim, cond_dim, normalize)
        self.requires_grad_(False)
        self.eval()

    @classmethod
    def from_checkpoint(cls, path, disc_obs_dim, hidden, latent_dim, cond_dim=0, normalize=True, map_location="cpu"):
        d = cls(disc_obs_dim, hidden, latent_dim, cond_dim, normalize)
        d.net.load_state_dict(torch.load(path, map_location=map_location, weights_only=False)["disc_state_dict"])
        return d.eval()

    @torch.no_grad()
    def style(self, pair: torch.Tensor, eps: float) -> torch.Tensor:
        return style_reward(self.net.disc_logits(pair), eps)


class HierarchicalVecEnv(VecEnv):
    def __init__(self, base: VecEnv, body: FrozenPrior, hand: FrozenPrior | None = None,
                 body_takes_targets: bool = True):
        self.base, self.body, self.hand = base, body, hand
        self.body_takes_targets = body_takes_targets
        self.num_envs, self.device, self.cfg = base.num_envs, base.device, base.cfg
        self.max_episode_length = base.max_episode_length
        self.latent_b = body.latent_dim
        self.latent_h = hand.latent_dim if hand is not None else 0
        self.num_actions = self.latent_b + self.latent_h + TARGET_DIM
        self._obs = base.get_observations()
        self.batched = None      # rl.perf.BatchedPriors once ``batch_frozen_nets()`` ran (hoi.batched_frozen_nets)

    def batch_frozen_nets(self) -> None:
        """Decode both priors in one stacked MLP call from now on (issue 25 lever; same actions
        within fp32 rounding). Needs a hand prior of the body prior's hidden sizes."""
        if self.hand is None:
            raise ValueError("batch_frozen_nets: there is one prior (no-decoupling ablation): nothing to batch; "
                             "set hoi.batched_frozen_nets: false")
        self.batched = BatchedPriors(self.body, self.hand)

    @property
    def episode_length_buf(self):
        return self.base.episode_length_buf

    @episode_length_buf.setter
    def episode_length_buf(self, value):
        self.base.episode_length_buf = value

    def get_observations(self) -> TensorDict:
        return self._obs

    def low_level_actions(self, actions: torch.Tensor, obs: TensorDict) -> torch.Tensor:
        z_b, z_h, t_pred = split_high_level_action(actions, self.latent_b, self.latent_h)
        feats = obs["prior_body"]
        if self.body_takes_targets:  # the goal-conditioned body prior reads (phi_b, t_b, t_h)
            feats = torch.cat([feats, guided_targets(obs["targets_gt"], t_pred, obs["tguid_active"])], -1)
        if self.batched is not None:
            a_b, a_h = self.batched.decode(feats, z_b, obs["prior_hand"], z_h)
            return torch.cat([a_b, a_h], -1)
        a = self.body.decode(feats, z_b)
        if self.hand is not None:
            a = torch.cat([a, self.hand.decode(obs["prior_hand"], z_h)], -1)
        return a

    def step(self, actions: torch.Tensor):
        low = self.low_level_actions(actions, self._obs)
        self._obs, rewards, dones, extras = self.base.step(low)
        return self._obs, rewards, dones, extras


class HOIPPO(DeferredPPO):
    """PPO with the target-guidance loss L_xi on the actor's predicted-target outputs."""

    def __init__(self, actor, critic, storage, *, tguid_cfg: dict, **ppo_kwargs):
        super().__init__(actor, critic, storage, **ppo_kwargs)
        self.tg = dict(tguid_cfg)  # target_slice: [start, stop) of the predicted targets; weight
        self.optimizer = self.policy_adam(AuxLossAdam)
        self._mb_obs = None
        self._tg_sum, self._tg_n = 0.0, 0
        actor.register_forward_pre_hook(self._capture, with_kwargs=True)

    def _capture(self, module, args, kwargs):
        if torch.is_grad_enabled() and kwargs.get("stochastic_output") and args:
            self._mb_obs = args[0]

    def _aux(self) -> torch.Tensor:
        obs = self._mb_obs
        start, stop = self.tg["target_slice"]
        loss = target_guidance_loss(self.actor(obs)[:, start:stop], obs["targets_gt"], obs["tguid_active"])
        self._tg_sum = self._tg_sum + loss.detach()      # a device tensor: read once after the update
        self._tg_n += 1
        return self.tg["weight"] * loss

    def update(self) -> dict[str, float]:
        self._tg_sum, self._tg_n = 0.0, 0
        if self.tg["weight"] > 0:
            self.optimizer.aux_loss_fn = self._aux
        try:
            out = super().update()
        finally:
            self.optimizer.aux_loss_fn = None
            self._mb_obs = None
        out["target_guidance"] = float(self._tg_sum) / max(self._tg_n, 1)
        return out
