#!/usr/bin/env python
"""Stage evaluate_ground_truth: Tab. 1's ground-truth rows, the test clips scored as data.

Reads ``results/<p>/body_model/`` (SMPL-X), ``results/<p>/preprocessed/`` (test clips) and
``results/<p>/dataset/`` (object meshes); writes ``results/<p>/eval/ground_truth/<split>/`` with
``metrics.json`` (layout: ``fullbody_grasp.eval.results``), ``per_clip.json`` and
``provenance.json``. Every test clip of the split is scored (``eval.max_test_clips`` limits the
policy rollouts only). GD, FS, IV, ID, CR: on the clips as recorded, before the per-frame ground
alignment (``eval.ground_truth.recorded_clip``). Success (SPEC decision 10): the grasp frame the
approaching phase ends with, and the clip's last frame, initialised in the simulator without a
table and held by PD on the input pose for 0.5 s; dropped = object-floor/table contact or lost
hand contact, from the contact sensor (``eval.hold``; needs ``results/<p>/{humanoid,objects}``;
``--no-success`` skips it and the replay). ``metrics.json`` also holds ``hold`` (how the holds
ended, contact overflow and peak per world) and ``replayed`` (the whole clip followed in the
simulator: object lift and object-to-wrist error, ``eval.ground_truth.replay_clips``). TTR does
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
    import dataclasses
    import json

    import torch

    from fullbody_grasp.bodymodel.model import create_body_model
    from fullbody_grasp.data.preprocess_io import load_clips
    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.ground_truth import (at_policy_rate, ground_truth_sequence, hold_items, load_object_mesh,
                                                  recorded_clip, replay_clips, replay_summary)
    from fullbody_grasp.eval.hold import hold_summary, kinematic_hold, protocol_text
    from fullbody_grasp.eval.phases import PHASES
    from fullbody_grasp.eval.score import aggregate
    from fullbody_grasp.eval.hand import hand_mesh_from_weights
    from fullbody_grasp.eval.sequence import per_sequence_table, summarise

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    # every test clip: holds are cheap (eval.max_test_clips limits the policy rollouts only)
    clips = load_clips(root / "preprocessed", args.split, None)
    if not clips:
        raise ValueError(f"split '{args.split}' of {root / 'preprocessed'} has no clips; check the preprocess summary")
    model = create_body_model(root / "body_model", batch_size=1)
    hand = hand_mesh_from_weights(model.lbs_weights.numpy(), model.faces.astype("int64"), cfg.eval.hand_joint_ids)
    meshes = {}
    seqs = []
    for c in clips:   # the metrics measure the data as recorded: before the per-frame ground alignment
        if c.object_name not in meshes:
            meshes[c.object_name] = load_object_mesh(root / "dataset", c.object_name)
        seqs.append(ground_truth_sequence(recorded_clip(c), model, hand, *meshes[c.object_name], cfg.sim.policy_hz))
    _, _, scored = summarise(seqs, cfg.eval, progress=lambda xs: progress(xs, desc=f"GT {args.split}"))
    frames = (f"approaching: the grasp frame the phase ends with ({cfg.eval.hold_grasp_frame}); manipulation: the "
              "clip's last frame; body and object as recorded, shifted together so the body's lowest vertex is on "
              "the floor,")
    protocol = protocol_text(cfg.eval, frames)
    extra: dict = {}
    if args.no_success:
        protocol = "not computed (--no-success)"
    else:
        items = [(k, ph, f, it) for k, (c, sc) in enumerate(zip(clips, scored))
                 for ph, f, it in hold_items(at_policy_rate(c, cfg.sim.policy_hz), sc, cfg.eval.hold_grasp_frame)]
        res = kinematic_hold(cfg, root / "humanoid", root / "objects", [it for *_, it in items], cfg.run.device)
        for (k, ph, f, _), r in zip(items, res):
            scored[k][ph]["success"] = r["success"]
            scored[k][ph]["hold_frame"] = int(f)
            scored[k][ph]["hold_first_floor_step"] = r["first_floor_step"]
            scored[k][ph]["hold_first_release_step"] = r["first_release_step"]
        extra["hold"] = {ph: hold_summary([r for (_, p, _, _), r in zip(items, res) if p == ph]) for ph in PHASES}
        off = cfg.eval.hold_diagnostic_close_offset_rad
        if off:   # diagnostic, labelled: the same holds with the finger targets closed further (not the paper's)
            sq = kinematic_hold(cfg, root / "humanoid", root / "objects", [it for *_, it in items], cfg.run.device,
                                close_offset_rad=off)
            extra["hold_squeezed"] = {"close_offset_rad": off, "protocol": protocol_text(
                dataclasses.replace(cfg.eval, hold_close_offset_rad=off), frames),
                **{ph: hold_summary([r for (_, p, _, _), r in zip(items, sq) if p == ph]) for ph in PHASES}}
        table = json.loads((root / "objects" / "table.json").read_text())
        n_rep = cfg.eval.replay_max_clips or len(clips)
        rep = replay_clips(cfg, root / "humanoid", root / "objects",
                           [at_policy_rate(c, cfg.sim.policy_hz) for c in clips[:n_rep]],
                           table["top_center_local"], cfg.run.device)
        extra["replayed"] = {**replay_summary(rep), "per_clip": rep}
    phases = {p: aggregate(scored, p) for p in PHASES}
    source = sorted({c.data_source for c in clips})
    doc = results.metrics_doc("ground_truth", args.split, cfg.profile, ", ".join(source), phases,
                              n_clips=len(clips), success_protocol=protocol,
                              metrics_on="the test clips as recorded (neutral body, before the per-frame ground "
                                         "alignment; eval.ground_truth.recorded_clip), 30 Hz", **extra)
    out = results.ground_truth_path(root / "eval", args.split).parent
    with atomic_dir(out) as tmp:
        write_json(tmp / "metrics.json", doc)
        write_json(tmp / "per_clip.json", per_sequence_table(seqs, scored))
        write_json(tmp / "provenance.json", provenance(cfg, NAME, ", ".join(source), split=args.split))
    log.info("%s: %d clips; approaching %s; manipulation %s; replayed %s", args.split, len(clips),
             {k: v for k, v in phases["approaching"].items() if v is not None},
             {k: v for k, v in phases["manipulation"].items() if v is not None},
             {k: v for k, v in extra.get("replayed", {}).items() if k not in ("per_clip", "protocol")})


if __name__ == "__main__":
    run_stage(main, NAME)
