#!/usr/bin/env python
"""Stage prepare_objects: simulation-ready objects from the dataset's meshes.

Reads ``results/<p>/dataset/tools/object_meshes/contact_meshes/*.ply`` (GRAB layout; ``table.ply``
is the table). Per object: decimated visual mesh, CoACD convex hulls for collision, mass =
volume x ``sim.object_density``, inertia (``fullbody_grasp.objects``). Writes
``results/<p>/objects/{<obj>/{visual.ply, hull_NNN.ply, info.json}, table.json, manifest.json,
provenance.json}``. CoACD results are cached in ``results/<p>/.cache/coacd`` (keyed by mesh and
settings), so reruns are fast.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.log import get_logger, progress  # noqa: E402
from fullbody_grasp.objects import prepare_object, table_box  # noqa: E402
from fullbody_grasp.pipeline.stage import (atomic_dir, parse_stage_args, provenance, results_dir,  # noqa: E402
                                           run_stage, write_json)
from fullbody_grasp.files import read_json  # noqa: E402

NAME = "prepare_objects"
MESH_DIR = "tools/object_meshes/contact_meshes"


def data_source(dataset: Path) -> str:
    for name in ("manifest.json", "provenance.json"):
        p = dataset / name
        if p.exists():
            src = read_json(p).get("data_source")
            if src:
                return src
    return "unknown"


def main(argv=None) -> None:
    log = get_logger(NAME)
    args, cfg = parse_stage_args(NAME, argv)
    dataset = results_dir(cfg) / "dataset"
    mesh_dir = dataset / MESH_DIR
    if not mesh_dir.is_dir():
        raise FileNotFoundError(f"{mesh_dir} missing; run prepare_dataset first "
                                f"(snakemake results/{cfg.profile}/dataset/)")
    meshes = sorted(p for p in mesh_dir.glob("*.ply") if p.stem != "table")
    if not meshes:
        raise ValueError(f"{mesh_dir}: no object meshes (*.ply)")
    out = results_dir(cfg) / "objects"
    cache = results_dir(cfg) / ".cache" / "coacd"
    with atomic_dir(out) as tmp:
        manifest = {}
        for src in progress(meshes, desc="objects"):
            info = prepare_object(src, tmp / src.stem, cfg, cache_dir=cache)
            manifest[src.stem] = {k: info[k] for k in ("mass", "volume_m3", "extents", "n_hulls", "mass_from")}
            manifest[src.stem]["watertight"] = info["decimation"]["watertight_out"]
        table = mesh_dir / "table.ply"
        if table.exists():
            write_json(tmp / "table.json", table_box(table))
        else:
            log.warning("%s missing: the scene uses sim.table_size", table)
        src_kind = data_source(dataset)
        write_json(tmp / "manifest.json", {"data_source": src_kind, "objects": manifest})
        write_json(tmp / "provenance.json", provenance(cfg, NAME, src_kind, n_objects=len(manifest)))
    log.info("%d objects in %s", len(manifest), out)


if __name__ == "__main__":
    run_stage(main, NAME)
