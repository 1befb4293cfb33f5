#!/usr/bin/env python
"""Training throughput next to the raw solver, in the same run (issue 19): for each finished
full-humanoid training stage of a profile (body prior, HOI stage 1 and 2 of a variant), its
env-steps/s of the whole loop (collection + update, from its summary.json) and the raw solver's
policy-steps/s of the same scene at the same world count, measured now on the same device.

    PYTHONPATH=src python stages/bench_training.py --profile gpu --device cuda --variant full

Merges ``training.<cuda|cpu>`` into ``--out`` (default reports/bench.json): one entry per stage with
both rates, their ratio, the card's name and the sim settings used.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def _parser():
    p = argparse.ArgumentParser(prog="stages/bench_training.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="gpu")
    p.add_argument("--device", default="cuda")
    p.add_argument("--variant", default="full", help="HOI variant whose stages are measured")
    p.add_argument("--steps", type=int, default=100, help="timed raw-solver policy steps")
    p.add_argument("--out", default=str(ROOT / "reports" / "bench.json"))
    return p


def main(argv=None) -> None:
    from fullbody_grasp.config import load_config
    from fullbody_grasp.log import get_logger
    from fullbody_grasp.sim.bench import bench_assets, device_name, measure

    log = get_logger("bench_training")
    args = _parser().parse_args(argv)
    cfg = load_config(args.profile)
    res = ROOT / "results" / cfg.profile
    stages = {"train_body_prior": res / "priors" / "body",
              "train_hoi_stage1": res / "hoi" / args.variant / "stage1",
              "train_hoi_stage2": res / "hoi" / args.variant / "stage2"}
    entry = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
             "device": args.device, "device_name": device_name(args.device), "profile": cfg.profile,
             "sim_settings": {k: getattr(cfg.sim, k) for k in ("cone", "impratio", "nconmax", "solver_iterations",
                                                               "ls_iterations", "tolerance", "body_self_collision")},
             "units": "env step = one policy step of one world", "stages": {}}
    import tempfile

    with tempfile.TemporaryDirectory() as td:
        hum, obj, label = bench_assets(cfg, res, None, None, Path(td))
        raw_cache = {}
        for name, d in stages.items():
            f = d / "summary.json"
            if not f.exists():
                log.warning("%s: no %s (stage not run): skipped", name, f)
                continue
            s = json.loads(f.read_text())
            n = int(s["num_envs"])
            if n not in raw_cache:
                raw_cache[n] = measure(cfg, hum, obj, n, args.device, args.steps, 20)
            raw = raw_cache[n]["raw_steps_per_s"]
            rate = float(s["env_steps_per_s"])
            entry["stages"][name] = {"num_envs": n, "env_steps_per_s_training": round(rate, 1),
                                     "raw_solver_steps_per_s": raw, "ratio_training_to_raw": round(rate / raw, 4),
                                     "iterations_timed": s.get("iterations_this_run"), "summary": str(f.relative_to(ROOT))}
            log.info("%s: training %.0f, raw %.0f env-steps/s (%.2f)", name, rate, raw, rate / raw)
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data.setdefault("training", {})["cuda" if args.device.startswith("cuda") else "cpu"] = entry
    out.write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps(entry, indent=2))


if __name__ == "__main__":
    main()
