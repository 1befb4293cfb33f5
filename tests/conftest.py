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


# ---- scheduling on pytest-xdist workers (make test: -n 2 --dist loadfile) --------------------------
# The longest test files start first, one per worker, instead of last: xdist's loadfile queue orders
# files by their number of tests, which put the one-test e2e DAG run (~17 min of a 30 min suite) at the
# end (fresh clone, 2 cores: reports/bench_make_run.json). Order only: a file's tests stay together and
# in their own order, and no test depends on another file's.
LONGEST_FIRST = ("pipeline/test_e2e_smoke.py", "pipeline/test_pipeline_sharing.py", "tasks/test_hoi_env.py")


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):    # pytest-xdist loaded: keep the order below
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(config, items):
    def rank(item) -> int:
        path = item.nodeid.split("::")[0]
        return next((i for i, f in enumerate(LONGEST_FIRST) if path.endswith(f)), len(LONGEST_FIRST))

    items.sort(key=rank)   # stable: the rest keep the collection order
