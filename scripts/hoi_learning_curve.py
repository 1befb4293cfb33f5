#!/usr/bin/env python
"""Learning curve of the hand-object policy on the learning-evidence rig of tests/tasks/test_hoi_learning.py
(issue 24): HOI stage 1 with base.yaml's HOI PPO settings (lr 2e-5, fixed schedule, gamma 0.99,
[1024, 512, 256], ...), only the world count, iteration count and episode length scaled; from the
evaluation's start (T-pose at rest). After every ``--chunk`` iterations: the deterministic policy's
wrist-to-grasp-reference distance (mean over the last third of an episode, every world). Writes
``--out`` (JSON, rewritten after every point, so a cut run keeps what it measured) and a PNG beside it.

    PYTHONPATH=src python scripts/hoi_learning_curve.py --seeds 0 1 --iters 12 --chunk 3
    PYTHONPATH=src python scripts/hoi_learning_curve.py --lr 3e-4 --out reports/learning/hoi_lr3e-4.json
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src"), str(ROOT / "tests"), str(ROOT / "tests" / "tasks")]


def plot(doc: dict, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for run in doc["runs"]:
        it = [p["iteration"] for p in run["curve"]]
        d = [p["wrist_to_reference_m"] for p in run["curve"]]
        ax.plot(it, d, "o-", label=f"seed {run['seed']}, lr {run['learning_rate']:g}")
    ax.axhline(doc["target_m"], color="k", ls="--", lw=1, label=f"target {doc['target_m']} m")
    ax.set_xlabel("PPO iteration (%d worlds x %d steps)" % (doc["worlds"], doc["steps_per_env"]))
    ax.set_ylabel("wrist to grasp reference (m)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.set_title("HOI stage 1, learning-evidence rig (synthetic SMPL-X, CPU)", fontsize=9)
    fig.tight_layout()
    fig.savefig(png, dpi=100, metadata={"Software": None})
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="scripts/hoi_learning_curve.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--iters", type=int, default=12, help="PPO iterations per seed")
    ap.add_argument("--chunk", type=int, default=3, help="iterations between two measurements")
    ap.add_argument("--worlds", type=int, default=None, help="worlds (default: the test's)")
    ap.add_argument("--lr", type=float, default=None, help="override hoi.ppo.learning_rate (default: configured)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "learning" / "hoi_configured_optimizer.json"))
    a = ap.parse_args(argv)
    import torch

    import test_hoi_learning as T
    from fullbody_grasp.sim.bench import device_name

    torch.set_num_threads(1)
    worlds = a.worlds or T.WORLDS
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"what": "tests/tasks/test_hoi_learning.py rig: HOI stage 1 (object pinned), the humanoid built from the "
                   "synthetic SMPL-X model with its pelvis welded, T-pose start at rest, test priors (z_b's "
                   "first latent drives right_shoulder_z); distance = deterministic policy's wrist to the grasp "
                   "reference's wrist, mean over the last third of an episode and every world",
           "profile": "smoke (+ variant full); HOI PPO settings of configs/base.yaml except where 'overrides' says",
           "data": "synthetic SMPL-X model written by the rig (no dataset)",
           "machine": f"{device_name('cpu')} ({os.cpu_count()} cores, shared with other processes)",
           "target_m": 0.08, "worlds": worlds, "episode_s": T.EPISODE_S, "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        rig = T.build_rig(Path(tmp) / "rig")
        for seed in a.seeds:
            env, cfg = T.build_env(rig, seed, worlds=worlds, learning_rate=a.lr)
            h = cfg.hoi.ppo
            doc.update(steps_per_env=h.num_steps_per_env)
            run = {"seed": seed, "learning_rate": h.learning_rate, "schedule": h.schedule, "gamma": h.gamma,
                   "actor_hidden_dims": list(h.actor_hidden_dims), "critic_hidden_dims": list(h.critic_hidden_dims),
                   "num_learning_epochs": h.num_learning_epochs, "num_mini_batches": h.num_mini_batches,
                   "init_std": h.init_std, "overrides": {"learning_rate": a.lr} if a.lr is not None else {},
                   "samples_per_iteration": worlds * h.num_steps_per_env, "curve": [],
                   "measured_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M")}
            doc["runs"].append(run)

            def save(curve, run=run):
                run["curve"] = [{"iteration": i, "wrist_to_reference_m": round(v, 4), "wall_s": round(w, 1)}
                                for i, v, w in curve]
                out.write_text(json.dumps(doc, indent=1) + "\n")

            T.learning_curve(env, cfg, Path(tmp) / f"s1_seed{seed}", seed, a.iters, a.chunk, on_point=save)
            plot(doc, out.with_suffix(".png"))
    print(f"wrote {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
