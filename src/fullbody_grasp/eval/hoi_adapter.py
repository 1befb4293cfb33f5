"""The trained hand-object policy as an ``eval.rollout.EvalEnv`` + policy pair.

``compose.hierarchical_hoi.build_hoi_env`` builds the training environment (random clip, random
approaching frame, noise on references/targets/object, auto-reset). Evaluation needs none of
that: ``HOIEvalEnv.reset_eval`` puts each world in its ``EvalStart`` (T-pose, the clip's first
object and table pose) through the env's public ``reset(clip=, ref=, noise=False, start=,
guided=False)``: the clip's trajectory targets and its best hand pose reference
(``clip.ref_best``) without noise, guidance off (the body prior gets the clip's trajectory
targets), zero initial velocities. Episodes do
not time out; a world that terminates (fall, drop, NaN guard) is auto-reset by the env, so
``done_mask`` tells the rollout to cut that world's sequence at its last state before the reset.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import torch

from .rollout import EvalStart
from ..rl.hoi_training import load_hoi_policy

class HOIEvalEnv:
    """``EvalEnv`` over a ``HOIHierarchicalEnv`` (``env.base`` the ``HOIEnv``), through the env's
    public API only (``reset``, ``set_time_limit``, ``step``, ``refs``, ``scene``)."""

    def __init__(self, env):
        self.env, self.base = env, env.base
        self.scene = self.base.scene
        self.base.set_time_limit(None)
        self.done_mask = torch.zeros(self.scene.W, dtype=torch.bool, device=self.scene.device)

    def reset_eval(self, starts: list[EvalStart]):
        R, dev = self.base.refs, self.scene.device
        W = self.scene.W
        if len(starts) != W:
            raise ValueError(f"{len(starts)} starts for {W} worlds")
        names = list(R.names)
        missing = [s.clip.name for s in starts if s.clip.name not in names]
        if missing:
            raise ValueError(f"clips {missing[:3]} have no HOI references (each needs >= 3 policy frames, a target "
                             "and a hand pose reference); check the preprocess summary")
        c = torch.tensor([names.index(s.clip.name) for s in starts], device=dev)
        r = torch.tensor([int(s.clip.ref_best) for s in starts], device=dev)
        t = lambda a: torch.as_tensor(np.stack(a), dtype=torch.float32, device=dev)  # noqa: E731
        start = {"root_pose": t([s.root_pose for s in starts]),
                 "joint_q": torch.zeros(W, self.scene.num_actions, device=dev),
                 "object_pose": t([s.object_pose for s in starts]), "table_pose": t([s.table_pose for s in starts])}
        obs = self.env.reset(None, clip=c, ref=r, noise=False, start=start, guided=False)
        self.done_mask.zero_()
        return obs

    def step_eval(self, actions: torch.Tensor):
        obs, _r, dones, _extras = self.env.step(actions)
        self.done_mask = dones.bool()
        return obs


def hoi_env_and_policy(cfg, root: Path, object_name: str, n_worlds: int, split: str,
                       policy_dir: Optional[Path] = None, env_stage: Optional[int] = None):
    """(HOIEvalEnv, policy) of a trained HOI policy (``rl.hoi_training.load_hoi_policy``: the actor's
    mean, frozen) on ``object_name``'s clips of ``split``, the env built by ``build_hoi_env`` as in
    training. ``policy_dir``: the variant's stage 2 (``results/<p>/hoi/<variant>/stage2``) unless
    given (a stage folder or its work folder). ``env_stage``: the env of the stage the policy was
    trained in unless given (2: the object free, the tested task)."""
    from ..compose.hierarchical_hoi import build_hoi_env  # lazy: pulls rsl_rl only when called

    stage_dir = Path(policy_dir) if policy_dir is not None else Path(root) / "hoi" / cfg.variant.name / "stage2"
    if not stage_dir.is_dir():
        raise FileNotFoundError(f"{stage_dir} missing: train the variant first (snakemake {stage_dir})")
    args, policy = load_hoi_policy(stage_dir, cfg.run.device)
    if args["variant"].name != cfg.variant.name:
        raise ValueError(f"{stage_dir} was trained as variant '{args['variant'].name}', not '{cfg.variant.name}'")
    stage = int(env_stage if env_stage is not None else args.get("stage", 2))
    env = build_hoi_env(cfg, args["variant"], root, cfg.run.device, n_worlds, stage, split=split,
                        object_name=object_name, max_clips=0)
    return HOIEvalEnv(env), policy
