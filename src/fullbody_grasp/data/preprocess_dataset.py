"""Preprocess a whole dataset: every sequence, its split, the clips, the files and the summary.

Bad input policy: a sequence file that cannot be read or has zero frames is an *error* naming the
file (the dataset is broken and the user must fix it); a sequence in which the right hand never
touches the object is *skipped*, logged and counted (``skipped_no_contact`` in the summary):
GRAB holds left-handed and two-handed sequences that the right-hand setting of the paper (and of
GOAL/SAGA) leaves out, so their absence is expected, not a failure.
"""
from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np

from ..log import get_logger, progress
from ..parallel import map_ordered
from .grab import read_sequence, resolve_model_file
from .preprocess import NoContact, clip_windows, preprocess_sequence, targets
from .preprocess_align import SmplxPoser
from .preprocess_io import FORMAT_VERSION, SPLITS, pose_stats, write_split

log = get_logger("data.preprocess")


def _nan_mean(xs):
    xs = [x for x in xs if x == x]
    return float(np.mean(xs)) if xs else float("nan")


def subject_model_file(model_file: Path, gender: str, subject_model: str) -> Path:
    """The SMPL-X file a subject's template is posed with: the neutral file for the synthetic
    data ('neutral'); GRAB's gendered file (``SMPLX_MALE/FEMALE.npz`` beside the neutral one, as
    GRAB's own loaders use) for real data ('gendered'), falling back to the neutral file."""
    if subject_model != "gendered":
        return Path(model_file)
    f = resolve_model_file(Path(model_file).parent, gender)
    if f.name != f"SMPLX_{gender.upper()}.npz":
        log.warning("no SMPLX_%s.npz beside %s: posing the %s subject templates with the neutral model",
                    gender.upper(), model_file, gender)
    return f


_POSERS: dict = {}


def _poser(model_file: Path, v_template=None) -> SmplxPoser:
    """One SmplxPoser per (model file, template) and process: the neutral body and one per subject
    (a GRAB subject's sequences share its template mesh, so this is the serial loop's per-subject poser)."""
    key = (str(model_file), None if v_template is None else
           hashlib.sha1(np.ascontiguousarray(v_template, np.float32).tobytes()).hexdigest())
    if key not in _POSERS:
        _POSERS[key] = SmplxPoser(model_file, v_template=v_template)
    return _POSERS[key]


def _preprocess_one(path: str, grab_root: str, model_file: str, subject_model: str, pc, seed: int):
    """One sequence (a pure function of its arguments: a worker job): its SequenceResult, or the
    NoContact error when the right hand never touches the object."""
    seq = read_sequence(Path(path), grab_root, model_path=Path(model_file))
    subject = _poser(subject_model_file(Path(model_file), seq.gender, subject_model), seq.vtemp)
    try:
        return preprocess_sequence(seq, subject, _poser(Path(model_file)), pc, seed=seed)
    except NoContact as e:
        return e


