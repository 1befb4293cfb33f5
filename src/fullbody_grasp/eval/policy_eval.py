"""Our policy rolled out and scored on test clips: the evaluate stage's core (``stages/evaluate.py``)
and the training campaign's hand-object skill (``hoi_skill``, issue 22).

Every test clip is one world: the humanoid starts in the T-pose at the clip's first root position
and heading, the object and table as in the clip; the policy follows the clip's trajectory for the
clip's length (``eval.rollout``). The recorded states become SMPL-X parameters
(``humanoid.mapping``), are Gaussian-smoothed and scored with the same code as the ground truth and
the baselines (``eval.score``). Success is measured in the simulator (``rollout.sim_success``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from ..bodymodel.model import create_body_model
from ..data.preprocess_io import load_clips
from ..files import read_json
from ..humanoid.mapping import PoseMapping
from ..log import progress
from . import rollout as R
from .ground_truth import at_policy_rate, load_object_mesh
from .hand import hand_mesh_from_weights
from .hold import _visual_vertices, eval_sim_cfg
from .phases import PHASES
from .score import aggregate, per_object, score_sequence


def env_and_policy(kind: str, cfg, root: Path, object_name: str, n_worlds: int, split: str,
                   policy_dir: Optional[Path] = None, env_stage: Optional[int] = None):
    """(EvalEnv, policy callable) for one object's worlds: ``kind`` 'trained' (the HOI policy of
    ``policy_dir``, default the variant's stage 2; ``env_stage`` as in ``hoi_env_and_policy``) or
    'tpose' (a PD hold of the T-pose)."""
    if kind == "tpose":
        from ..sim import Scene  # lazy: pulls warp/newton only when called

        scene = Scene(cfg, root / "humanoid", root / "objects" / object_name, n_worlds, cfg.run.device)
        return R.SceneEvalEnv(scene), R.hold_tpose_policy(scene)
    if kind != "trained":
        raise ValueError(f"policy kind '{kind}': expected 'trained' or 'tpose'")
    from .hoi_adapter import hoi_env_and_policy  # lazy: pulls rsl_rl only when called

    return hoi_env_and_policy(cfg, root, object_name, n_worlds, split, policy_dir=policy_dir, env_stage=env_stage)


def evaluate_clips(cfg, root: Path, clips: list, kind: str, split: str, log, policy_dir: Optional[Path] = None,
                   env_stage: Optional[int] = None, unsmoothed: bool = True) -> dict:
    """Roll out and score ``clips`` (policy rate), one batch of worlds per object; returns the pieces of
    the evaluate stage's output files (``phases``, ``phases_unsmoothed`` (None without ``unsmoothed``),
    ``per_object``, ``contact_overflow``, ``seqs``, ``scored``, ``rollouts``, ...). ``kind``,
    ``policy_dir``, ``env_stage``: ``env_and_policy``."""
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
        env, policy = env_and_policy(kind, cfg, root, obj, len(idx), split, policy_dir, env_stage)
        starts = [R.tpose_start(clips[i], model, mapping, table["top_center_local"], cfg.eval.ground_z_m) for i in idx]
        rec = R.rollout(env, policy, starts)
        rows = [env.scene.body_names.index(b["name"]) for b in summary["bodies"]]
        mesh = load_object_mesh(root / "dataset", obj)
        common = (rec, starts, mapping, env.scene.dof_names, model, hand, mesh,
                  _visual_vertices(root / "objects" / obj), table["extents"], cfg.eval, fps, (points, rows))
        pk: list = []
        wrist_row = env.scene.body_names.index(cfg.sim.hand_root_body)   # TTR on the simulated wrist
        s, j = R.to_sequences(*common, smooth=True, params_out=pk, wrist_row=wrist_row)
        u = R.to_sequences(*common, smooth=False, wrist_row=wrist_row)[0] if unsmoothed else [None] * len(idx)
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
    scored_raw = ([score_sequence(s, cfg.eval, cache) for s in progress(raw, desc="score (unsmoothed)")]
                  if unsmoothed else None)
    return {"phases": {p: aggregate(scored, p) for p in PHASES},
            "phases_unsmoothed": {p: aggregate(scored_raw, p) for p in PHASES} if unsmoothed else None,
            "per_object": per_object(scored, [c.object_name for c in clips]),
            "contact_overflow": {"worlds": int(sum(overflow)), "clips": [c.name for c, o in zip(clips, overflow) if o],
                                 "nconmax_per_world": int(cfg.sim.nconmax)},
            "seqs": seqs, "scored": scored, "joints": joints, "recs": recs, "creep": creep,
            "rollouts": {**rollout_arrays(clips, joints, recs, scored, params), "hand_body_names": np.array(hand_names),
                         "body_names": np.array(body_names)}}


SMPLX_KEYS = {"transl": 3, "global_orient": 3, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45}


def rollout_arrays(clips, joints, recs, scored, params=None) -> dict:
    """One npz for the report: per clip (padded to the longest) SMPL-X joints, object and table
    poses, simulated body positions, right-hand-body/object contact forces (``hand_object_force``,
    rows ``hand_body_names``; ``body_pos`` rows ``body_names``), targets, frame counts, success, and the scored (smoothed) SMPL-X
    parameters ``smplx_<name>`` (neutral body, betas 0, ``use_pca=False``, hands absolute as
    ``humanoid.mapping`` writes them, i.e. smplx's ``flat_hand_mean=True``) that the
    render_rollouts stage exports and renders."""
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


def split_clips(cfg, root: Path, split: str) -> list:
    """The clips of ``split`` that an evaluation rolls out: at most ``eval.max_test_clips``, at the
    policy rate."""
    root = Path(root)
    clips = load_clips(root / "preprocessed", split, cfg.eval.max_test_clips or None)
    if not clips:
        raise ValueError(f"split '{split}' of {root / 'preprocessed'} has no clips; check the preprocess summary")
    return [at_policy_rate(c, cfg.sim.policy_hz) for c in clips]


def hoi_skill(cfg, root: Path, policy_dir: Path, split: str, log) -> dict:
    """The hand-object policy's skill for the campaign's ledger (issue 22): ``policy_dir``'s policy (a
    finished HOI stage folder, or its work folder mid-training) on the clips of ``split`` (at most
    ``eval.max_test_clips``) under the evaluate stage's protocol, in the stage-2 environment (object
    free: the tested task, whichever stage trained the policy; docs/decisions.md "Campaign skill"),
    smoothed scores only. Approach / manipulation success and TTR as Tab. 1 reports them
    (``eval.score.aggregate``)."""
    clips = split_clips(cfg, root, split)
    res = evaluate_clips(eval_sim_cfg(cfg), root, clips, "trained", split, log, policy_dir=policy_dir, env_stage=2,
                         unsmoothed=False)
    a, m = res["phases"]["approaching"], res["phases"]["manipulation"]
    return {"hoi_approach_success": a["success"], "hoi_manipulation_success": m["success"], "hoi_ttr": m["ttr"],
            "hoi_touched": a["n_touched"], "hoi_clips": len(clips), "hoi_split": split,
            "hoi_data_source": ", ".join(sorted({c.data_source for c in clips})),
            "hoi_contact_overflow_worlds": res["contact_overflow"]["worlds"]}
