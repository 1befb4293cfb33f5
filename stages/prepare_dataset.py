#!/usr/bin/env python
"""Stage prepare_dataset: the GRAB-format sequences every later stage reads.

With ``data.grab_root`` set (or ``data.source: grab``): read and validate every sequence of the
user's GRAB tree and write a manifest pointing at those files (nothing big is copied: only the
object contact meshes, a few MB). Otherwise generate the synthetic stand-in in GRAB's layout with
the body model of ``results/<p>/body_model`` (``fullbody_grasp.data.synthetic``). Outputs
``results/<p>/dataset/{manifest.json, provenance.json, tools/object_meshes/contact_meshes/*.ply}``
and, for synthetic data, ``grab/sN/*.npz`` and ``tools/subject_meshes/``
(docs/data_format.md, section "dataset").
"""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.log import get_logger, progress  # noqa: E402
from fullbody_grasp.pipeline.stage import (atomic_dir, parse_stage_args, provenance, results_dir,  # noqa: E402
                                           run_stage, write_json)

NAME = "prepare_dataset"


def data_source(cfg) -> str:
    src = cfg.data.source
    if src not in ("auto", "grab", "synthetic"):
        raise ValueError(f"data.source = '{src}': use auto, grab or synthetic")
    if src == "grab" and not cfg.data.grab_root:
        raise ValueError("data.source is 'grab' but data.grab_root is not set; set it to the folder holding "
                         "GRAB's grab/ and tools/ (--set data.grab_root=/path/to/GRAB)")
    return "grab" if (src == "grab" or (src == "auto" and cfg.data.grab_root)) else "synthetic"


def main(argv=None) -> None:
    import torch

    from fullbody_grasp.data.dataset import MANIFEST, copy_object_meshes, index_grab, manifest_entry
    from fullbody_grasp.data.grab import read_sequence
    from fullbody_grasp.data.splits import assign, split_counts

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse_stage_args(NAME, argv)
    d = cfg.data
    source = data_source(cfg)
    out = results_dir(cfg) / "dataset"
    t0 = time.time()
    with atomic_dir(out) as tmp:
        if source == "grab":
            root = Path(d.grab_root).expanduser().resolve()
            entries = index_grab(root, progress)
            copy_object_meshes(root, tmp)
            grab_root, subject_model, model_file = str(root), "gendered", None
            check = {"checked": False}
        else:
            from fullbody_grasp.bodymodel.model import resolve_model_dir
            from fullbody_grasp.data.synthetic import generate_dataset
            from fullbody_grasp.eval.grasp_check import GraspChecker

            model_file, model_source = resolve_model_dir(cfg, results_dir(cfg) / "body_model")
            check = {}
            checker = GraspChecker(cfg, model_file, results_dir(cfg) / ".cache" / "grasp_check",
                                   cache_dir=results_dir(cfg) / ".cache" / "coacd", workers=d.synthetic.workers)
            rows = generate_dataset(model_file, d.synthetic, cfg.run.seed, cfg.sim.table_height,
                                    float(d.framerate), tmp, progress, checker=checker, report=check)
            if check.get("checked"):
                log.info("training-data plausibility check: %d of %d training candidates held (acceptance %.2f; "
                         "rejections %s); %d of %d planned sequences kept, %d test sequences kept as generated "
                         "(never checked)", check["kept_train"], check["candidates_checked"], check["acceptance_rate"],
                         check["rejections"] or "none", check["kept"], check["planned"], check["kept_test"])
            entries = []
            for r in rows:       # re-read every file: what we index is what the GRAB reader sees
                seq = read_sequence(r["path"], tmp)
                entries.append(manifest_entry(seq, r["path"].relative_to(tmp).as_posix(), "synthetic"))
            grab_root, subject_model = ".", "neutral"
        assign(entries, d.goal_test_objects, d.imos_test_subject)
        counts = split_counts(entries)
        manifest = {"format": "grab", "data_source": source, "grab_root": grab_root,
                    "subject_model": subject_model, "framerate": d.framerate,
                    "goal_test_objects": list(d.goal_test_objects), "imos_test_subject": d.imos_test_subject,
                    "split_counts": counts, "grasp_check": check, "sequences": entries}
        write_json(tmp / MANIFEST, manifest)
        write_json(tmp / "provenance.json", provenance(
            cfg, NAME, source, n_sequences=len(entries), split_counts=counts, grasp_check=check,
            grab_root=grab_root if source == "grab" else None,
            body_model=str(model_file) if model_file else None, seconds=round(time.time() - t0, 1)))
    log.info("%d %s sequences (%s) indexed in %s", len(entries), source,
             ", ".join(f"{k} {v}" for k, v in counts.items()), out)


if __name__ == "__main__":
    run_stage(main, NAME)
