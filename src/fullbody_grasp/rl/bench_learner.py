"""Time ASE's learner (rollout bookkeeping + PPO + discriminator/encoder update) at a given scale.

    python -m fullbody_grasp.rl.bench_learner --profile gpu --num-envs 8192 --iterations 3 --out bench.json

Uses ``ShapeEnv`` (features of the body prior's sizes, negligible env cost) and the prior's
config (paper networks: actor/critic [1024, 1024, 512, 512], disc/enc [1024, 1024, 512]), so the
numbers say what training costs apart from the simulator.
"""
from __future__ import annotations

import argparse
import json
import time

import torch

from ..config import load_config, replace
from .train import rsl_train_cfg


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", default="gpu")
    ap.add_argument("--num-envs", type=int, nargs="+", default=[4096, 8192])
    ap.add_argument("--iterations", type=int, default=3)
    ap.add_argument("--obs-dim", type=int, default=370, help="phi_b (364) + targets (6)")
    ap.add_argument("--actions", type=int, default=57)
    ap.add_argument("--disc-obs-dim", type=int, default=548, help="2 x phi_b^D")
    ap.add_argument("--mini-batch", type=int, default=16384, help="samples per minibatch (ASE 16384)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    from .runner import ASERunner  # lazy: pulls rsl_rl only when called
    from .toy_env import ShapeEnv

    device = "cuda" if torch.cuda.is_available() else "cpu"
    results = []
    for n in args.num_envs:
        p = load_config(args.profile, overrides=[f"run.device={device}"]).body_prior
        p = replace(p, num_envs=n, num_mini_batches=max(1, n * p.ppo.num_steps_per_env // args.mini_batch))
        env = ShapeEnv(n, args.obs_dim, args.actions, args.disc_obs_dim, device=device)
        runner = ASERunner(env, rsl_train_cfg(p), log_dir=None, device=device)
        runner.learn(1)  # warm-up (allocations, cuBLAS heuristics)
        if device == "cuda":
            torch.cuda.synchronize()
        t = time.time()
        runner.learn(args.iterations)
        if device == "cuda":
            torch.cuda.synchronize()
        dt = (time.time() - t) / args.iterations
        samples = n * p.ppo.num_steps_per_env
        results.append({"num_envs": n, "samples_per_iter": samples, "s_per_iter": round(dt, 3),
                        "learner_env_steps_per_s": round(samples / dt), "num_mini_batches": p.ppo.num_mini_batches,
                        "epochs": p.ppo.num_learning_epochs, "device": torch.cuda.get_device_name() if device == "cuda" else "cpu"})
        print(json.dumps(results[-1]), flush=True)
        del runner, env
        if device == "cuda":
            torch.cuda.empty_cache()
    if args.out:   # merged into the file under learner.<cpu|cuda>, other sections kept
        from pathlib import Path

        path = Path(args.out)
        data = json.loads(path.read_text()) if path.exists() else {}
        data.setdefault("learner", {})["cuda" if device == "cuda" else "cpu"] = {
            "what": "ASE learner only (PPO + discriminator/encoder updates, rollout bookkeeping) on ShapeEnv: "
                    "no simulator; body-prior sizes", "profile": args.profile, "results": results}
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__":
    main()
