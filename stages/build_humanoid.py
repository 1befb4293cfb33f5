#!/usr/bin/env python
"""Stage build_humanoid: the simulated SMPL-X humanoid (paper supp. "Simulation environment").

Reads ``results/<p>/body_model/smplx/SMPLX_NEUTRAL.npz`` and the training split's joint statistics
``results/<p>/preprocessed/pose_stats.npz`` (joint limits); writes ``results/<p>/humanoid/``:
``humanoid.xml`` (MJCF), ``meshes/*.stl`` (ankle/foot hulls), ``summary.json``, ``provenance.json``,
and ``reports/<p>/figures/humanoid.png`` (the collision geometry).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.bodymodel.model import model_file, validate_model_file  # noqa: E402
from fullbody_grasp.humanoid.build import build_humanoid  # noqa: E402
from fullbody_grasp.humanoid.render import render_humanoid  # noqa: E402
from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.stage import (atomic_dir, parse_stage_args, provenance, reports_dir,  # noqa: E402
                                           results_dir, run_stage, write_json)
from fullbody_grasp.files import read_json  # noqa: E402

NAME = "build_humanoid"


def _source(folder: Path) -> str:
    p = folder / "provenance.json"
    return read_json(p).get("data_source", "unknown") if p.is_file() else "unknown"


def main(argv=None) -> None:
    log = get_logger(NAME)
    args, cfg = parse_stage_args(NAME, argv)
    res = results_dir(cfg)
    body_dir, pre_dir = res / "body_model", res / "preprocessed"
    mfile = validate_model_file(model_file(body_dir))
    stats = pre_dir / "pose_stats.npz"
    if not stats.is_file():
        raise FileNotFoundError(f"{stats}: joint statistics of the training data not found; run the preprocess "
                                f"stage first (snakemake results/{cfg.profile}/preprocessed)")
    out = res / "humanoid"
    with atomic_dir(out) as tmp:
        summary = build_humanoid(mfile, cfg.humanoid, tmp, pose_stats=stats)
        summary["body_model_source"] = _source(body_dir)
        write_json(tmp / "summary.json", summary)
        write_json(tmp / "provenance.json", provenance(cfg, NAME, _source(pre_dir), body_model_source=_source(body_dir),
                                                       model_file=str(mfile), pose_stats=str(stats)))
        fig = render_humanoid(summary, tmp, reports_dir(cfg) / "figures" / "humanoid.png")
    log.info("humanoid in %s: %d + %d DoF, %.1f kg; figure %s", out, summary["dof"]["body"], summary["dof"]["hand"],
             summary["total_mass"], fig)


if __name__ == "__main__":
    run_stage(main, NAME)
