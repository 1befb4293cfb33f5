"""The trained hand-object policy as an ``eval.rollout.EvalEnv`` + policy pair.

``tasks.envs.hoi_env.build_hoi_env`` builds the training environment (random clip, random
approaching frame, noise on references/targets/object, auto-reset). Evaluation needs none of
that: ``HOIEvalEnv.reset_eval`` puts each world in its ``EvalStart`` (T-pose, the clip's first
object and table pose) and sets the episode buffers of the clip without noise: its trajectory
targets, its best hand pose reference (``clip.ref_best``), no target guidance (the policy's own
predicted targets drive the body prior, as at test time), zero initial velocities. Episodes do
not time out; a world that terminates (fall, drop, NaN guard) is auto-reset by the env, so
``done_mask`` tells the rollout to cut that world's sequence at its last state before the reset.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ..tasks.rotations import quat_rotate
from .rollout import EvalStart

NO_TIMEOUT = 2 ** 62


class HOIEvalEnv:
    """``EvalEnv`` over a ``HOIHierarchicalEnv`` (``env.base`` the ``HOIEnv``)."""

    def __init__(self, env):
        self.env, self.base = env, env.base
        self.scene = self.base.scene
        self.base.max_episode_length = NO_TIMEOUT
        self.done_mask = torch.zeros(self.scene.W, dtype=torch.bool, device=self.scene.device)

    def reset_eval(self, starts: list[EvalStart]):
        b, R, dev = self.base, self.base.refs, self.scene.device
        W = self.scene.W
        if len(starts) != W:
            raise ValueError(f"{len(starts)} starts for {W} worlds")
        names = list(R.names)
        missing = [s.clip.name for s in starts if s.clip.name not in names]
        if missing:
            raise ValueError(f"clips {missing[:3]} have no HOI references (each needs >= 3 policy frames, a target "
                             "and a hand pose reference); check the preprocess summary")
        c = torch.tensor([names.index(s.clip.name) for s in starts], device=dev)
        r = torch.tensor([int(s.clip.ref_best) for s in starts], device=dev).clamp(max=R.n_refs[c] - 1)
        t = lambda a: torch.as_tensor(np.stack(a), dtype=torch.float32, device=dev)  # noqa: E731
        obj, tab = t([s.object_pose for s in starts]), t([s.table_pose for s in starts])
        self.scene.reset(root_pose=t([s.root_pose for s in starts]),
                         joint_q=torch.zeros(W, self.scene.num_actions, device=dev), object_pose=obj, table_pose=tab)
        b.x_bar.copy_(R.ref_x[c, r])
        b.q_bar.copy_(R.ref_q[c, r])
        b.c_bar.copy_(R.ref_c[c, r])
        b.root_traj.copy_(R.root_target[c])
        b.wrist_traj.copy_(R.wrist_target[c])
        b.n_tgt.copy_(R.n_targets[c])
        b.tgt_idx.zero_()
        b.clip.copy_(c)
        b.obj_start_z.copy_(obj[:, 2])
        tq = tab[:, 3:7] / tab[:, 3:7].norm(dim=-1, keepdim=True)
        down = quat_rotate(tq, torch.zeros(W, 3, device=dev) - torch.tensor([0.0, 0.0, float(b.table_half[2])], device=dev))
        b.table_centre.copy_(tab[:, :3] + down)
        b.table_quat.copy_(tq)
        b.c_prev.zero_()
        b.grasped.zero_()
        b.guided.zero_()
        b.episode_length_buf.zero_()
        s = self.scene.state()
        b.prev_pos.copy_(s["body_pos"])          # at rest: zero initial velocities
        b.prev_quat.copy_(s["body_quat"])
        th = (s["body_pos"][:, b.bspec.wrist] - s["body_pos"][:, b.bspec.root]).unsqueeze(1)
        b.hist.copy_(th.expand_as(b.hist))
        b._compute_obs(s)
        b._advance_prev(s)
        self.env._obs = b.get_observations()
        self.done_mask.zero_()
        return self.env._obs

    def step_eval(self, actions: torch.Tensor):
        obs, _r, dones, _extras = self.env.step(actions)
        self.done_mask = dones.bool()
        return obs


def hoi_env_and_policy(cfg, root: Path, object_name: str, n_worlds: int, split: str):
    """(HOIEvalEnv, policy) of the variant's trained stage-2 policy (``rl.hoi.load_hoi_policy``:
    the actor's mean, frozen) on ``object_name``'s clips of ``split``
    (``results/<p>/hoi/<variant>/stage2``), the env built by ``build_hoi_env`` as in training."""
    from ..rl.hoi import load_hoi_policy
    from ..tasks.envs.hoi_env import build_hoi_env

    stage2 = Path(root) / "hoi" / cfg.variant.name / "stage2"
    if not stage2.is_dir():
        raise FileNotFoundError(f"{stage2} missing: train the variant first (snakemake {stage2})")
    args, policy = load_hoi_policy(stage2, cfg.run.device)
    if args["variant"].name != cfg.variant.name:
        raise ValueError(f"{stage2} was trained as variant '{args['variant'].name}', not '{cfg.variant.name}'")
    env = build_hoi_env(cfg, args["variant"], root, cfg.run.device, n_worlds, int(args.get("stage", 2)), split=split,
                        object_name=object_name, max_clips=0)
    return HOIEvalEnv(env), policy
