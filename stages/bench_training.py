#!/usr/bin/env python
"""Training throughput next to the raw solver, in the same run (issues 19, 25): for each
full-humanoid training stage of a profile (body prior, HOI stage 1 and 2 of a variant), the
env-steps/s of the whole training loop (collection + update) and the raw solver's policy-steps/s of
the same scene at the same world count, measured now on the same device.

    PYTHONPATH=src python stages/bench_training.py --profile gpu --device cuda --variant full --timed 5 --levers off all
    PYTHONPATH=src python stages/bench_training.py --profile smoke --device cpu --timed 1 --num-envs 8   # smoke of the code path

Two sources per stage: ``from_summary`` (the finished stage's summary.json: its whole run) and,
with ``--timed N``, ``timed``: the stage's env and rsl-rl runner built here (``build_prior_env`` /
``build_hoi_env``, the HOI stages on the trained priors), one warm-up iteration, then N timed
iterations, once per lever set of ``--levers`` (``off`` = today's defaults; ``all`` = every
issue-25 lever of ``rl.perf``; or one lever by name). Merges ``training.<cuda|cpu>`` into
``--out`` (default reports/bench.json): every rate, the ratio to the raw solver, the card's name,
the sim settings, the lever settings and the date.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

# lever set -> (ppo overrides for every section, hoi overrides)
_ALL_PPO = {"fused_adam": True, "defer_loss_reads": True, "use_mixed_precision": True}
LEVERS = {
    "off": ({}, {}),
    "all": (_ALL_PPO, {"batched_frozen_nets": True}),
    "all_fp32": ({"fused_adam": True, "defer_loss_reads": True}, {"batched_frozen_nets": True}),
    "fused_adam": ({"fused_adam": True}, {}),
    "defer_loss_reads": ({"defer_loss_reads": True}, {}),
    "bf16": ({"use_mixed_precision": True}, {}),
    "batched_frozen_nets": ({}, {"batched_frozen_nets": True}),
}
STAGES = ("train_body_prior", "train_hoi_stage1", "train_hoi_stage2")


def _parser():
    p = argparse.ArgumentParser(prog="stages/bench_training.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="gpu")
    p.add_argument("--device", default="cuda")
    p.add_argument("--variant", default="full", help="HOI variant whose stages are measured")
    p.add_argument("--steps", type=int, default=100, help="timed raw-solver policy steps")
    p.add_argument("--stages", nargs="+", default=list(STAGES), choices=STAGES, metavar="STAGE",
                   help=f"stages to measure (default all: {', '.join(STAGES)})")
    p.add_argument("--timed", type=int, default=0,
                   help="also build each stage's env + runner here and time N training iterations per lever set "
                        "(after one warm-up iteration); 0 = only the finished stages' summary.json")
    p.add_argument("--levers", nargs="+", default=["off", "all"], choices=list(LEVERS), metavar="LEVERS",
                   help=f"lever sets for --timed (default: off all; choices {', '.join(LEVERS)})")
    p.add_argument("--num-envs", type=int, default=None, help="worlds for --timed (default: the stage's num_envs)")
    p.add_argument("--out", default=str(ROOT / "reports" / "bench.json"))
    return p


def lever_cfg(cfg, name: str):
    """``cfg`` with lever set ``name`` applied to every prior's and the HOI policy's ppo (and hoi)."""
    from fullbody_grasp.config import replace

    ppo, hoi = LEVERS[name]
    out = cfg
    for sec in ("hand_prior", "body_prior", "fullbody_prior", "hoi"):
        if hasattr(out, sec) and ppo:
            s = getattr(out, sec)
            out = replace(out, **{sec: replace(s, ppo=replace(s.ppo, **ppo))})
    if hoi:
        out = replace(out, hoi=replace(out.hoi, **hoi))
    return out


def _sync(device: str) -> None:
    import torch

    if device.startswith("cuda"):
        torch.cuda.synchronize()


def time_stage(cfg, stage: str, variant: str, device: str, num_envs: int | None, iterations: int, log) -> dict:
    """Build ``stage``'s env and runner as the stage does (no checkpoints), one warm-up iteration,
    then ``iterations`` timed: env-steps/s of the whole loop and the scene it ran on."""
    import torch

    from fullbody_grasp.compose.hierarchical_hoi import pick_object_dir
    from fullbody_grasp.rl.runner import ASERunner

    torch.manual_seed(cfg.run.seed)
    res = ROOT / "results" / cfg.profile
    if stage == "train_body_prior":
        from fullbody_grasp.rl.train import rsl_train_cfg
        from fullbody_grasp.tasks.envs import build_prior_env

        p = cfg.body_prior
        n = num_envs or p.num_envs
        env = build_prior_env("body", cfg, res / "humanoid", pick_object_dir(res / "objects"), res / "preprocessed",
                              device, n)
        train_cfg, T = rsl_train_cfg(p), p.ppo.num_steps_per_env
    else:
        from fullbody_grasp.rl.train import hoi_train_cfg
        from fullbody_grasp.compose.hierarchical_hoi import build_hoi_env

        h = cfg.hoi
        n = num_envs or h.num_envs
        env = build_hoi_env(cfg, variant, res, device, n, 1 if stage.endswith("1") else 2)
        train_cfg, T = hoi_train_cfg(h, env.latent_b, env.latent_h), h.ppo.num_steps_per_env
    runner = ASERunner(env, train_cfg, log_dir=None, device=device)
    runner.learn(1)
    _sync(device)
    t0 = time.perf_counter()
    runner.learn(iterations)
    _sync(device)
    wall = time.perf_counter() - t0
    scene = env.scene if hasattr(env, "scene") else env.base.scene
    row = {"num_envs": n, "iterations_timed": iterations, "wall_s": round(wall, 2),
           "env_steps_per_s": round(iterations * n * T / wall, 1), "nan_resets": scene.nan_count,
           "overflow_worlds": scene.check_overflow(), "humanoid": scene.info.mjcf,
           "object": str(scene.info.object_dirs[0]) if scene.info.object_dirs else None}
    del runner, env
    return row


def main(argv=None) -> None:
    from fullbody_grasp.config import load_config
    from fullbody_grasp.log import get_logger
    from fullbody_grasp.sim.bench import bench_assets, device_name, measure

    log = get_logger("bench_training")
    args = _parser().parse_args(argv)
    cfg = load_config(args.profile)
    res = ROOT / "results" / cfg.profile
    folders = {"train_body_prior": res / "priors" / "body",
               "train_hoi_stage1": res / "hoi" / args.variant / "stage1",
               "train_hoi_stage2": res / "hoi" / args.variant / "stage2"}
    entry = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
             "device": args.device, "device_name": device_name(args.device), "profile": cfg.profile,
             "variant": args.variant,
             "sim_settings": {k: getattr(cfg.sim, k) for k in ("cone", "impratio", "nconmax", "njmax", "solver_iterations",
                                                               "ls_iterations", "tolerance", "body_self_collision",
                                                               "max_hull_vertices", "contact_margin")},
             "lever_sets": {k: {"ppo": LEVERS[k][0], "hoi": LEVERS[k][1]} for k in args.levers} if args.timed else {},
             "units": "env step = one policy step of one world", "stages": {}}
    if not args.device.startswith("cuda"):
        entry["note"] = "CPU: a smoke run of the code path, not a result"

    raw_cache = {}

    def raw_rate(n, scene_files):
        key = (n, scene_files)
        if key not in raw_cache:
            hum, obj = scene_files
            raw_cache[key] = measure(cfg, Path(hum).parent if Path(hum).is_file() else hum, obj, n, args.device,
                                     args.steps, 20 if args.device.startswith("cuda") else 3)["raw_steps_per_s"]
        return raw_cache[key]

    from fullbody_grasp.compose.hierarchical_hoi import pick_object_dir

    default_scene = (str(res / "humanoid"), str(pick_object_dir(res / "objects"))) if (res / "objects").is_dir() else None
    for name in args.stages:
        st = {}
        f = folders[name] / "summary.json"
        if f.exists() and default_scene:
            s = json.loads(f.read_text())
            n = int(s["num_envs"])
            raw = raw_rate(n, default_scene)
            rate = float(s["env_steps_per_s"]) if s.get("env_steps_per_s") else None
            st["from_summary"] = {"num_envs": n, "env_steps_per_s_training": rate, "raw_solver_steps_per_s": raw,
                                  "ratio_training_to_raw": round(rate / raw, 4) if rate else None,
                                  "iterations_timed": s.get("iterations_this_run"), "summary": str(f.relative_to(ROOT))}
            log.info("%s (summary): training %s, raw %.0f env-steps/s", name, rate, raw)
        else:
            log.warning("%s: no %s (stage not run): summary rate skipped", name, f)
        if args.timed:
            st["timed"] = {}
            for lv in args.levers:
                try:
                    row = time_stage(lever_cfg(cfg, lv), name, args.variant, args.device, args.num_envs, args.timed, log)
                except FileNotFoundError as e:     # e.g. HOI stages without trained priors
                    log.warning("%s: not timed (%s)", name, e)
                    st["timed"][lv] = {"error": str(e)}
                    break
                hum = row["humanoid"]
                raw = raw_rate(row["num_envs"], (str(Path(hum).parent), row["object"] or default_scene[1]))
                row.update(raw_solver_steps_per_s=raw, ratio_training_to_raw=round(row["env_steps_per_s"] / raw, 4))
                st["timed"][lv] = row
                log.info("%s levers %s: training %.0f, raw %.0f env-steps/s (%.2f)", name, lv,
                         row["env_steps_per_s"], raw, row["ratio_training_to_raw"])
        if st:
            entry["stages"][name] = st
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data.setdefault("training", {})["cuda" if args.device.startswith("cuda") else "cpu"] = entry
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps(entry, indent=2))


if __name__ == "__main__":
    main()
