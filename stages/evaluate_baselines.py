#!/usr/bin/env python
"""Stage evaluate_baselines: Tab. 1's GOAL and IMoS rows, from their generated sequences.

For each ``[name, phase, split]`` of ``cfg.eval.baselines`` it reads
``<eval.baselines_dir>/<name>/<split>/*.npz`` (format: docs/baselines.md) and scores them with the
same code as our policy and the ground truth, on the baseline's phase (GOAL: approaching, the
whole sequence ending at the grasp; IMoS: manipulation, starting from it). Success (SPEC
decision 10, the same protocol as the ground truth, ``eval.hold``): the last frame initialised in
the simulator without a table, PD on the input pose (fingers included, no extra closure), the
object not dropped (contact sensor) within 0.5 s. Without files a baseline's
``metrics.json`` says ``"provided": false`` and its rows read "not provided". One run per test
split (``--split``): writes ``results/<p>/eval/baselines/<name>/<split>/{metrics.json,
per_clip.json, provenance.json}`` for the baseline of that split (``per_clip.json`` is ``[]``
when not provided). The split -> baseline map of the stage registry must match ``eval.baselines``.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.config.loader import REPO_ROOT  # noqa: E402
from fullbody_grasp.log import get_logger, progress  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402

NAME = "evaluate_baselines"


def _own_args(p):
    p.add_argument("--no-success", action="store_true", help="skip the simulator PD-hold success test")


def parse(argv=None):
    return parse_stage_args(NAME, argv, variants=False, splits=True, add_args=_own_args)


def score_baseline(cfg, root: Path, name: str, phase: str, split: str, files: list, with_success: bool,
                   model, hand) -> tuple[dict, list]:
    """Metrics document and per-clip rows of one provided baseline."""
    from fullbody_grasp.data.preprocess_io import read_index
    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.baselines import read_baseline_clip
    from fullbody_grasp.eval.ground_truth import load_object_mesh
    from fullbody_grasp.eval.hold import hold_summary, kinematic_hold, protocol_text
    from fullbody_grasp.eval.score import aggregate, score_sequence
    from fullbody_grasp.eval.sequence import eval_sequence, per_sequence_table

    clips = [read_baseline_clip(f) for f in files]
    meshes: dict = {}
    seqs = []
    for c in clips:
        if c.object_name not in meshes:
            meshes[c.object_name] = load_object_mesh(root / "dataset", c.object_name)
        # the whole sequence is the baseline's phase: GOAL ends at the grasp, IMoS starts from it
        boundary = c.n_frames - 1 if phase == "approaching" else 0
        seqs.append(eval_sequence(c.clip_id, model, c.params, hand, c.object_name, *meshes[c.object_name],
                                  c.object_transl, c.object_global_orient, c.fps, phases=(phase,), boundary=boundary))
    cache: dict = {}
    scored = [score_sequence(s, cfg.eval, cache) for s in progress(seqs, desc=f"{name} {split}")]
    protocol = "not computed (--no-success)"
    extra: dict = {}
    if with_success:
        items = [(c.object_name, {k: c.params[k][-1] for k in ("transl", "global_orient", "body_pose", "right_hand_pose")},
                  c.object_transl[-1], c.object_global_orient[-1]) for c in clips]
        held = kinematic_hold(cfg, root / "humanoid", root / "objects", items, cfg.run.device)
        for sc, r in zip(scored, held):
            if sc.get(phase):
                sc[phase]["success"] = r["success"]
        extra["hold"] = {phase: hold_summary(held)}
        protocol = protocol_text(cfg.eval, f"the sequence's last frame ({'the grasp frame GOAL ends with' if phase == 'approaching' else 'IMoS: the end of the manipulation'}),")
    source = read_index(root / "preprocessed").get("data_source", "unknown")
    doc = results.metrics_doc(name, split, cfg.profile, source, {phase: aggregate(scored, phase)},
                              n_clips=len(clips), success_protocol=protocol,
                              files=str(files[0].parent), **extra)
    return doc, per_sequence_table(seqs, scored)


def main(argv=None) -> None:
    import torch

    from fullbody_grasp.bodymodel.model import create_body_model
    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.baselines import baseline_dir, list_baseline_clips
    from fullbody_grasp.eval.hand import hand_mesh_from_weights

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    wanted = [(n, ph, sp) for n, ph, sp in cfg.eval.baselines if sp == args.split]
    check_registry(wanted, args.split)
    model = hand = None
    for name, phase, split in wanted:
        folder = baseline_dir(cfg.eval.baselines_dir, name, split, REPO_ROOT)
        files = list_baseline_clips(folder)
        with atomic_dir(results.baseline_path(root / "eval", name, split).parent) as dest:
            if files is None:
                shown = folder.relative_to(REPO_ROOT) if folder.is_relative_to(REPO_ROOT) else folder
                reason = f"no .npz files in {shown} (format: docs/baselines.md)"
                log.warning("%s/%s: not provided: %s", name, split, reason)
                write_json(dest / "metrics.json", results.not_provided_doc(name, split, cfg.profile, reason))
                write_json(dest / "per_clip.json", [])
                write_json(dest / "provenance.json", provenance(cfg, NAME, "none (not provided)", split=split,
                                                                baselines_dir=cfg.eval.baselines_dir))
                continue
            if model is None:
                model = create_body_model(root / "body_model", batch_size=1)
                hand = hand_mesh_from_weights(model.lbs_weights.numpy(), model.faces.astype("int64"),
                                              cfg.eval.hand_joint_ids)
            doc, rows = score_baseline(cfg, root, name, phase, split, files, not args.no_success, model, hand)
            write_json(dest / "metrics.json", doc)
            write_json(dest / "per_clip.json", rows)
            write_json(dest / "provenance.json", provenance(cfg, NAME, doc["data_source"], split=split,
                                                            baselines_dir=cfg.eval.baselines_dir))
            log.info("%s/%s: %d clips, %s", name, split, len(files), doc["phases"][phase])


def check_registry(wanted: list, split: str) -> None:
    """The registry declares one baseline output per split (BASELINE_OF_SPLIT); the config must agree."""
    from fullbody_grasp.pipeline.registry import BASELINE_OF_SPLIT

    names = [n for n, _, _ in wanted]
    expect = [BASELINE_OF_SPLIT[split]] if split in BASELINE_OF_SPLIT else []
    if names != expect:
        raise ValueError(f"eval.baselines lists {names or 'no baseline'} for split '{split}' but the stage registry "
                         f"(pipeline/registry.py BASELINE_OF_SPLIT) declares {expect}: change both together")


if __name__ == "__main__":
    run_stage(main, NAME)
