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
by the tables).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.log import get_logger, progress  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402
from fullbody_grasp.files import read_json  # noqa: E402

NAME = "evaluate"
STUB_METHOD = "tpose_hold"


def _own_args(p):
    p.add_argument("--policy", default="trained", choices=["trained", "tpose"],
                   help="'trained': the variant's stage-2 HOI policy; 'tpose': PD hold of the T-pose (check only)")


def parse(argv=None):
    return parse_stage_args(NAME, argv, variants=True, splits=True, add_args=_own_args)


def env_and_policy(kind: str, cfg, root: Path, object_name: str, n_worlds: int, split: str):
    """(EvalEnv, policy callable) for one object's worlds."""
    from fullbody_grasp.eval.rollout import SceneEvalEnv, hold_tpose_policy
    from fullbody_grasp.sim import Scene

    if kind == "tpose":
        scene = Scene(cfg, root / "humanoid", root / "objects" / object_name, n_worlds, cfg.run.device)
        return SceneEvalEnv(scene), hold_tpose_policy(scene)
    from fullbody_grasp.eval.hoi_adapter import hoi_env_and_policy

    return hoi_env_and_policy(cfg, root, object_name, n_worlds, split)


def evaluate_clips(cfg, root: Path, clips: list, kind: str, split: str, log) -> dict:
    """Roll out and score ``clips`` (policy rate); returns the pieces of the output files."""
    import numpy as np

    from fullbody_grasp.bodymodel.model import create_body_model
    from fullbody_grasp.eval import rollout as R
    from fullbody_grasp.eval.ground_truth import load_object_mesh
    from fullbody_grasp.eval.hand import hand_mesh_from_weights
    from fullbody_grasp.eval.hold import _visual_vertices
    from fullbody_grasp.eval.phases import PHASES
    from fullbody_grasp.eval.score import aggregate, per_object, score_sequence
    from fullbody_grasp.humanoid.mapping import PoseMapping

    model = create_body_model(root / "body_model", batch_size=1)
    hand = hand_mesh_from_weights(model.lbs_weights.numpy(), model.faces.astype("int64"), cfg.eval.hand_joint_ids)
    mapping = PoseMapping.from_summary(root / "humanoid")
    summary = read_json(root / "humanoid" / "summary.json")
    table = read_json(root / "objects" / "table.json")
    points = R.geometry_points(summary, root / "humanoid")
    fps = float(cfg.sim.policy_hz)
    by_obj: dict = {}
    for i, c in enumerate(clips):
        by_obj.setdefault(c.object_name, []).append(i)
    seqs, raw, joints, recs = [None] * len(clips), [None] * len(clips), [None] * len(clips), {}
    overflow = [False] * len(clips)
    params = [None] * len(clips)
    creep: list = [None] * len(clips)
    for obj, idx in sorted(by_obj.items()):
        env, policy = env_and_policy(kind, cfg, root, obj, len(idx), split)
        starts = [R.tpose_start(clips[i], model, mapping, table["top_center_local"], cfg.eval.ground_z_m) for i in idx]
        rec = R.rollout(env, policy, starts)
        rows = [env.scene.body_names.index(b["name"]) for b in summary["bodies"]]
        mesh = load_object_mesh(root / "dataset", obj)
        common = (rec, starts, mapping, env.scene.dof_names, model, hand, mesh,
                  _visual_vertices(root / "objects" / obj), table["extents"], cfg.eval, fps, (points, rows))
        pk: list = []
        wrist_row = env.scene.body_names.index(cfg.sim.hand_root_body)   # TTR on the simulated wrist
        s, j = R.to_sequences(*common, smooth=True, params_out=pk, wrist_row=wrist_row)
        u, _ = R.to_sequences(*common, smooth=False, wrist_row=wrist_row)
        for k, i in enumerate(idx):
            seqs[i], raw[i], joints[i], params[i] = s[k], u[k], j[k], pk[k]
            overflow[i] = bool(rec["contact_overflow"][k])
        env.scene.check_overflow()
        recs[obj] = (idx, rec)
        for k, i in enumerate(idx):     # in-hand creep of the held object (issue 24), mm/s in the wrist frame
            _, held = R.sim_success(rec, k, cfg.eval, fps)
            creep[i] = R.in_hand_creep(rec, k, held, wrist_row, fps)
        hand_names, body_names = list(env.scene.hand_body_names), list(env.scene.body_names)
        log.info("%s: %d worlds rolled out, %d NaN-guard resets", obj, len(idx), int(rec["nan_resets"]))
    cache: dict = {}
    scored = [score_sequence(s, cfg.eval, cache) for s in progress(seqs, desc="score (smoothed)")]
    scored_raw = [score_sequence(s, cfg.eval, cache) for s in progress(raw, desc="score (unsmoothed)")]
    return {"phases": {p: aggregate(scored, p) for p in PHASES},
            "phases_unsmoothed": {p: aggregate(scored_raw, p) for p in PHASES},
            "per_object": per_object(scored, [c.object_name for c in clips]),
            "contact_overflow": {"worlds": int(sum(overflow)), "clips": [c.name for c, o in zip(clips, overflow) if o],
                                 "nconmax_per_world": int(cfg.sim.nconmax)},
            "seqs": seqs, "scored": scored, "joints": joints, "recs": recs, "creep": creep,
            "rollouts": {**_rollout_arrays(clips, joints, recs, scored, params), "hand_body_names": np.array(hand_names),
                         "body_names": np.array(body_names)}}


