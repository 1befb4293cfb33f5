"""stages/make_tables.py: fails clearly on missing inputs, renders a complete fixture."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import load_stage
from fullbody_grasp.config.loader import REPO_ROOT

FIXTURE = Path(__file__).parents[1] / "golden" / "metrics_fixture" / "eval"


def _stage(tmp_path, monkeypatch):
    mod = load_stage("make_tables")
    (tmp_path / "configs").mkdir()
    shutil.copy(REPO_ROOT / "configs" / "paper_reported.yaml", tmp_path / "configs")
    monkeypatch.setattr(mod, "REPO_ROOT", tmp_path)
    monkeypatch.setattr(mod, "results_dir", lambda cfg: tmp_path / "results" / cfg.profile)
    return mod


def test_help():
    r = subprocess.run([sys.executable, "stages/make_tables.py", "--help"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "--allow-missing" in r.stdout


def test_missing_inputs_fail_with_the_list(tmp_path, monkeypatch):
    mod = _stage(tmp_path, monkeypatch)
    with pytest.raises(FileNotFoundError, match=r"(?s)12 metrics file\(s\) missing.*evaluate_baselines \(imos, s10_test\)"):
        mod.main(["--profile", "smoke"])
    assert not (tmp_path / "paper_tables" / "smoke").exists()        # nothing partial written


def test_renders_fixture_with_allow_missing(tmp_path, monkeypatch):
    mod = _stage(tmp_path, monkeypatch)
    shutil.copytree(FIXTURE, tmp_path / "results" / "smoke" / "eval")
    for d in ("priors", "hoi"):                     # the training summaries: the budget the captions state
        shutil.copytree(FIXTURE.parent / d, tmp_path / "results" / "smoke" / d)
    with pytest.raises(FileNotFoundError, match="no_tguid"):          # the fixture lacks no_tguid and s10 ablations
        mod.main(["--profile", "smoke"])
    mod.main(["--profile", "smoke", "--allow-missing"])
    out = tmp_path / "paper_tables" / "smoke"
    assert (out / "tab_evaluation.tex").read_text() == (Path(__file__).parents[1] / "golden/tables/tab_evaluation.tex").read_text()
    assert (out / "provenance.json").is_file()
