#!/usr/bin/env python
"""Stage train_fullbody_prior: the fullbody skill prior (paper Sec. 4.1) with ASE on rsl-rl; see fullbody_grasp.pipeline.training.

Reads results/<p>/{humanoid,preprocessed,objects}/; writes results/<p>/priors/fullbody/ (checkpoints
model_<it>.pt, config.yaml, tensorboard events, env.json, summary.json, provenance.json) and
reports/<p>/figures/train_fullbody_prior.png. A killed run resumes from its last checkpoint.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.pipeline.stage import run_stage  # noqa: E402
from fullbody_grasp.pipeline.training import run_prior_training  # noqa: E402

NAME = "train_fullbody_prior"


def main(argv=None) -> None:
    run_prior_training(NAME, "fullbody", argv)


if __name__ == "__main__":
    run_stage(main, NAME)
