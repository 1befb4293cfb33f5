"""End to end: the smoke DAG on a fresh copy of the repository.

`snakemake all` completes; then `fbg align`; then `dvc status` is clean and `dvc repro` has
nothing to do; and a second `snakemake all` has nothing to do either. Runs in a temporary copy
(tracked files only) so it never touches the working tree's results/.

It is also the cross-machine determinism check of issue 23: the copy's freshly generated tables,
report and metrics must equal the committed ones byte for byte (provenance.json up to the two keys
that name the copy's own git commit). Run by CI on another machine with a fresh environment from the
lock, a difference means either that the committed outputs are stale (regenerate them from a fresh
clone's `make run`, README "Reproducing the committed outputs") or that a run depends on the machine.
Images and videos are left out of the byte comparison: Mesa's CPU rasteriser (llvmpipe) may round
differently on another CPU's vector width, and they are drawn from the compared numbers.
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


# the committed outputs compared byte for byte: every tracked file of these folders but the images
COMPARED_DIRS = ("paper_tables/smoke", "reports/smoke")
NOT_COMPARED = (".png", ".gif", ".mp4", ".snakemake_timestamp")
COPY_NAMES = ("git_commit", "code_date")   # name the copy's own commit, not the code's content


def _committed_outputs() -> list[str]:
    out = subprocess.run(["git", "ls-files", *COMPARED_DIRS], cwd=REPO_ROOT, capture_output=True, text=True,
                         check=True).stdout.split()
    return [f for f in out if not f.endswith(NOT_COMPARED)]


def _normalised(path: Path) -> bytes:
    import json

    raw = path.read_bytes()
    if path.name != "provenance.json":
        return raw
    d = json.loads(raw)
    for k in COPY_NAMES:
        d.pop(k, None)
    return json.dumps(d, indent=1, sort_keys=True).encode()


def _first_difference(a: bytes, b: bytes) -> str:
    la, lb = a.decode(errors="replace").splitlines(), b.decode(errors="replace").splitlines()
    for i, (x, y) in enumerate(zip(la, lb)):
        if x != y:
            return f"line {i + 1}: committed {x[:160]!r} vs fresh {y[:160]!r}"
    return f"lengths {len(la)} vs {len(lb)} lines"


def output_differences(fresh: Path) -> list[str]:
    """The committed outputs (this checkout) that the fresh run in ``fresh`` did not reproduce."""
    diffs = []
    for f in _committed_outputs():
        new = fresh / f
        if not new.is_file():
            diffs.append(f"{f}: not produced by the fresh run")
            continue
        a, b = _normalised(REPO_ROOT / f), _normalised(new)
        if a != b:
            diffs.append(f"{f}: {_first_difference(a, b)}")
    return diffs


def test_smoke_dag_end_to_end(fresh_copy):
    d = fresh_copy
    _run([str(BIN / "snakemake"), "all", "--cores", "2"], d)
    for out in all_outputs("smoke"):
        assert (d / out.rstrip("/")).exists(), f"snakemake all did not produce {out}"
    report = (d / "reports/smoke/report.md").read_text()
    assert "data: **synthetic**" in report and ".gif" in report, report[:2000]
    _check_renders(d, report)
    compared = _committed_outputs()
    assert len(compared) >= 15, compared    # the tables, report.md, metrics and render indexes
    diffs = output_differences(d)
    assert not diffs, (
        f"{len(diffs)} of {len(compared)} committed outputs differ from this fresh run of the smoke DAG:\n"
        + "\n".join(diffs[:20])
        + "\nEither the committed outputs are stale (regenerate them from a fresh clone: README, "
          "'Reproducing the committed outputs') or a stage depends on the machine (docs/decisions.md, "
          "'Determinism across machines').")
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
