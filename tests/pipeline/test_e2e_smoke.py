"""End to end: the smoke DAG on a fresh copy of the repository.

`snakemake all` completes; then `fbg align`; then `dvc status` is clean and `dvc repro` has
nothing to do; and a second `snakemake all` has nothing to do either. Runs in a temporary copy
(tracked files only) so it never touches the working tree's results/.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from checkout_copy import copy_checkout
from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.pipeline.registry import all_outputs

pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent


def _run(cmd, cwd, timeout=1800):
    env = dict(os.environ, PATH=f"{BIN}:{os.environ.get('PATH', '')}", GIT_PYTHON_REFRESH="quiet",
               FBG_NO_PROGRESS="1")
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert r.returncode == 0, f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-5000:]}"
    return r.stdout + r.stderr


@pytest.fixture(scope="module")
def fresh_copy(tmp_path_factory):
    return copy_checkout(tmp_path_factory.mktemp("repo"))


def _check_renders(d: Path, report: str) -> None:
    """render_rollouts: one MP4 frame per policy step of the longer row, stills in the report,
    an .npz + .rrd export per rollout."""
    import json

    import numpy as np

    from fullbody_grasp.report.render import count_mp4_frames

    for split in ("goal_test", "s10_test"):
        index = json.loads((d / f"reports/smoke/renders/{split}/index.json").read_text())
        roll = np.load(d / f"results/smoke/eval/full/{split}/rollouts.npz")
        assert len(index["clips"]) == len(roll["clip"]) > 0
        for c, n in zip(index["clips"], roll["n_frames"]):
            mp4 = d / f"reports/smoke/renders/{split}" / c["files"][0]
            assert c["frames_per_row"][0] == int(n) and count_mp4_frames(mp4) == c["frames"] == max(c["frames_per_row"])
            assert f"renders/{split}/{c['files'][2]}" in report and f"renders/{split}/{c['files'][0]}" in report
            assert all((d / e).is_file() for e in c["exports"]), c["exports"]


def test_smoke_dag_end_to_end(fresh_copy):
    d = fresh_copy
    _run([str(BIN / "snakemake"), "all", "--cores", "2"], d)
    for out in all_outputs("smoke"):
        assert (d / out.rstrip("/")).exists(), f"snakemake all did not produce {out}"
    report = (d / "reports/smoke/report.md").read_text()
    assert "data: **synthetic**" in report and ".gif" in report, report[:2000]
    _check_renders(d, report)
    if shutil.which("pdflatex") or os.environ.get("FBG_REQUIRE_PDFLATEX"):   # the generated tables compile
        assert shutil.which("pdflatex"), "pdflatex missing: apt-get install texlive-latex-base texlive-latex-recommended"
        texdir = shutil.copytree(d / "paper_tables/smoke", d.parent / "tex_check")   # outputs stay untouched
        tex = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "tables.tex"],
                             cwd=texdir, capture_output=True, text=True, timeout=300)
        assert tex.returncode == 0, tex.stdout[-3000:]
    _run([str(BIN / "fbg"), "align"], d)
    status = _run([str(BIN / "dvc"), "status"], d)
    assert "up to date" in status.lower() or "changed" not in status.lower(), status
    repro = _run([str(BIN / "dvc"), "repro"], d)
    assert "didn't change" in repro or "up to date" in repro.lower(), repro
    again = _run([str(BIN / "snakemake"), "all", "--cores", "2", "-n"], d)
    assert "Nothing to be done" in again, again
