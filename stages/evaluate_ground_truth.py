#!/usr/bin/env python
"""Stage evaluate_ground_truth: Tab. 1's ground-truth rows, the test clips scored as data.

Reads ``results/<p>/body_model/`` (SMPL-X), ``results/<p>/preprocessed/`` (test clips) and
``results/<p>/dataset/`` (object meshes); writes ``results/<p>/eval/ground_truth/<split>/`` with
``metrics.json`` (layout: ``fullbody_grasp.eval.results``), ``per_clip.json`` and
``provenance.json``. Success: the grasp frame (approaching) and the last frame (manipulation)
held with PD for 0.5 s in the simulator (``eval.hold``, docs/decisions.md "Ground-truth hold")
without a table (needs ``results/<p>/{humanoid,objects}``; ``--no-success`` skips it); TTR does
not apply to the ground truth.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.log import get_logger, progress  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402

NAME = "evaluate_ground_truth"


def _own_args(p):
    p.add_argument("--no-success", action="store_true",
                   help="skip the simulator PD-hold success test (success reads '--')")


def parse(argv=None):
    return parse_stage_args(NAME, argv, variants=False, splits=True, add_args=_own_args)


def main(argv=None) -> None:
    import torch

    from fullbody_grasp.bodymodel.model import create_body_model
    from fullbody_grasp.data.preprocess_io import load_clips
    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.ground_truth import at_policy_rate, ground_truth_sequence, hold_items, load_object_mesh
    from fullbody_grasp.eval.hold import kinematic_success
    from fullbody_grasp.eval.phases import PHASES
    from fullbody_grasp.eval.score import aggregate
    from fullbody_grasp.eval.hand import hand_mesh_from_weights
    from fullbody_grasp.eval.sequence import per_sequence_table, summarise

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    clips = load_clips(root / "preprocessed", args.split, cfg.eval.max_test_clips or None)
    if not clips:
        raise ValueError(f"split '{args.split}' of {root / 'preprocessed'} has no clips; check the preprocess summary")
    model = create_body_model(root / "body_model", batch_size=1)
    hand = hand_mesh_from_weights(model.lbs_weights.numpy(), model.faces.astype("int64"), cfg.eval.hand_joint_ids)
    meshes = {}
    seqs = []
    for c in clips:
        if c.object_name not in meshes:
            meshes[c.object_name] = load_object_mesh(root / "dataset", c.object_name)
        seqs.append(ground_truth_sequence(c, model, hand, *meshes[c.object_name], cfg.sim.policy_hz))
    _, _, scored = summarise(seqs, cfg.eval, progress=lambda xs: progress(xs, desc=f"GT {args.split}"))
    protocol = ("grasp frame (%s) / last frame held with PD for %.1f s in the simulator, no table, root free, "
                "finger targets closed %.2f rad" % (cfg.eval.hold_grasp_frame, cfg.eval.success_hold_seconds,
                                                    cfg.eval.hold_close_offset_rad))
    if args.no_success:
        protocol = "not computed (--no-success)"
    else:   # success: the simulator holds each phase's last frame (supp. Metric details)
        items = [(k, ph, it) for k, (c, sc) in enumerate(zip(clips, scored))
                 for ph, it in hold_items(at_policy_rate(c, cfg.sim.policy_hz), sc, cfg.eval.hold_grasp_frame)]
        ok = kinematic_success(cfg, root / "humanoid", root / "objects", [it for _, _, it in items], cfg.run.device)
        for (k, ph, _), s in zip(items, ok):
            scored[k][ph]["success"] = s
    phases = {p: aggregate(scored, p) for p in PHASES}
    source = sorted({c.data_source for c in clips})
    doc = results.metrics_doc("ground_truth", args.split, cfg.profile, ", ".join(source), phases,
                              n_clips=len(clips), success_protocol=protocol)
    out = results.ground_truth_path(root / "eval", args.split).parent
    with atomic_dir(out) as tmp:
        write_json(tmp / "metrics.json", doc)
        write_json(tmp / "per_clip.json", per_sequence_table(seqs, scored))
        write_json(tmp / "provenance.json", provenance(cfg, NAME, ", ".join(source), split=args.split))
    log.info("%s: %d clips; approaching %s; manipulation %s", args.split, len(clips),
             {k: v for k, v in phases["approaching"].items() if v is not None},
             {k: v for k, v in phases["manipulation"].items() if v is not None})


if __name__ == "__main__":
    run_stage(main, NAME)
