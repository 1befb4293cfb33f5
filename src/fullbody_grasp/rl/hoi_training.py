"""Training the hand-object policy in its two stages, and loading the trained policy back.

Stages (Sec. 4.2 "we use a two-stage training procedure"): stage 1 with the object fixed to the
table, stage 2 with the object free, initialised from stage 1's final weights (actor, critic and
their observation normalisers; a fresh optimiser). The iteration budget ``hoi.max_iterations``
is split by ``hoi.stage1_fraction``. Variants with ``two_stage: false`` (Tab. 3 rows 1-2) train
the object free in *both* stages with the same split and the same stage-2 initialisation, so the
total budget is the same and the only difference of the ablation is the pinned object
(docs/decisions.md "HOI stages of the one-stage variants").

On disk, a finished stage folder (``results/<p>/hoi/<variant>/stage<k>/``) holds the rsl-rl
checkpoints ``model_<it>.pt``, ``policy.pt`` (a copy of the last one), ``config.yaml`` (the
resolved config), tensorboard events (every reward term under ``HOI/*``), ``env.json`` (what
``load_hoi_policy`` needs), ``summary.json`` and ``provenance.json``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

import torch

from .train import hoi_train_cfg, latest_checkpoint, run_training
from ..files import read_json
from ..config.loader import REPO_ROOT
from ..config.schema import VariantConfig


def stage_iterations(h, stage: int) -> int:
    """Iterations of HOI stage 1 or 2: the ``stage1_fraction`` split of ``max_iterations`` (>= 1 each)."""
    n1 = max(1, int(round(h.max_iterations * h.stage1_fraction)))
    if stage == 1:
        return n1
    if stage == 2:
        return max(1, int(h.max_iterations) - n1)
    raise ValueError(f"HOI stage must be 1 or 2, got {stage}")


def train_hoi(env, h, log_dir: Path, total: int, device: str = "cpu", resolved_config: Optional[dict] = None,
              init_checkpoint: Optional[Path] = None, resume: bool = True, budget_s: Optional[float] = None):
    """HOIPPO on ``env`` (a ``HierarchicalVecEnv``) to ``total`` iterations in ``log_dir``, resuming
    from its last checkpoint, else starting from ``init_checkpoint``'s weights. Returns the runner."""
    cfg = hoi_train_cfg(h, env.latent_b, env.latent_h)
    return run_training(env, cfg, log_dir, total, device, resolved_config, resume, init_checkpoint, budget_s=budget_s)


def policy_env_json(env, h, variant, stage: int, checkpoint: str, results_dir) -> dict:
    """The ``env.json`` of a stage folder: how to rebuild the env (``build_hoi_env`` arguments) and
    the policy network."""
    from dataclasses import asdict

    meta = dict(getattr(env, "meta", {}))
    res = Path(results_dir).resolve()
    if res.is_relative_to(REPO_ROOT.resolve()):     # portable: relative to the repository root
        res = res.relative_to(REPO_ROOT.resolve())
    return {
        "build_hoi_env": {"variant": asdict(variant), "stage": int(stage), "object_name": meta.get("object"),
                          "objects": list(meta.get("objects") or []) or None, "results_dir": str(res)},
        "policy": {"checkpoint": checkpoint, "num_obs": meta.get("num_obs"), "num_actions": env.num_actions,
                   "latent_b": env.latent_b, "latent_h": env.latent_h, "target_slice":
                       [env.latent_b + env.latent_h, env.latent_b + env.latent_h + 6],
                   "actor_hidden": list(h.ppo.actor_hidden_dims), "activation": h.ppo.activation,
                   "obs_normalization": bool(h.ppo.obs_normalization), "obs_group": "policy"},
        "env": {k: v for k, v in meta.items() if k not in ("num_obs",)},
    }


class HOIPolicy(torch.nn.Module):
    """The trained high-level actor (mean only): obs TensorDict (group ``policy``) -> actions
    (N, latent_b + latent_h + 6) = [z_b, z_h, t~_b, t~_h] as ``HierarchicalVecEnv.step`` takes them."""

    def __init__(self, num_obs: int, num_actions: int, hidden, activation: str, obs_normalization: bool):
        super().__init__()
        from rsl_rl.models import MLPModel
        from tensordict import TensorDict

        dummy = TensorDict({"policy": torch.zeros(1, num_obs)}, batch_size=[1])
        self.actor = MLPModel(dummy, {"actor": ["policy"]}, "actor", num_actions, list(hidden), activation,
                              obs_normalization)
        self.requires_grad_(False)
        self.eval()

    @torch.no_grad()
    def forward(self, obs) -> torch.Tensor:
        return self.actor(obs)


def load_hoi_policy(stage_dir, device="cpu") -> tuple[dict, Callable]:
    """Load a trained HOI stage folder (normally ``results/<p>/hoi/<variant>/stage2``), or a stage's
    work folder mid-training (its latest ``model_<it>.pt``).

    Returns ``(env_builder_args, policy)``:

    * ``env_builder_args``: keyword arguments of ``compose.hierarchical_hoi.build_hoi_env`` except
      ``cfg``, ``device`` and ``num_envs``: ``variant`` (a ``VariantConfig``), ``stage``,
      ``object_name`` (the object the policy was trained on, None for several), ``objects`` (the
      train objects) and ``results_dir`` (absolute; stored
      relative to the repository root). To evaluate on
      another split/object pass ``split=`` / ``object_name=`` yourself.
    * ``policy``: a callable (``HOIPolicy``, on ``device``, frozen) mapping the env's observation
      TensorDict to the deterministic high-level action (the actor's mean), e.g.::

          args, policy = load_hoi_policy("results/smoke/hoi/full/stage2", "cpu")
          env = build_hoi_env(cfg, device="cpu", num_envs=4, **args)
          obs = env.get_observations()
          for _ in range(T):
              obs, reward, dones, extras = env.step(policy(obs))

    ``policy.info`` holds the stage's ``env.json``.
    """
    d = Path(stage_dir)
    ej = d / "env.json"
    if not ej.is_file():
        raise FileNotFoundError(f"{ej} missing: train the HOI stage first (snakemake {d})")
    info = read_json(ej)
    p = info["policy"]
    ck = d / "policy.pt"
    if not ck.is_file():   # a work folder mid-training: its newest checkpoint (env.json names the one its run
        ck = latest_checkpoint(d) or d / p["checkpoint"]   # started from)
    if not ck.is_file():
        raise FileNotFoundError(f"{d}: neither policy.pt, {p['checkpoint'] or 'a named checkpoint'} nor any "
                                "model_<it>.pt; retrain the stage")
    pol = HOIPolicy(p["num_obs"], p["num_actions"], p["actor_hidden"], p["activation"], p["obs_normalization"])
    state = torch.load(ck, map_location="cpu", weights_only=False)["actor_state_dict"]
    pol.actor.load_state_dict({k: v for k, v in state.items() if not k.startswith("distribution.")}, strict=True)
    pol = pol.to(device).eval()
    pol.info = info

    args = dict(info["build_hoi_env"])
    args["variant"] = VariantConfig(**args["variant"])
    if not Path(args["results_dir"]).is_absolute():
        args["results_dir"] = str(REPO_ROOT / args["results_dir"])
    return args, pol
