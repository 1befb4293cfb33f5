"""Golden-file tests: every table regenerated from a fixed metrics fixture, byte for byte.

To accept an intended change: FBG_UPDATE_GOLDEN=1 pytest tests/report/test_report_tables.py, then
review the diff of tests/golden/tables/ before committing it.
"""
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from fullbody_grasp.config import load_config
from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.report import tables as T
from fullbody_grasp.pipeline.registry import ABLATIONS, TEST_SPLITS

GOLDEN = Path(__file__).parents[1] / "golden"
FIXTURE = GOLDEN / "metrics_fixture" / "eval"
CFG = load_config("smoke", None)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("tables")
    ms = T.load_metrics_set(FIXTURE, "smoke", CFG.eval.baselines, ABLATIONS, TEST_SPLITS)
    paper = T.load_paper_reported(REPO_ROOT / CFG.eval.paper_reported)
    return out, T.write_tables(ms, paper, out)


def test_every_table_written(written):
    out, paths = written
    names = sorted(p.name for p in paths)
    for t in T.TABLES:
        assert f"{t}.tex" in names and f"{t}_vs_paper.tex" in names
    assert {"tab_related.txt", "tab_related.tex", "tables.tex"} <= set(names)


@pytest.mark.parametrize("name", [f"{t}{s}.tex" for t in T.TABLES for s in ("", "_vs_paper")]
                         + ["tab_related.txt", "tab_related.tex", "tab_gt_diagnostics.tex", "tables.tex"])
def test_golden(written, name):
    out, _ = written
    got = (out / name).read_text()
    golden = GOLDEN / "tables" / name
    if os.environ.get("FBG_UPDATE_GOLDEN"):
        golden.write_text(got)
    assert golden.is_file(), f"{golden} missing: run FBG_UPDATE_GOLDEN=1 pytest {__file__}"
    assert got == golden.read_text(), f"{name} differs from {golden}; if intended, update the golden file"


def test_content_rules(written):
    out, _ = written
    ev = (out / "tab_evaluation.tex").read_text()
    # IMoS metrics file says provided: false -> "not provided", never a number
    assert r"IMoS (S10 test set) & \multicolumn{7}{c}{not provided}" in ev
    # Ours beats the baselines in the fixture: bold; a printed tie (GOAL GD 2.3) is bold too
    assert r"Ours & \textbf{0.75} & \textbf{2.3/0.0*}" in ev and r"GOAL & 0.25 & \textbf{2.3}" in ev
    # CR never bold; the lone "Ours (GOAL test set)" row not bold
    assert r"\textbf{0.031}" not in ev
    assert "Ours (GOAL test set) & 0.75 & 2.0/0.0* & 1.5" in ev
    assert "Profile: smoke; data: synthetic" in ev
    vs = (out / "tab_evaluation_vs_paper.tex").read_text()
    assert "IMoS (S10 test set) [not provided] & -- & 0.20 & -- & 16.0" in vs
    ab = (out / "tab_ablation.tex").read_text()
    assert r"$\checkmark$ & $\checkmark$ & $\times$ & \multicolumn{2}{c}{not measured}" in ab   # no_tguid absent
    po = (out / "tab_trajectory_per_object.tex").read_text()
    assert "binoculars & \\multicolumn{2}{c}{not provided}" not in po      # file present, object absent -> --
    assert "binoculars [not in split] & -- & --" in po and "camera & 0.75 & --" in po
    assert r"\textbf" not in po.split(r"\caption")[0]                   # the paper bolds nothing in Tab. 5
    ns = (out / "tab_no_smoothing.tex").read_text()
    assert r"Ours w/o smoothing & 2.5 & \textbf{2.0} & 0.16 & 1.9 & 0.036" in ns


def test_empty_results_say_not_provided_for_baselines_and_not_measured_for_ours(tmp_path):
    ms = T.load_metrics_set(tmp_path / "eval", "smoke", CFG.eval.baselines, ABLATIONS, TEST_SPLITS)
    paper = T.load_paper_reported(REPO_ROOT / CFG.eval.paper_reported)
    ev = T.tab_evaluation(ms, paper)
    assert ev.count("not provided}") == 2 and ev.count("not measured}") == 5   # GOAL, IMoS; GT and ours
    assert "Training budget: unknown" in ev and "data: none (no metrics files found)" in ev
    assert "0.79" not in ev                                     # no paper number leaks into "ours"
    assert "0.79" in T.tab_evaluation(ms, paper, with_paper=True)


def test_bad_paper_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="paper_reported"):
        T.load_paper_reported(tmp_path / "nope.yaml")
    (tmp_path / "p.yaml").write_text("tab_evaluation: {}\n")
    with pytest.raises(ValueError, match="missing table 'tab_ablation'"):
        T.load_paper_reported(tmp_path / "p.yaml")


@pytest.mark.skipif(shutil.which("pdflatex") is None and not os.environ.get("FBG_REQUIRE_PDFLATEX"),
                    reason="pdflatex not installed (CI installs it and sets FBG_REQUIRE_PDFLATEX=1)")
def test_tables_compile_with_pdflatex(written):
    out, _ = written
    assert shutil.which("pdflatex"), "pdflatex missing: apt-get install texlive-latex-base texlive-latex-recommended"
    r = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "tables.tex"], cwd=out,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout[-3000:]
    assert (out / "tables.pdf").stat().st_size > 1000


def test_reference_rows_are_never_bold_nor_compared():
    """Issue 23: bold marks the best among methods; a ground-truth row (a reference, whose GD
    could even be 0 by construction) is never bold and does not take the bold from a method."""
    from fullbody_grasp.report.latex import Column, Row, Section, render

    cols = [Column("gd", "GD", 1, "lower")]
    rows = [Row(["Ground-truth"], {"gd": 0.0}, ranked=False), Row(["GOAL"], {"gd": 6.8}), Row(["Ours"], {"gd": 2.1})]
    tex = render(cols, ["Method"], [Section("A", [rows])], "c", "l", False)
    assert r"Ground-truth & 0.0 \\" in tex and r"Ours & \textbf{2.1}" in tex and r"\textbf{0.0}" not in tex


def test_gt_diagnostics_table_reads_holds_and_replay():
    from fullbody_grasp.report import tables as T

    ms = T.MetricsSet("smoke", FIXTURE, ABLATIONS, list(TEST_SPLITS))
    ms.ground_truth = {"goal_test": {"provided": True, "n_clips": 12, "data_source": "synthetic",
                                     "hold": {"approaching": {"n_holds": 12, "n_success": 3, "n_touched_floor_or_table": 2,
                                                              "n_lost_hand_contact": 9},
                                              "manipulation": {"n_holds": 12, "n_success": 1,
                                                               "n_touched_floor_or_table": 1, "n_lost_hand_contact": 11}},
                                     "replayed": {"object_lift_m": 0.0004, "clip_object_lift_m": 0.15,
                                                  "object_wrist_error_m": 0.12, "final_object_wrist_error_m": 0.2}}}
    tex = T.tab_gt_diagnostics(ms)
    assert r"goal\_test & 12 & 3 & 20 & 3/12 & 1/12 & -- & -- & 0.4 & 150.0 & 120.0 & 200.0 \\" in tex
    assert r"s10\_test & \multicolumn{11}{c}{not computed}" in tex
    ms.ground_truth["goal_test"]["hold_squeezed"] = {"approaching": {"n_holds": 12, "n_success": 8},
                                                     "manipulation": {"n_holds": 12, "n_success": 6}}
    assert r"& 3/12 & 1/12 & 8/12 & 6/12 & 0.4" in T.tab_gt_diagnostics(ms)
