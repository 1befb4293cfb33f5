#!/usr/bin/env python
"""Stage evaluate_priors: the skill of the frozen body and hand priors (issue 13; fullbody_grasp.eval.priors).

Reads ``results/<p>/{humanoid,preprocessed,objects,priors/body,priors/hand}/``; writes
``reports/<p>/priors/metrics.json`` (DVC metrics: body target errors on held-out random targets,
fall rate; hand discriminator scores on held-out references vs rollouts, grasp-closure probe),
``reports/<p>/priors/provenance.json`` and the figure ``reports/<p>/priors/skill.png``.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.pipeline.stage import (atomic_dir, parse_stage_args, provenance, reports_dir,  # noqa: E402
                                           results_dir, run_stage, write_json)

NAME = "evaluate_priors"


def main(argv=None) -> None:
    import torch

    from fullbody_grasp.eval.priors import evaluate_priors, plot_prior_skill
    from fullbody_grasp.log import get_logger
    from fullbody_grasp.tasks.envs.base import check_device

    log = get_logger(NAME)
    args, cfg = parse_stage_args(NAME, argv)
    device = check_device(cfg.run.device)
    if device == "cpu":
        torch.set_num_threads(1)
    torch.manual_seed(cfg.run.seed)
    res = results_dir(cfg)
    metrics, braw, hraw = evaluate_priors(cfg, res, device)
    final = reports_dir(cfg) / "priors"
    with atomic_dir(final) as out:
        plot_prior_skill(braw, hraw, out / "skill.png", f"prior skill ({cfg.profile}, {metrics['data_source']} data)",
                         list(cfg.prior_eval.within_m))
        write_json(out / "metrics.json", metrics)
        write_json(out / "provenance.json", provenance(cfg, NAME, metrics["data_source"]))
    b, g = metrics["body"], metrics["hand"]["grasp"]
    log.info("body prior: root error median %s m, wrist %s m, fall rate %.2f; hand: D ref %.2f vs rollout %.2f, "
             "closure %.2f (open hand %.2f) -> %s, %s", b["root_error"]["median_m"], b["wrist_error"]["median_m"],
             b["fall_rate"], metrics["hand"]["style"]["disc_reference_mean"],
             metrics["hand"]["style"]["disc_rollout_mean"], g["closure_rate"], g["closure_rate_open_hand"],
             final / "metrics.json", final / "skill.png")


if __name__ == "__main__":
    run_stage(main, NAME)
