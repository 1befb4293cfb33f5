"""``fbg trace`` (report/trace.py): every cell of Tab. 1 and Tab. 3 traces, in four lines, to the metrics key
that holds its number, the rule, the stage and a function that exists, and config keys the config has; the
metrics documents record the ``computed_by`` entries it reads (eval/computed_by.py, results.metrics_doc)."""
import importlib
import json
import shutil
from pathlib import Path

import pytest

from fullbody_grasp.cli import main
from fullbody_grasp.config import load_config
from fullbody_grasp.config.ablations import resolved
from fullbody_grasp.config.loader import CONFIG_DIR
from fullbody_grasp.eval import results
from fullbody_grasp.pipeline.registry import ABLATIONS, TEST_SPLITS
from fullbody_grasp.report import tables as T
from fullbody_grasp.report import trace

FIXTURE = Path(__file__).parents[1] / "golden" / "metrics_fixture" / "eval"
CFG = load_config("smoke")


def _eval_root(tmp_path) -> Path:
    """Every metrics file Tab. 1 and Tab. 3 read, written through ``results.metrics_doc`` (numbers from the fixture)."""
    root = tmp_path / "eval"
    full = json.loads((FIXTURE / "full" / "goal_test" / "metrics.json").read_text())
    for v in ABLATIONS.variants:
        for s in TEST_SPLITS:
            src = FIXTURE / v / s / "metrics.json"
            d = json.loads(src.read_text()) if src.is_file() else full
            doc = results.metrics_doc("ours", s, "smoke", "synthetic", d["phases"], variant=v,
                                      phases_unsmoothed=d.get("phases_unsmoothed"), per_object=d.get("per_object"))
            results.ours_path(root, v, s).parent.mkdir(parents=True, exist_ok=True)
            results.ours_path(root, v, s).write_text(json.dumps(doc))
    for s in TEST_SPLITS:
        d = json.loads((FIXTURE / "ground_truth" / s / "metrics.json").read_text())
        p = results.ground_truth_path(root, s)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(results.metrics_doc("ground_truth", s, "smoke", "synthetic", d["phases"])))
    goal = json.loads((FIXTURE / "baselines" / "goal" / "goal_test" / "metrics.json").read_text())
    for name, split, doc in (("goal", "goal_test", results.metrics_doc("goal", "goal_test", "smoke", "synthetic",
                                                                       goal["phases"])),
                             ("imos", "s10_test", results.not_provided_doc("imos", "s10_test", "smoke", "no files"))):
        p = results.baseline_path(root, name, split)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(json.dumps(doc))
    return root


def _function_exists(dotted: str) -> bool:
    mod, name = dotted.rsplit(".", 1)
    return hasattr(importlib.import_module(mod), name)


@pytest.mark.parametrize("table", ["tab_evaluation", "tab_ablation"])
def test_every_cell_traces_in_four_lines(tmp_path, table):
    root = _eval_root(tmp_path)
    ms = T.load_metrics_set(root, "smoke", CFG.eval.baselines, ABLATIONS, TEST_SPLITS)
    cells = trace.cells(table, ABLATIONS)
    assert len(cells) == (7 * 7 if table == "tab_evaluation" else 4 * (2 + 3))
    for row, col in cells:
        lines = trace.trace(table, row, col, root, ABLATIONS, tmp_path, CONFIG_DIR)
        assert len(lines) == 4 and [ln.split(":")[0] for ln in lines] == ["metrics", "rule", "stage", "config"]
        keys = lines[3].split(":", 1)[1].split("(")[0]
        for k in [k.strip() for k in keys.split(",") if k.strip()]:
            resolved(CFG, k)                                # every named config key exists
        if col in ABLATIONS.columns:
            assert ("-> check" if ABLATIONS.flag(row, col) else "-> cross") in lines[0]
            continue
        if table == "tab_evaluation" and row == "manipulation_s10/imos":
            assert "not provided" in lines[0]
            continue
        fn = lines[2].split("-> ")[1].split(" ")[0]
        assert _function_exists(fn), fn
        # the traced JSON key holds exactly the number the table shows
        method_split = {r[0]: (r[4], r[5], r[6]) for r in T.EVAL_ROWS}
        if table == "tab_evaluation":
            method, split, phase = method_split[row]
            doc = T.row_doc(ms, method, split)
        else:
            doc, phase = ms.ours[(row, T.ABLATION_SPLIT)], "manipulation"
        assert f"phases.{phase}.{col} = {T._values(doc, phase).get(col)!r}" in lines[0]


def test_trace_names_the_stage_and_rule_of_the_method(tmp_path):
    root = _eval_root(tmp_path)
    ours = trace.trace("tab_ablation", "full", "success", root, ABLATIONS, tmp_path, CONFIG_DIR)
    assert "eval/full/goal_test/metrics.json : phases.manipulation.success" in ours[0]
    assert ours[2].startswith("stage:   evaluate (variant full") and "eval.rollout.sim_success" in ours[2]
    assert "eval.success_hold_seconds" in ours[3]
    gt = trace.trace("tab_evaluation", "approaching/ground_truth", "success", root, ABLATIONS, tmp_path, CONFIG_DIR)
    assert gt[2].startswith("stage:   evaluate_ground_truth") and "eval.hold.kinematic_success" in gt[2]
    gd = trace.trace("tab_evaluation", "manipulation_goal/ours", "gd", root, ABLATIONS, tmp_path, CONFIG_DIR)
    assert "gd_sim" in gd[0] and "eval.metrics.ground_distance" in gd[2] and "eval.smoothing_sigma_frames" in gd[3]


def test_trace_errors_say_what_to_do(tmp_path):
    root = _eval_root(tmp_path)
    with pytest.raises(trace.TraceError, match="rows: none, decoupling"):
        trace.trace("tab_ablation", "nope", "success", root, ABLATIONS, tmp_path, CONFIG_DIR)
    with pytest.raises(trace.TraceError, match="columns: success"):
        trace.trace("tab_evaluation", "approaching/ours", "speed", root, ABLATIONS, tmp_path, CONFIG_DIR)
    shutil.rmtree(root / "full")
    with pytest.raises(trace.TraceError, match="run its evaluate stage"):
        trace.trace("tab_ablation", "full", "ttr", root, ABLATIONS, tmp_path, CONFIG_DIR)
    old = json.loads((FIXTURE / "none" / "goal_test" / "metrics.json").read_text())     # written before computed_by
    results.ours_path(root, "none", "goal_test").write_text(json.dumps(old))
    with pytest.raises(trace.TraceError, match="computed_by"):
        trace.trace("tab_ablation", "none", "ttr", root, ABLATIONS, tmp_path, CONFIG_DIR)


def test_cli_trace_lists_cells(capsys):
    assert main(["trace", "tab_ablation", "--list"]) == 0
    out = capsys.readouterr().out
    assert "rows:    none, decoupling, no_tguid, full" in out and "variant.target_guidance" in out
    assert main(["trace", "tab_ablation", "full", "decoupling"]) == 0
    assert capsys.readouterr().out.count("\n") == 4
