#!/usr/bin/env python
"""Stage train_hoi_stage1: the hand-object policy (paper Sec. 4.2), stage 1 of 2, per ablation variant; see fullbody_grasp.pipeline.training.

Stage 1: object fixed to the table (variant.two_stage; one-stage variants: object free), from scratch.
Reads results/<p>/{humanoid,preprocessed,objects,priors}/; writes results/<p>/hoi/<v>/stage1/
(checkpoints, policy.pt, env.json, summary.json, provenance.json, tensorboard events) and
reports/<p>/figures/train_hoi_stage1_<v>.png. A killed run resumes from its last checkpoint.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.pipeline.stage import run_stage  # noqa: E402
from fullbody_grasp.pipeline.training import run_hoi_training  # noqa: E402

NAME = "train_hoi_stage1"


def main(argv=None) -> None:
    run_hoi_training(NAME, 1, argv)


if __name__ == "__main__":
    run_stage(main, NAME)
