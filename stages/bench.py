#!/usr/bin/env python
"""Benchmark: env steps/s of ``Scene.step`` (PD targets + substeps + contact sensors + NaN guard +
state readout) next to the raw ``SolverMuJoCo.step`` loop of the same model, in the same run.

    PYTHONPATH=src python stages/bench.py --device cuda --worlds 2048 4096 8192
    PYTHONPATH=src python stages/bench.py --device cpu --worlds 4 16 --steps 20

Units: one env step = one policy step of one world (= sim_hz/policy_hz physics substeps); the raw
rate is in the same units (substeps x solver.step per iteration). On CUDA both loops replay a
CUDA graph. Results merge into ``--out`` (default ``reports/bench.json``) under
``sim.<device kind>`` without touching other sections. Needs only newton, warp, mujoco, torch,
trimesh (and pyyaml for the config); the humanoid and object default to
``results/<profile>/{humanoid, objects/<first>}`` and fall back to the stand-in hand + box
(``fullbody_grasp.sim.testing``), which the output then says.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def _parser():
    p = argparse.ArgumentParser(prog="stages/bench.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="smoke", help="config profile (sim constants; default smoke)")
    p.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    p.add_argument("--worlds", type=int, nargs="+", default=[4, 16], help="world counts to measure")
    p.add_argument("--steps", type=int, default=None, help="timed policy steps (default 20 on CPU, 200 on CUDA)")
    p.add_argument("--warmup", type=int, default=None, help="untimed policy steps first (default 3 / 20)")
    p.add_argument("--humanoid", default=None, help="humanoid folder (default results/<profile>/humanoid)")
    p.add_argument("--object", default=None, help="object folder (default results/<profile>/objects/<first>)")
    p.add_argument("--out", default=str(ROOT / "reports" / "bench.json"), help="JSON to merge results into")
    p.add_argument("--per-profile-out", default=None, help="also write this run alone to this path")
    return p


def main(argv=None) -> None:
    import os

    import mujoco
    import newton
    import torch
    import warp as wp

    from fullbody_grasp.config import load_config
    from fullbody_grasp.log import get_logger
    from fullbody_grasp.sim.bench import bench_assets, device_name, measure, merge_write

    torch.set_num_threads(max(1, min(os.cpu_count() or 1, 16)))
    log = get_logger("bench")
    args = _parser().parse_args(argv)
    cfg = load_config(args.profile)
    cuda = args.device.startswith("cuda")
    steps = args.steps or (200 if cuda else 20)
    warmup = args.warmup if args.warmup is not None else (20 if cuda else 3)
    with tempfile.TemporaryDirectory() as td:
        hum, obj, label = bench_assets(cfg, ROOT / "results" / cfg.profile, args.humanoid, args.object, Path(td))
        rows = []
        for w in args.worlds:
            r = measure(cfg, hum, obj, w, args.device, steps, warmup)
            log.info("%d worlds: env %.0f steps/s, raw %.0f steps/s, ratio %.3f", w, r["env_steps_per_s"],
                     r["raw_steps_per_s"], r["ratio_env_to_raw"])
            rows.append(r)
    entry = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "device": args.device,
             "device_name": device_name(args.device), "host_cpus": os.cpu_count(),
             "versions": {"newton": newton.__version__, "warp": wp.__version__, "mujoco": mujoco.__version__,
                          "torch": torch.__version__},
             "sim_hz": cfg.sim.sim_hz, "policy_hz": cfg.sim.policy_hz, "profile": cfg.profile, **label,
             "units": "env step = one policy step of one world (sim_hz/policy_hz physics substeps)",
             "results": rows}
    kind = "cuda" if cuda else "cpu"
    merge_write(Path(args.out), kind, entry)
    if args.per_profile_out:
        merge_write(Path(args.per_profile_out), kind, entry)
    log.info("wrote %s (sim.%s)", args.out, kind)


if __name__ == "__main__":
    main()
