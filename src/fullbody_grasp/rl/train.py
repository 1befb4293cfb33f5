"""Build rsl-rl's train config from a section's ``ppo`` (``build_train_cfg``) and run ASE with checkpoints and resume.

On disk, in ``log_dir``: ``model_<it>.pt`` (rsl-rl state dicts: actor, critic, optimiser,
discriminator-encoder and its optimiser, ``iter``), ``config.yaml`` (the resolved project config,
written before training), tensorboard event files (``Loss/style_reward``, ``Loss/encoder_reward``,
``Loss/disc_acc_demo``, ``Loss/disc_acc_policy``, ``Loss/grad_penalty``,
``Train/mean_episode_length``, ...).
"""
from __future__ import annotations

import os
import re
from dataclasses import asdict
from pathlib import Path
from typing import Optional

import yaml

from ..config.schema import HOIConfig, PPOConfig, PriorConfig
from ..log import get_logger

log = get_logger("rl.train")

ASE_KEYS = ("latent_dim", "latent_steps_min", "latent_steps_max", "disc_hidden", "disc_reward_weight",
            "enc_reward_weight", "task_reward_weight", "disc_reward_scale", "enc_reward_scale", "style_eps",
            "gradient_penalty", "logit_reg", "disc_weight_decay", "disc_coef", "enc_coef", "diversity_bonus",
            "diversity_target", "demo_buffer_size", "replay_buffer_size", "disc_normalize_input")


def build_train_cfg(ppo: PPOConfig, algorithm_class: str, obs_groups: Optional[dict] = None, **algorithm_extra) -> dict:
    """The one builder of rsl-rl's OnPolicyRunner config from a ``PPOConfig`` (``<section>.ppo``): runner keys,
    actor/critic MLPs with a constant-std Gaussian, and the PPO algorithm keys (plus ``algorithm_extra``)."""
    dist = {"class_name": "GaussianDistribution", "init_std": ppo.init_std, "std_type": "scalar", "learn_std": False}
    return {
        "num_steps_per_env": ppo.num_steps_per_env,
        "save_interval": ppo.save_interval,
        "init_at_random_ep_len": ppo.init_at_random_ep_len,   # rsl-rl's learn argument (rl.runner.ASERunner.learn)
        "obs_groups": obs_groups or {"actor": ["policy"], "critic": ["policy"]},
        "check_for_nan": True,
        "actor": {"class_name": "MLPModel", "hidden_dims": list(ppo.actor_hidden_dims), "activation": ppo.activation,
                  "obs_normalization": ppo.obs_normalization, "distribution_cfg": dist},
        "critic": {"class_name": "MLPModel", "hidden_dims": list(ppo.critic_hidden_dims), "activation": ppo.activation,
                   "obs_normalization": ppo.obs_normalization},
        "algorithm": {
            "class_name": algorithm_class,
            "learning_rate": ppo.learning_rate, "schedule": ppo.schedule, "gamma": ppo.gamma, "lam": ppo.lam,
            "num_learning_epochs": ppo.num_learning_epochs, "num_mini_batches": ppo.num_mini_batches,
            "clip_param": ppo.clip_param, "value_loss_coef": ppo.value_loss_coef, "entropy_coef": ppo.entropy_coef,
            "max_grad_norm": ppo.max_grad_norm, "use_clipped_value_loss": ppo.use_clipped_value_loss,
            "use_mixed_precision": ppo.use_mixed_precision,
            "perf_cfg": {"fused_adam": ppo.fused_adam, "defer_loss_reads": ppo.defer_loss_reads,
                         "tf32_matmul": ppo.tf32_matmul},   # rl.perf levers
            **algorithm_extra,
        },
    }


def rsl_train_cfg(p: PriorConfig, obs_groups: Optional[dict] = None) -> dict:
    """rsl-rl config of a skill prior: ASE (PPO + discriminator/encoder, ``ase_cfg``)."""
    ase_cfg = {k: getattr(p, k) for k in ASE_KEYS}
    ase_cfg["disc_learning_rate"] = p.ppo.learning_rate
    return build_train_cfg(p.ppo, "fullbody_grasp.rl.ase:ASE", obs_groups, ase_cfg=ase_cfg)


def latest_checkpoint(log_dir: Path) -> Optional[Path]:
    """The model_<it>.pt with the largest iteration in ``log_dir`` (None if there is none)."""
    found = [(int(m.group(1)), f) for f in Path(log_dir).glob("model_*.pt") if (m := re.fullmatch(r"model_(\d+)\.pt", f.name))]
    return max(found)[1] if found else None


