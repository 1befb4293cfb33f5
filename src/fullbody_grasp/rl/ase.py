"""ASE on rsl-rl's PPO, extended at its seams (no PPO code copied).

What the subclass adds to ``rsl_rl.algorithms.PPO``:
- ``construct_algorithm``: adds a ``latent`` observation group (z, on the unit sphere) so that
  actor, critic and rollout storage see (phi(s), z); the env's extra dimensions are read from
  ``env.disc_obs_dim`` / ``env.enc_cond_dim``.
- ``act`` / ``compute_returns``: append the current latents to the observations.
- ``process_env_step``: reads ``extras["ase"]["disc_obs"]`` (the (phi^D(s), phi^D(s')) pair, computed
  by the env before its auto-reset) and optional ``extras["ase"]["enc_cond"]``; reward =
  w_task r_task + w_disc style + w_enc enc; stores the pairs; resamples z on reset and every
  randint(latent_steps_min, latent_steps_max) steps.
- ``update``: PPO's update (with ASE's diversity loss added to the actor loss through the
  optimiser's ``zero_grad``, so the total gradient equals that of surrogate + value + diversity
  and goes through rsl-rl's clipping and multi-GPU averaging), then the discriminator/encoder
  update over the same number of epochs and minibatches: BCE on demo vs policy (current rollout
  + replay), logit regularisation, gradient penalty, weight decay, encoder loss; their gradients are
  averaged across ranks like PPO's.
- ``save`` / ``load`` / ``broadcast_parameters`` / ``train_mode`` / ``eval_mode`` include the
  discriminator-encoder and its optimiser.
"""
from __future__ import annotations

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.utils import reduce_gradients_in_buckets
from tensordict import TensorDict

from . import ase_losses as L
from .buffers import RingBuffer
from .networks import DiscEncoder
from .perf import DeferredPPO, adam
from .style import style_reward

LATENT_GROUP = "latent"


class AuxLossAdam(torch.optim.Adam):
    """Adam whose ``zero_grad`` seeds the gradients with an auxiliary loss when one is set.

    PPO.update calls zero_grad(); loss.backward(); [reduce]; clip; step() per minibatch, so the
    auxiliary gradient is summed with PPO's before rsl-rl's averaging and clipping.
    """

    aux_loss_fn = None

    def zero_grad(self, set_to_none: bool = True) -> None:
        super().zero_grad(set_to_none=set_to_none)
        if self.aux_loss_fn is not None and torch.is_grad_enabled():
            self.aux_loss_fn().backward()


def with_latent(obs: TensorDict, z: torch.Tensor) -> TensorDict:
    out = obs.copy()
    out[LATENT_GROUP] = z
    return out


