#!/usr/bin/env python3
"""The skill of a prior in the campaign's store, measured at home (issue 22, 2026-12-25).

Runs the evaluation a campaign call runs after training (``eval.priors.evaluate_hand`` /
``evaluate_body``, the profile's ``prior_eval`` scale, held-out seed) on the compact checkpoint in
``--store`` (a folder of ``models/gpu``), on the CPU or a GPU, and writes ``<out>.json`` with the
checkpoint's iteration, env-steps and data beside the metrics:

    python scripts/eval_store_prior.py --store models/gpu/hand --results results/gpu \\
        --out reports/gpu/campaign/hand_skill_run3_it500_cpu

Use it to add a metric to checkpoints that were measured before the metric existed (a GPU call
measures the new one from then on); the numbers are the evaluation's, not re-tuned.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--store", required=True, help="a compact checkpoint folder, e.g. models/gpu/hand")
    ap.add_argument("--results", required=True, help="the data the evaluation reads (humanoid/, objects/, preprocessed/)")
    ap.add_argument("--profile", default="gpu")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", required=True, help="output path without suffix (.json is written)")
    args = ap.parse_args(argv)
    import torch

    from fullbody_grasp.config import load_config
    from fullbody_grasp.eval.priors import evaluate_body, evaluate_hand
    from fullbody_grasp.rl.compact import import_frozen, read_meta

    store = Path(args.store)
    if not (store / "meta.json").is_file():
        print(f"{store}/meta.json missing: --store is a folder of the campaign's store (models/gpu/<stage>)",
              file=sys.stderr)
        return 2
    meta = read_meta(store)
    kind = (meta.get("env") or {}).get("kind") or meta.get("stage")
    if kind not in ("hand", "body"):
        print(f"{store}: a {kind!r} checkpoint; this measures the hand and body priors", file=sys.stderr)
        return 2
    torch.set_num_threads(2)
    cfg = load_config(args.profile, overrides=[f"run.device={args.device}"])
    t0 = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        import_frozen(store, Path(tmp) / kind)
        fn = evaluate_hand if kind == "hand" else evaluate_body
        metrics, _ = fn(cfg, Path(args.results), args.device, Path(tmp) / kind)
    rec = {"store": str(store), "stage": kind, "iteration": int(meta["iteration"]),
           "cumulative_env_steps": (meta.get("cumulative") or {}).get("env_steps"),
           "trained_on": meta.get("data_note"), "results": args.results, "profile": args.profile,
           "device": args.device, "eval_s": round(time.time() - t0, 1),
           "written_by": "python scripts/eval_store_prior.py", "metrics": metrics}
    out = Path(args.out).with_suffix(".json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rec, indent=1) + "\n")
    print(json.dumps(rec, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
