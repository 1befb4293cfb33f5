"""Shared test helpers. The layers helper's functions come first (the stage loader and the Snakemake dry-run
parser that tests used to copy), each also as a fixture; session fixtures of other helpers go below them.

Determinism (issue 23): importing the package first pins the numerical libraries' CPU code paths
before any test module loads numpy or torch (fullbody_grasp/determinism.py)."""
import fullbody_grasp  # noqa: F401  (first: sets OPENBLAS_CORETYPE, MKL_CBWR, ... before numpy/torch load)
import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from fullbody_grasp.config.loader import REPO_ROOT

_STAGES: dict = {}


def load_stage(name: str, root: Path = REPO_ROOT):
    """``stages/<name>.py`` as a fresh module named ``<name>_stage`` (its ``main`` not run)."""
    spec = importlib.util.spec_from_file_location(f"{name}_stage", Path(root) / "stages" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def dry_run_jobs(text: str) -> set:
    """The rule names of a ``snakemake -n --quiet rules`` listing (its "rule count" lines)."""
    jobs = set()
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[-1].isdigit() and parts[0] not in ("total", "job", "Job", "count"):
            jobs.add(parts[0])
    return jobs


def snakemake_dry_run(targets: list, cwd: Path = REPO_ROOT, extra: tuple = ("--forceall",),
                      config: tuple = ("profile=smoke",)) -> set:
    """The jobs a Snakemake dry run of ``targets`` plans in ``cwd`` (targets before the options: --quiet takes
    several values)."""
    cmd = [sys.executable, "-m", "snakemake", *targets, "-n", "--nolock", *extra, "--cores", "1", "--quiet", "rules"]
    if config:
        cmd += ["--config", *config]
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    return dry_run_jobs(r.stdout + r.stderr)


@pytest.fixture
def stage_loader():
    """``load_stage`` (a fixture for tests that take it as an argument)."""
    return load_stage


@pytest.fixture
def dry_run():
    """``snakemake_dry_run``."""
    return snakemake_dry_run
