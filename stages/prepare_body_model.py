#!/usr/bin/env python
"""Stage prepare_body_model: the SMPL-X model file every later stage reads.

With ``data.smplx_model_dir`` set: validate the user's SMPLX_NEUTRAL.npz and copy it; otherwise
write the synthetic stand-in (``fullbody_grasp.bodymodel.synthetic``). Outputs
``results/<p>/body_model/{smplx/SMPLX_NEUTRAL.npz, provenance.json}`` and
``reports/<p>/figures/body_model.png``.
"""
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.bodymodel.model import MODEL_FILE, create_body_model, validate_model_file  # noqa: E402
from fullbody_grasp.bodymodel.render import render_body_model  # noqa: E402
from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx  # noqa: E402
from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.stage import (atomic_dir, parse_stage_args, provenance, reports_dir,  # noqa: E402
                                           results_dir, run_stage, write_json)

NAME = "prepare_body_model"


def main(argv=None) -> None:
    import numpy as np
    import torch

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse_stage_args(NAME, argv)
    out = results_dir(cfg) / "body_model"
    with atomic_dir(out) as tmp:
        dst = tmp / MODEL_FILE
        dst.parent.mkdir(parents=True)
        if cfg.data.smplx_model_dir:
            src = validate_model_file(cfg.data.smplx_model_dir)
            shutil.copyfile(src, dst)
            source, origin = "smplx", str(src)
        else:
            write_synthetic_smplx(dst, seed=cfg.run.seed)
            source, origin = "synthetic", f"fullbody_grasp.bodymodel.synthetic (seed {cfg.run.seed})"
        validate_model_file(dst)
        model = create_body_model(tmp)
        fig = reports_dir(cfg) / "figures" / "body_model.png"
        render_body_model(model, fig, title=f"SMPL-X body model ({source}; {cfg.profile})",
                          grasp_dir=np.load(dst)["hands_componentsr"][0])
        write_json(tmp / "provenance.json", provenance(cfg, NAME, source, model_origin=origin,
                                                       model_file=str(MODEL_FILE)))
    log.info("body model (%s) in %s, figure %s", source, out, fig)


if __name__ == "__main__":
    run_stage(main, NAME)