SMPLX_KEYS = {"transl": 3, "global_orient": 3, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45}


def _rollout_arrays(clips, joints, recs, scored, params=None) -> dict:
    """One npz for the report: per clip (padded to the longest) SMPL-X joints, object and table
    poses, simulated body positions, right-hand-body/object contact forces (``hand_object_force``,
    rows ``hand_body_names``; ``body_pos`` rows ``body_names``), targets, frame counts, success, and the scored (smoothed) SMPL-X
    parameters ``smplx_<name>`` (neutral body, betas 0, ``use_pca=False``, hands absolute as
    ``humanoid.mapping`` writes them, i.e. smplx's ``flat_hand_mean=True``) that the
    render_rollouts stage exports and renders."""
    import numpy as np

    n = len(clips)
    T = max(j.shape[0] for j in joints)
    K = max(len(c.target_frames) for c in clips)
    out = {"clip": np.array([c.name for c in clips]), "object": np.array([c.object_name for c in clips]),
           "n_frames": np.zeros(n, np.int64), "clip_frames": np.array([c.transl.shape[0] for c in clips]),
           "joints": np.zeros((n, T, 55, 3), np.float32),
           "targets": np.full((n, K, 3), np.nan, np.float32), "target_frames": np.full((n, K), -1, np.int64),
           "success": np.array([bool((s.get("approaching") or s.get("manipulation") or {}).get("success")) for s in scored])}
    keys = ("object_pos", "object_quat", "table_pos", "table_quat", "body_pos", "hand_contact", "hand_object_force")
    for key in keys:
        first = next(iter(recs.values()))[1][key]
        out[key] = np.zeros((n, T) + first.shape[2:], first.dtype)
    if params is not None:
        for key, w in SMPLX_KEYS.items():
            out[f"smplx_{key}"] = np.zeros((n, T, w), np.float32)
    for idx, rec in recs.values():
        for k, i in enumerate(idx):
            t = int(rec["n_frames"][k])
            out["n_frames"][i] = t
            out["joints"][i, :t] = joints[i]
            for key in keys:
                out[key][i, :t] = rec[key][k, :t]
            if params is not None:
                for key in SMPLX_KEYS:
                    out[f"smplx_{key}"][i, :t] = np.asarray(params[i][key], np.float32)
    for i, c in enumerate(clips):
        kk = len(c.target_frames)
        out["targets"][i, :kk] = c.wrist_target_pos
        out["target_frames"][i, :kk] = c.target_frames
    return out


def _creep_summary(creep: list) -> dict:
    """Mean/max in-hand creep rate (mm/s) over the clips whose object was held for >= 1 s."""
    v = [c for c in creep if c is not None]
    return {"rate_mm_s_mean": float(sum(v) / len(v)) if v else None, "rate_mm_s_max": max(v) if v else None,
            "clips_held_1s": len(v), "clips": len(creep),
            "definition": "slope of the object's displacement in the simulated wrist frame over its longest held run"}


def main(argv=None) -> None:
    import numpy as np
    import torch

    from fullbody_grasp.data.preprocess_io import load_clips
    from fullbody_grasp.eval import results
    from fullbody_grasp.eval.ground_truth import at_policy_rate
    from fullbody_grasp.eval.hold import eval_sim_cfg
    from fullbody_grasp.eval.sequence import per_sequence_table

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    clips = load_clips(root / "preprocessed", args.split, cfg.eval.max_test_clips or None)
    if not clips:
        raise ValueError(f"split '{args.split}' of {root / 'preprocessed'} has no clips; check the preprocess summary")
    clips = [at_policy_rate(c, cfg.sim.policy_hz) for c in clips]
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
