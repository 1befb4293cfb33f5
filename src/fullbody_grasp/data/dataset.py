"""The dataset manifest: what ``prepare_dataset`` writes and every later stage reads.

``results/<p>/dataset/manifest.json``::

    {"format": "grab", "data_source": "synthetic" | "grab",
     "grab_root": "." (synthetic: the dataset folder itself) | "/abs/path/to/GRAB" (real data),
     "subject_model": "neutral" | "gendered", "framerate": 120,
     "goal_test_objects": [...], "imos_test_subject": "s10", "split_counts": {...},
     "sequences": [{"name", "path" (relative to grab_root), "subject", "gender", "object",
                    "intent", "n_frames", "framerate", "first_contact_frame", "first_contact_hand",
                    "right_handed", "splits" [..], "split", "data_source"}, ...]}

``load_manifest(dataset_dir)`` returns it with ``grab_root`` resolved to an absolute path, and
``sequence_paths(manifest, split)`` the absolute ``.npz`` paths of one split.
"""
from __future__ import annotations

import json
from pathlib import Path

from .grab import GrabSequence
from .splits import SPLITS, first_contact
from ..files import read_json
from .grab import OBJECT_MESH_DIR, list_sequences, read_sequence, validate_sequence

MANIFEST = "manifest.json"


def manifest_entry(seq: GrabSequence, rel_path: str, data_source: str) -> dict:
    f, hand = first_contact(seq.contact_body)
    return {"name": seq.name, "path": str(rel_path), "subject": seq.subject, "gender": seq.gender,
            "object": seq.object_name, "intent": seq.intent, "n_frames": seq.n_frames,
            "framerate": seq.framerate, "first_contact_frame": f, "first_contact_hand": hand,
            "right_handed": hand in ("right", "both"), "data_source": data_source}


def load_manifest(dataset_dir) -> dict:
    d = Path(dataset_dir)
    p = d / MANIFEST
    if not p.is_file():
        raise FileNotFoundError(f"{p} missing; run the prepare_dataset stage first "
                                f"(snakemake {d}/ or python stages/prepare_dataset.py)")
    try:
        m = read_json(p)
    except json.JSONDecodeError as e:
        raise ValueError(f"{p}: not valid JSON ({e}); rerun prepare_dataset") from None
    for k in ("grab_root", "sequences", "data_source"):
        if k not in m:
            raise ValueError(f"{p}: missing key '{k}'; rerun prepare_dataset")
    root = Path(m["grab_root"])
    m["grab_root"] = str(root if root.is_absolute() else (d / root).resolve())
    return m


def sequence_paths(manifest: dict, split: str) -> list[Path]:
    """Absolute .npz paths of the sequences in ``split`` ('train', 'goal_test', 's10_test' or 'all')."""
    if split != "all" and split not in SPLITS:
        raise ValueError(f"unknown split '{split}'; known: {', '.join(SPLITS)}, all")
    root = Path(manifest["grab_root"])
    return [root / e["path"] for e in manifest["sequences"]
            if (split == "all" and e["split"] != "excluded") or split in e["splits"]]


def index_grab(grab_root, progress=None) -> list[dict]:
    """Read and validate every sequence of a real GRAB tree (shapes, meshes, finite values,
    hand-object contact); the first bad file stops it with an error naming that file."""
    root = Path(grab_root).resolve()
    paths = list_sequences(root)
    if not paths:
        raise FileNotFoundError(f"{root / 'grab'}: no sequences (sN/*.npz); data.grab_root must point at the "
                                f"folder holding GRAB's grab/ and tools/ (unzipped)")
    out = []
    for p in (progress(paths, desc="index GRAB") if progress else paths):
        seq = read_sequence(p, root)
        validate_sequence(seq, require_contact=True)
        out.append(manifest_entry(seq, p.relative_to(root).as_posix(), "grab"))
    return out


def copy_object_meshes(grab_root, dest_root) -> list[Path]:
    """Copy GRAB's object contact meshes (small .ply files, incl. table.ply) into the dataset
    folder's GRAB layout, so the object stages read one place for both data sources."""
    import shutil

    src = Path(grab_root) / OBJECT_MESH_DIR
    if not src.is_dir():
        raise FileNotFoundError(f"{src} missing; data.grab_root must hold GRAB's tools/ folder (tools.zip)")
    dst = Path(dest_root) / OBJECT_MESH_DIR
    dst.mkdir(parents=True, exist_ok=True)
    return [Path(shutil.copyfile(p, dst / p.name)) for p in sorted(src.glob("*.ply"))]
