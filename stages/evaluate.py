#!/usr/bin/env python
"""Stage evaluate: our policy (one ablation variant) on one test split, Tab. 1/3/4/5 numbers.

Every test clip of ``--split`` is one world: the humanoid starts in the T-pose at the clip's first
root position and heading, the object and table as in the clip; the variant's trained stage-2
hand-object policy follows the clip's trajectory for the clip's length (``eval.rollout``). The
recorded states become SMPL-X parameters (``humanoid.mapping``), are Gaussian-smoothed and scored
with the same code as the ground truth and the baselines; the unsmoothed scores are kept for
Tab. 4. Success and ``gd_sim`` are measured in the simulator.

Writes ``results/<p>/eval/<variant>/<split>/``: ``metrics.json`` (layout:
``fullbody_grasp.eval.results``), ``per_clip.json``, ``rollouts.npz`` (states and SMPL-X joints
for the report's videos) and ``provenance.json``. ``--policy tpose`` replaces the trained policy
by a PD hold of the T-pose (a plumbing check, written to ``eval/tpose_hold/<split>/``, never read
by the tables). The rollout and scoring live in ``fullbody_grasp.eval.policy_eval`` (shared with the
training campaign's skill measurement).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402

NAME = "evaluate"
STUB_METHOD = "tpose_hold"


def _own_args(p):
    p.add_argument("--policy", default="trained", choices=["trained", "tpose"],
                   help="'trained': the variant's stage-2 HOI policy; 'tpose': PD hold of the T-pose (check only)")


def parse(argv=None):
    return parse_stage_args(NAME, argv, variants=True, splits=True, add_args=_own_args)


def _creep_summary(creep: list) -> dict:
    """Mean/max in-hand creep rate (mm/s) over the clips whose object was held for >= 1 s."""
    v = [c for c in creep if c is not None]
    return {"rate_mm_s_mean": float(sum(v) / len(v)) if v else None, "rate_mm_s_max": max(v) if v else None,
            "clips_held_1s": len(v), "clips": len(creep),
            "definition": "slope of the object's displacement in the simulated wrist frame over its longest held run"}


def main(argv=None) -> None:
    import numpy as np
    import torch

    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.hold import eval_sim_cfg
    from fullbody_grasp.eval.policy_eval import evaluate_clips, split_clips
    from fullbody_grasp.eval.sequence import per_sequence_table

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    clips = split_clips(cfg, root, args.split)
    cfg = eval_sim_cfg(cfg)   # contact capacity for a fallen humanoid (eval.nconmax)
    res = evaluate_clips(cfg, root, clips, args.policy, args.split, log)
    source = ", ".join(sorted({c.data_source for c in clips}))
    method = "ours" if args.policy == "trained" else STUB_METHOD
    variant = cfg.variant.name
    out_name = variant if args.policy == "trained" else STUB_METHOD
    doc = results.metrics_doc(method, args.split, cfg.profile, source, res["phases"], variant=variant,
                              phases_unsmoothed=res["phases_unsmoothed"], per_object=res["per_object"],
                              n_clips=len(clips), policy=args.policy,
                              success_protocol="object held in the policy rollout: the contact sensor reports "
                                               "hand-object contact and no object-table/object-floor contact for "
                                               f"{cfg.eval.success_hold_seconds} s consecutive",
                              contact_overflow=res["contact_overflow"],
                              smoothing_sigma_frames=cfg.eval.smoothing_sigma_frames,
                              in_hand_creep=_creep_summary(res["creep"]))
    out = results.ours_path(root / "eval", out_name, args.split).parent
    with atomic_dir(out) as tmp:
        write_json(tmp / "metrics.json", doc)
        write_json(tmp / "per_clip.json", per_sequence_table(res["seqs"], res["scored"]))
        np.savez_compressed(tmp / "rollouts.npz", profile=cfg.profile, data_source=source, method=method,
                            variant=variant, split=args.split, **res["rollouts"])
        write_json(tmp / "provenance.json", provenance(cfg, NAME, source, split=args.split, policy=args.policy))
    log.info("%s/%s (%s): approaching %s; manipulation %s", out_name, args.split, args.policy,
             {k: v for k, v in res["phases"]["approaching"].items() if v is not None},
             {k: v for k, v in res["phases"]["manipulation"].items() if v is not None})


if __name__ == "__main__":
    run_stage(main, NAME)
