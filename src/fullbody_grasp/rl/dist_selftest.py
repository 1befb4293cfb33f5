"""Multi-process check of ASE's gradient averaging, run under torchrun.

    torchrun --nproc_per_node 2 -m fullbody_grasp.rl.dist_selftest --out DIR [--device cpu|cuda]

Every rank trains the toy env with its own seed (different data, different gradients) for a few
iterations through rsl-rl's distributed path (CPU: gloo via ``ASERunner``; GPU: rsl-rl's NCCL
with device cuda:LOCAL_RANK) and writes the flattened actor, critic and discriminator-encoder
parameters to DIR/rank<k>.pt; identical files across ranks show that every network's gradients
were averaged.
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

import torch

from ..config import load_config, replace
from .train import rsl_train_cfg


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="folder for rank<k>.pt parameter dumps")
    ap.add_argument("--device", default="cpu", help="cpu (gloo) or cuda (NCCL, one GPU per rank)")
    ap.add_argument("--iterations", type=int, default=2)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    from .runner import ASERunner  # lazy: pulls rsl_rl only when called
    from .toy_env import CircleToyEnv

    rank = int(os.environ.get("RANK", "0"))
    device = args.device if args.device == "cpu" else f"cuda:{int(os.environ.get('LOCAL_RANK', '0'))}"
    torch.manual_seed(100 + rank)
    p = replace(load_config("smoke").hand_prior, actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32],
                            disc_hidden=[32, 16], latent_dim=4, learning_rate=1e-3, init_std=0.1,
                            num_mini_batches=2, num_learning_epochs=2, demo_buffer_size=2048,
                            replay_buffer_size=2048)
    env = CircleToyEnv(num_envs=32, seed=rank, device=device)
    runner = ASERunner(env, rsl_train_cfg(p), log_dir=None, device=device)
    alg = runner.alg
    before = torch.cat([t.detach().flatten().cpu() for t in alg.disc.parameters()])
    runner.learn(args.iterations)
    flat = {name: torch.cat([t.detach().flatten().cpu() for t in m.parameters()])
            for name, m in (("actor", alg.actor), ("critic", alg.critic), ("disc", alg.disc))}
    flat["disc_before"] = before
    Path(args.out).mkdir(parents=True, exist_ok=True)
    torch.save(flat, Path(args.out) / f"rank{rank}.pt")
    if torch.distributed.is_initialized():
        torch.distributed.barrier()
        torch.distributed.destroy_process_group()


if __name__ == "__main__":
    main()