def preprocess_dataset(entries: list, grab_root, model_file, cfg, out_dir: Path, data_source: str,
                       subject_model: str = "neutral", excluded: int = 0) -> dict:
    """``entries``: (npz path, list of splits). Writes ``{split}.npz``, ``index.json`` and
    ``pose_stats.npz`` into ``out_dir``; returns the summary (metrics) dict. ``excluded``: how
    many manifest sequences the dataset stage already left out (not right-handed), reported."""
    pc = cfg.preprocess
    t0 = time.time()
    results, skipped = [], []
    by_split = {s: [] for s in SPLITS}
    jobs = [(str(path), str(grab_root), str(model_file), subject_model, pc, cfg.run.seed) for path, _ in entries]
    # one sequence per job, in pc.workers processes; the results come back in input order, and a job
    # computes exactly what the serial loop did (same posers, same seed), so the files do not depend on it
    outcomes = map_ordered(_preprocess_one, jobs, pc.workers, progress=progress, desc="preprocess")
    for (path, splits), res in zip(entries, outcomes):
        if isinstance(res, NoContact):
            log.warning("%s", res)
            skipped.append(str(path))
            continue
        i = len(results)
        results.append(res)
        for s in splits:
            if s not in by_split:
                raise ValueError(f"{path}: unknown split '{s}' (known: {', '.join(SPLITS)}); fix the manifest")
            by_split[s].append(i)
    if not results:
        raise ValueError(f"no usable sequence among {len(entries)} (all without right-hand contact); "
                         f"check the dataset under {grab_root}")
    index = {"format_version": FORMAT_VERSION, "data_source": data_source, "profile": cfg.profile,
             "fps": results[0].fps, "policy_frame_step": cfg.sim.sim_hz // cfg.sim.policy_hz,
             "target_dt": pc.target_dt, "max_clip_seconds": pc.max_clip_seconds, "splits": {}}
    for split, ids in by_split.items():
        seq_meta, clips, clip_meta = [], [], []
        for local, i in enumerate(ids):
            res = results[i]
            seq_meta.append({"key": f"seq{local:04d}", "name": res.name, "subject": res.subject,
                             "object": res.object_name, "intent": res.intent, "source_file": res.source_file,
                             "n_frames": res.n_frames, "first_contact": res.first_contact,
                             "ref_best": res.ref_best, "ref_frames": res.ref_frames.tolist()})
            for s, e in clip_windows(res, split, pc):
                tg = targets(res, s, e, pc)
                clip_meta.append({"key": f"clip{len(clips):04d}", "sequence": local,
                                  "name": f"{res.subject}/{res.name}@{s}", "start": s, "end": e,
                                  "n_targets": int(len(tg["target_frames"]))})
                clips.append((local, s, e, tg))
        write_split(out_dir / f"{split}.npz", [results[i] for i in ids], clips)
        index["splits"][split] = {"sequences": seq_meta, "clips": clip_meta}
    (out_dir / "index.json").write_text(json.dumps(index, indent=1) + "\n")
    # joint-limit statistics over the whole dataset (every split): limits from a few training
    # clips clipped the test poses (issue 18; the paper: "based on the distribution of GRAB")
    train = [results[i] for i in by_split["train"]]
    np.savez(out_dir / "pose_stats.npz", **pose_stats(results, pc.pose_stats_percentiles))
    summary = _summary(results, index, skipped, data_source, cfg, time.time() - t0, bool(train))
    summary["excluded_not_right_handed"] = int(excluded)
    return summary


def _summary(results, index, skipped, data_source, cfg, seconds, has_train) -> dict:
    b = [r.refine_before for r in results]
    a = [r.refine_after for r in results]
    m = lambda rows, k: _nan_mean([r[k] for r in rows])  # noqa: E731
    durations = [c["end"] - c["start"] for s in index["splits"].values() for c in s["clips"]]
    return {
        "data_source": data_source, "profile": cfg.profile,
        "sequences": len(results) + len(skipped), "sequences_used": len(results),
        "skipped_no_contact": len(skipped), "skipped_files": skipped,
        "clips": {s: len(v["clips"]) for s, v in index["splits"].items()},
        "sequences_per_split": {s: len(v["sequences"]) for s, v in index["splits"].items()},
        "max_clip_seconds": float(max(durations) / index["fps"]) if durations else 0.0,
        "feet_ground_error_mm": 1000 * float(max(r.feet_ground_error_m for r in results)),
        "thumb_offset_mm_mean": 1000 * float(np.mean([np.linalg.norm(r.thumb_offset) for r in results])),
        "refinement": {
            "references": int(sum(len(r.ref_frames) for r in results)),
            "penetration_depth_mm_before": 1000 * m(b, "penetration_depth_m"),
            "penetration_depth_mm_after": 1000 * m(a, "penetration_depth_m"),
            "contact_distance_mm_before": 1000 * m(b, "contact_distance_m"),
            "contact_distance_mm_after": 1000 * m(a, "contact_distance_m"),
            "contact_ratio_before": m(b, "contact_ratio"), "contact_ratio_after": m(a, "contact_ratio"),
            "penetration_improvement_mm": 1000 * (m(b, "penetration_depth_m") - m(a, "penetration_depth_m")),
            "contact_distance_improvement_mm": 1000 * (m(b, "contact_distance_m") - m(a, "contact_distance_m")),
        },
        "pose_stats_from": "all sequences (every split)",
        "seconds": round(seconds, 2),
    }
