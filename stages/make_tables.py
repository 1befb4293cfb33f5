#!/usr/bin/env python
"""Stage make_tables: the paper's tables regenerated from our metrics files.

Reads ``results/<p>/eval/{<variant>,ground_truth,baselines/<name>}/<split>/metrics.json`` (layout:
``fullbody_grasp.eval.results``), writes ``paper_tables/<p>/``: ``tab_evaluation.tex`` (Tab. 1),
``tab_ablation.tex`` (Tab. 3), ``tab_no_smoothing.tex`` (Tab. 4), ``tab_trajectory_per_object.tex``
(Tab. 5), each also as ``*_vs_paper.tex`` with the paper's numbers beside ours, ``tab_related.txt``
/ ``.tex`` (Tab. 2), ``tables.tex`` (a document that inputs them all) and ``provenance.json``.

Every expected metrics file must exist (the evaluate stages write one even for a baseline
without outputs, marked not provided); a missing one fails with the list of files and the stage
that makes each. ``--allow-missing`` renders anyway, the missing rows reading "not provided".
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.config.loader import REPO_ROOT  # noqa: E402
from fullbody_grasp.eval import results  # noqa: E402
from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.registry import ABLATIONS, TEST_SPLITS  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402
from fullbody_grasp.report import tables  # noqa: E402

NAME = "make_tables"


def _own_args(p):
    p.add_argument("--allow-missing", action="store_true",
                   help="render even when metrics files are missing (their rows read 'not provided')")


def parse(argv=None):
    return parse_stage_args(NAME, argv, variants=False, splits=False, add_args=_own_args)


def expected_inputs(eval_root: Path, baselines: list) -> dict:
    """Every metrics file the tables read -> the stage that writes it."""
    need = {}
    for v in ABLATIONS.variants:
        for s in TEST_SPLITS:
            need[results.ours_path(eval_root, v, s)] = f"evaluate (variant {v}, split {s})"
    for s in TEST_SPLITS:
        need[results.ground_truth_path(eval_root, s)] = f"evaluate_ground_truth (split {s})"
    for name, _phase, split in baselines:
        need[results.baseline_path(eval_root, name, split)] = f"evaluate_baselines ({name}, {split})"
    return need


def main(argv=None) -> None:
    log = get_logger(NAME)
    args, cfg = parse(argv)
    eval_root = results_dir(cfg) / "eval"
    missing = {p: st for p, st in expected_inputs(eval_root, cfg.eval.baselines).items() if not p.is_file()}
    if missing and not args.allow_missing:
        lines = "\n  ".join(f"{p.relative_to(REPO_ROOT)}  (made by {st})" for p, st in missing.items())
        raise FileNotFoundError(f"{len(missing)} metrics file(s) missing:\n  {lines}\nRun those stages first "
                                f"(snakemake paper_tables/{cfg.profile}/tables.tex), or pass --allow-missing.")
    for p in missing:
        log.warning("missing %s: its rows read 'not provided'", p.relative_to(REPO_ROOT))
    ms = tables.load_metrics_set(eval_root, cfg.profile, cfg.eval.baselines, ABLATIONS, TEST_SPLITS)
    paper = tables.load_paper_reported(REPO_ROOT / cfg.eval.paper_reported)
    sources = sorted({str(d.get("data_source")) for d in ms.found() if d.get("provided")})
    with atomic_dir(REPO_ROOT / "paper_tables" / cfg.profile) as tmp:
        written = tables.write_tables(ms, paper, tmp)
        write_json(tmp / "provenance.json", provenance(
            cfg, NAME, ", ".join(sources) or "none", inputs=[str(p.relative_to(REPO_ROOT))
                                                            for p in expected_inputs(eval_root, cfg.eval.baselines)
                                                            if p not in missing],
            missing=[str(p.relative_to(REPO_ROOT)) for p in missing]))
    log.info("wrote %d files to paper_tables/%s/", len(written) + 1, cfg.profile)


if __name__ == "__main__":
    run_stage(main, NAME)