def hoi_train_cfg(h: HOIConfig, latent_b: int, latent_h: int, obs_groups: Optional[dict] = None) -> dict:
    """rsl-rl config of the hand-object policy: HOIPPO (PPO + L_xi on the target actions, ``tguid_cfg``)."""
    start = latent_b + latent_h
    return build_train_cfg(h.ppo, "fullbody_grasp.rl.hierarchical:HOIPPO", obs_groups,
                           tguid_cfg={"target_slice": [start, start + 6], "weight": h.target_guidance_weight})


def train_ase(env, p: PriorConfig, log_dir: Path, device: str = "cpu", resolved_config: Optional[dict] = None,
              iterations: Optional[int] = None, resume: bool = True, obs_groups: Optional[dict] = None,
              budget_s: Optional[float] = None):
    """Train a prior until ``iterations`` (default ``p.max_iterations``) in total, resuming from the
    last checkpoint in ``log_dir`` (``budget_s``: see ``run_training``). Returns the runner."""
    total = p.max_iterations if iterations is None else iterations
    return run_training(env, rsl_train_cfg(p, obs_groups), log_dir, total, device,
                        resolved_config or {"prior": asdict(p)}, resume, budget_s=budget_s)


def resume_load_cfg(ckpt: Path) -> Optional[dict]:
    """What ``runner.load`` restores from ``ckpt``: everything (None) for a full rsl-rl checkpoint;
    networks, normalisers and the iteration counter but not the optimiser moments for one imported
    from a compact checkpoint (``rl.compact``: a documented warm restart of Adam, docs/decisions.md)."""
    import torch

    ck = torch.load(ckpt, map_location="cpu", weights_only=False)
    if "optimizer_state_dict" in ck:
        return None
    return {"actor": True, "critic": "critic_state_dict" in ck, "optimizer": False, "iteration": True,
            "disc": "disc_state_dict" in ck}


def run_training(env, train_cfg: dict, log_dir: Path, total: int, device: str = "cpu",
                 resolved_config: Optional[dict] = None, resume: bool = True, init_checkpoint: Optional[Path] = None,
                 budget_s: Optional[float] = None):
    """Run rsl-rl (through ``ASERunner``) to ``total`` iterations with checkpoints and resume.

    A resumed run starts at the checkpoint's iteration + 1, so killing a stage and restarting it
    continues where its last checkpoint left off. ``init_checkpoint`` (e.g. HOI stage 1's final
    model for stage 2) loads weights only, when ``log_dir`` holds no checkpoint of its own.
    ``budget_s``: wall-clock seconds from this call on; training stops at the last iteration boundary
    that fits and saves ``model_<it>.pt`` (``runner.stopped_by_budget`` is then True).
    """
    import time

    from .runner import ASERunner, BudgetReached  # lazy: pulls rsl_rl only when called

    t_start = time.time()

    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    (log_dir / "config.yaml").write_text(yaml.safe_dump(resolved_config or {}, sort_keys=False))
    runner = ASERunner(env, train_cfg, log_dir=str(log_dir), device=device)
    start = 0
    ckpt = latest_checkpoint(log_dir) if resume else None
    runner.stopped_by_budget = False
    if ckpt is not None:
        runner.load(str(ckpt), load_cfg=resume_load_cfg(ckpt), map_location=device)
        start = runner.current_learning_iteration + 1
        log.info("resuming from %s (iteration %d)", ckpt, start)
    elif init_checkpoint is not None:
        runner.load(str(init_checkpoint), load_cfg={"actor": True, "critic": True}, map_location=device)
        log.info("initialised from %s", init_checkpoint)
    if start >= total:
        log.info("already trained to iteration %d of %d", start, total)
        return runner
    runner.current_learning_iteration = start
    prof_dir = os.environ.get("FBG_PROFILE_DIR")
    if prof_dir and total - start >= 2:      # issue 19: trace one iteration (after one warm-up)
        from .profiling import profile_iteration  # lazy: pulls torch only when called

        profile_iteration(runner, Path(prof_dir), device)
        start = runner.current_learning_iteration
        if start >= total:
            return runner
    if budget_s is not None:
        runner.deadline = t_start + float(budget_s)
    try:
        runner.learn(total - start)
    except BudgetReached as stop:
        runner.stopped_by_budget = True
        if runner.logger.writer is not None:
            runner.save(str(log_dir / f"model_{stop.it}.pt"))
            runner.logger.stop_logging_writer()
        log.info("budget of %.0f s reached: stopped after iteration %d of %d, saved model_%d.pt",
                 budget_s, stop.it, total, stop.it)
    return runner