class ASE(DeferredPPO):
    def __init__(self, actor, critic, storage, *, ase_cfg: dict, **ppo_kwargs):
        super().__init__(actor, critic, storage, **ppo_kwargs)
        c = dict(ase_cfg)
        self.c = c
        n, t = storage.num_envs, storage.num_transitions_per_env
        d, cond, zdim = c["disc_obs_dim"], c.get("enc_cond_dim", 0), c["latent_dim"]
        dev = self.device
        self.disc = DiscEncoder(d, c["disc_hidden"], zdim, cond, c["disc_normalize_input"]).to(dev)
        self.disc_optimizer = adam(self.disc.parameters(), c["disc_learning_rate"], self.fused_adam)
        # replace PPO's optimiser with one that can add the diversity loss (same params, same lr)
        self.optimizer = self.policy_adam(AuxLossAdam)
        # every buffer allocated here, outside the rollout's inference_mode
        self.latents = L.sample_latents(n, zdim, dev)
        self.latent_timer = torch.randint(c["latent_steps_min"], c["latent_steps_max"] + 1, (n,), device=dev)
        self.disc_obs_buf = torch.zeros(t, n, d, device=dev)
        self.latent_buf = torch.zeros(t, n, zdim, device=dev)
        self.cond_buf = torch.zeros(t, n, cond, device=dev)
        self.stat_buf = torch.zeros(t, 2, device=dev)  # per step: mean style reward, mean encoder reward
        self.demo_buffer = RingBuffer(c["demo_buffer_size"], d, dev)
        self.replay_buffer = RingBuffer(c["replay_buffer_size"], d, dev)
        self.demo_sampler = None
        self._mb_obs: TensorDict | None = None
        actor.register_forward_pre_hook(self._capture_minibatch, with_kwargs=True)

    # ---- construction --------------------------------------------------------------------
    @staticmethod
    def construct_algorithm(obs: TensorDict, env, cfg: dict, device: str) -> "ASE":
        ase_cfg = cfg["algorithm"]["ase_cfg"]
        ase_cfg["disc_obs_dim"] = int(env.disc_obs_dim)
        ase_cfg["enc_cond_dim"] = int(getattr(env, "enc_cond_dim", 0))
        for key in ("actor", "critic"):
            groups = cfg["obs_groups"].setdefault(key, ["policy"])
            if LATENT_GROUP not in groups:
                groups.append(LATENT_GROUP)
        z0 = torch.zeros(env.num_envs, ase_cfg["latent_dim"], device=device)
        alg = PPO.construct_algorithm(with_latent(obs.to(device), z0), env, cfg, device)
        alg.attach_demo_sampler(env.sample_demo_pairs)
        return alg

    def attach_demo_sampler(self, sampler) -> None:
        """``sampler(n) -> (n, disc_obs_dim)`` reference (s, s') pairs; fills the demo buffer."""
        self.demo_sampler = sampler
        self._refresh_demos(self.demo_buffer.capacity)

    def _refresh_demos(self, n: int) -> None:
        with torch.no_grad():
            self.demo_buffer.push(self.demo_sampler(min(n, self.demo_buffer.capacity)).to(self.device))

    # ---- rollout -------------------------------------------------------------------------
    def act(self, obs: TensorDict) -> torch.Tensor:
        return super().act(with_latent(obs, self.latents))

    def compute_returns(self, obs: TensorDict) -> None:
        super().compute_returns(with_latent(obs, self.latents))

    def ase_rewards(self, disc_obs: torch.Tensor, z: torch.Tensor, cond: torch.Tensor | None):
        """(style, encoder) rewards of transition pairs under the current networks."""
        with torch.no_grad():
            style = style_reward(self.disc.disc_logits(disc_obs), self.c["style_eps"]) * self.c["disc_reward_scale"]
            enc = L.encoder_reward(self.disc.enc(disc_obs, cond), z) * self.c["enc_reward_scale"]
        return style, enc

    def process_env_step(self, obs, rewards, dones, extras) -> None:
        if "ase" not in extras or "disc_obs" not in extras["ase"]:
            raise KeyError("ASE: the env must return extras['ase']['disc_obs'], the (phi^D(s), phi^D(s')) pairs "
                           "computed before its auto-reset")
        step = self.storage.step
        disc_obs = extras["ase"]["disc_obs"].to(self.device)
        cond = extras["ase"].get("enc_cond")
        cond = cond.to(self.device) if cond is not None else None
        style, enc = self.ase_rewards(disc_obs, self.latents, cond)
        self.disc_obs_buf[step].copy_(disc_obs)
        self.latent_buf[step].copy_(self.latents)
        if cond is not None:
            self.cond_buf[step].copy_(cond)
        self.stat_buf[step, 0] = style.mean()
        self.stat_buf[step, 1] = enc.mean()
        total = (self.c["task_reward_weight"] * rewards + self.c["disc_reward_weight"] * style
                 + self.c["enc_reward_weight"] * enc)
        super().process_env_step(obs, total, dones, extras)
        self._update_latents(dones)

    def _update_latents(self, dones: torch.Tensor) -> None:
        """New z on reset and when the per-env timer runs out; timers redrawn from randint(min, max)."""
        self.latent_timer -= 1
        resample = (self.latent_timer <= 0) | dones.bool().reshape(-1)
        if str(self.device).startswith("cuda"):
            self._resample_latents_where(resample)
            return
        # CPU: draws for the resampled worlds only (the random stream CPU results were made with; the
        # hand-prior learning test is sensitive to it: with whole-batch draws its encoder reward
        # peaked at 0.64 and fell back to 0.36 within 40 iterations)
        n = int(resample.sum())
        if n:
            idx = resample.nonzero().squeeze(-1)
            self.latents[idx] = L.sample_latents(n, self.latents.shape[1], self.device)
            self.latent_timer[idx] = torch.randint(self.c["latent_steps_min"], self.c["latent_steps_max"] + 1,
                                                   (n,), device=self.device)

    def _resample_latents_where(self, resample: torch.Tensor) -> None:
        """Whole-batch draws selected by ``torch.where``: no host synchronisation (issue 19; CUDA path)."""
        n = resample.shape[0]
        fresh = L.sample_latents(n, self.latents.shape[1], self.device)
        self.latents.copy_(torch.where(resample[:, None], fresh, self.latents))
        timers = torch.randint(self.c["latent_steps_min"], self.c["latent_steps_max"] + 1, (n,), device=self.device)
        self.latent_timer.copy_(torch.where(resample, timers.to(self.latent_timer.dtype), self.latent_timer))

    # ---- update --------------------------------------------------------------------------
    def _capture_minibatch(self, module, args, kwargs):
        if torch.is_grad_enabled() and kwargs.get("stochastic_output") and args:
            self._mb_obs = args[0]

    def _diversity_loss(self) -> torch.Tensor:
        obs = self._mb_obs
        z = obs[LATENT_GROUP]
        z_new = L.sample_latents(z.shape[0], z.shape[1], z.device)
        mu = self.actor(obs)
        mu_new = self.actor(with_latent(obs, z_new))
        loss = L.diversity_loss(mu, mu_new, z, z_new, self.c["diversity_target"])
        self._div_sum = self._div_sum + loss.detach()     # a device tensor: read once after the update
        self._div_n += 1
        return self.c["diversity_bonus"] * loss

    def update(self) -> dict[str, float]:
        self._div_sum, self._div_n = 0.0, 0
        if self.c["diversity_bonus"] > 0:
            self.optimizer.aux_loss_fn = self._diversity_loss
        try:
            loss_dict = super().update()
        finally:
            self.optimizer.aux_loss_fn = None
            self._mb_obs = None
        loss_dict.update(self.update_disc_encoder())
        loss_dict["diversity"] = float(self._div_sum) / max(self._div_n, 1)
        loss_dict["style_reward"] = self.stat_buf[:, 0].mean().item()
        loss_dict["encoder_reward"] = self.stat_buf[:, 1].mean().item()
        return loss_dict

    def update_disc_encoder(self) -> dict[str, float]:
        c = self.c
        agent = self.disc_obs_buf.flatten(0, 1)
        z_all = self.latent_buf.flatten(0, 1)
        cond_all = self.cond_buf.flatten(0, 1) if self.disc.cond_dim else None
        total = agent.shape[0]
        mb = total // self.num_mini_batches
        have_replay = self.replay_buffer.size > 0
        keys = ("disc_loss", "grad_penalty", "enc_loss", "disc_acc_demo", "disc_acc_policy")
        acc = torch.zeros(len(keys), device=self.device)   # summed on the device, read once at the end
        n_updates = 0
        self.disc.update_normalization(torch.cat([agent, self.demo_buffer.sample(total)]))
        for _ in range(self.num_learning_epochs):
            perm = torch.randperm(total, device=self.device)
            for i in range(self.num_mini_batches):
                idx = perm[i * mb:(i + 1) * mb]
                pol = agent[idx]
                if have_replay:
                    pol = torch.cat([pol[: mb // 2], self.replay_buffer.sample(mb - mb // 2)])
                demo_n = self.disc.normalize(self.demo_buffer.sample(pol.shape[0])).requires_grad_(True)
                with self.autocast():     # bf16 lever (rl.perf); a no-op by default
                    logit_demo = self.disc.disc_logits_normalized(demo_n)
                    logit_pol = self.disc.disc_logits(pol)
                    bce = L.disc_bce(logit_demo, logit_pol)
                    gp = L.gradient_penalty(logit_demo, demo_n)
                    disc_loss = (bce + c["logit_reg"] * L.sum_of_squares([self.disc.disc_head.weight])
                                 + c["gradient_penalty"] * gp
                                 + c["disc_weight_decay"] * L.sum_of_squares(self.disc.disc_weights()))
                    enc_loss = L.encoder_loss(self.disc.enc(agent[idx], cond_all[idx] if cond_all is not None else None),
                                              z_all[idx])
                    loss = c["disc_coef"] * disc_loss + c["enc_coef"] * enc_loss
                self.disc_optimizer.zero_grad()
                loss.backward()
                if self.is_multi_gpu:
                    reduce_gradients_in_buckets(self.disc.parameters(), self.gpu_world_size, self.grad_reduce_bucket_mb)
                self.disc_optimizer.step()
                acc_d, acc_p = L.disc_accuracy_t(logit_demo.detach(), logit_pol.detach())
                acc += torch.stack([bce.detach(), gp.detach(), enc_loss.detach(), acc_d, acc_p])
                n_updates += 1
        self.replay_buffer.push(agent)
        self._refresh_demos(total)
        return dict(zip(keys, (acc / max(n_updates, 1)).tolist()))

    # ---- bookkeeping ---------------------------------------------------------------------
    def train_mode(self) -> None:
        super().train_mode()
        self.disc.train()

    def eval_mode(self) -> None:
        super().eval_mode()
        self.disc.eval()

    def save(self) -> dict:
        d = super().save()
        d["disc_state_dict"] = self.disc.state_dict()
        d["disc_optimizer_state_dict"] = self.disc_optimizer.state_dict()
        return d

    def load(self, loaded_dict: dict, load_cfg: dict | None, strict: bool) -> bool:
        it = super().load(loaded_dict, load_cfg, strict)
        if load_cfg is None or load_cfg.get("disc", True):
            self.disc.load_state_dict(loaded_dict["disc_state_dict"], strict=strict)
            if load_cfg is None or load_cfg.get("optimizer", True):
                self.disc_optimizer.load_state_dict(loaded_dict["disc_optimizer_state_dict"])
        return it

    def broadcast_parameters(self) -> None:
        super().broadcast_parameters()
        for tensor in self.disc.state_dict().values():
            torch.distributed.broadcast(tensor, src=0)
