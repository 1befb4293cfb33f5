#!/usr/bin/env python
"""Stage preprocess: the paper's preprocessing (supp. "Preprocessing") of every sequence.

Reads ``results/<p>/dataset/manifest.json`` (prepare_dataset) and the SMPL-X model
(``results/<p>/body_model`` or ``data.smplx_model_dir``). For every right-handed sequence:
neutral-model motion, feet on the ground, object and table shifted by the thumb-joint offset,
hand pose references refined against the object, root and wrist targets every 1/15 s from the
first contact, <= 4 s clips from sliding windows. Writes ``results/<p>/preprocessed/`` ({split}.npz,
index.json, pose_stats.npz, provenance.json) and the metrics ``results/<p>/preprocessed_summary.json``
(docs/data_format.md, section "preprocessed"). Nothing is written when a sequence is broken.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.stage import (atomic_dir, parse_stage_args, provenance, results_dir,  # noqa: E402
                                           run_stage, write_json)

NAME = "preprocess"


def main(argv=None) -> None:
    import torch

    from fullbody_grasp.bodymodel.model import resolve_model_dir
    from fullbody_grasp.data.dataset import load_manifest
    from fullbody_grasp.data.preprocess_dataset import preprocess_dataset

    torch.set_num_threads(1)
    torch.manual_seed(0)
    log = get_logger(NAME)
    args, cfg = parse_stage_args(NAME, argv)
    res_dir = results_dir(cfg)
    model_file, model_source = resolve_model_dir(cfg, res_dir / "body_model")
    manifest = load_manifest(res_dir / "dataset")
    root = Path(manifest["grab_root"])
    entries = [(root / e["path"], list(e["splits"])) for e in manifest["sequences"] if e.get("splits")]
    excluded = len(manifest["sequences"]) - len(entries)
    if not entries:
        raise ValueError(f"{res_dir / 'dataset' / 'manifest.json'}: no right-handed sequence to preprocess "
                         f"({excluded} excluded); rerun prepare_dataset or check data.grab_root")
    source = manifest["data_source"]
    out = res_dir / "preprocessed"
    with atomic_dir(out) as tmp:
        summary = preprocess_dataset(entries, root, model_file, cfg, tmp, source,
                                     subject_model=manifest.get("subject_model", "neutral"), excluded=excluded)
        summary["body_model_source"] = model_source
        write_json(tmp / "provenance.json", provenance(cfg, NAME, source, model_file=str(model_file),
                                                       summary=summary))
    write_json(res_dir / "preprocessed_summary.json", summary)
    log.info("%d sequences -> clips %s; feet-ground error %.3f mm; refinement penetration %.1f -> %.1f mm, "
             "contact distance %.1f -> %.1f mm; %d skipped without contact", summary["sequences_used"],
             summary["clips"], summary["feet_ground_error_mm"],
             summary["refinement"]["penetration_depth_mm_before"], summary["refinement"]["penetration_depth_mm_after"],
             summary["refinement"]["contact_distance_mm_before"], summary["refinement"]["contact_distance_mm_after"],
             summary["skipped_no_contact"])


if __name__ == "__main__":
    run_stage(main, NAME)
