"""Runtime helpers shared by every ``stages/*.py`` command.

A stage: parse ``--profile/--variant/--split/--set key=value``, load the config (failing before
any work on a bad key), write into a temporary folder, then move it into place atomically, so a
failed stage leaves nothing partial behind. Each output folder holds ``provenance.json``: the
data source, the profile, the resolved config, the git commit.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Optional

from ..config import Config, ConfigError, available, dump_config, load_config, to_dict
from ..config.loader import REPO_ROOT
from ..log import get_logger, setup_logging
from .registry import TEST_SPLITS, stage_by_name


def stage_parser(name: str, variants: bool = False, splits: bool = False, add_args=None) -> argparse.ArgumentParser:
    """The common command line of a stage; ``add_args(parser)`` adds the stage's own flags."""
    st = stage_by_name(name)
    p = argparse.ArgumentParser(prog=f"stages/{name}.py", description=st.doc,
                                epilog="Outputs: " + ", ".join(st.outs + st.metrics + st.plots))
    p.add_argument("--profile", default="smoke", help=f"scale profile: {', '.join(available('profiles'))}")
    if variants:
        p.add_argument("--variant", default="full", help=f"ablation variant: {', '.join(available('ablations'))}")
    if splits:
        p.add_argument("--split", required=True, choices=TEST_SPLITS, help="test split")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set data.grab_root=/data/GRAB (repeatable)")
    if add_args is not None:
        add_args(p)
    return p


def parse_stage_args(name: str, argv=None, variants: bool = False, splits: bool = False, add_args=None):
    """Parse args and load the config; exits with a clear message (code 2) on a config error.
    ``add_args(parser)`` adds the stage's own flags (see ``stage_parser``)."""
    setup_logging()
    args = stage_parser(name, variants, splits, add_args).parse_args(argv)
    try:
        cfg = load_config(args.profile, getattr(args, "variant", "full"), args.overrides)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        raise SystemExit(2)
    return args, cfg


def results_dir(cfg: Config) -> Path:
    return REPO_ROOT / "results" / cfg.profile


def reports_dir(cfg: Config) -> Path:
    return REPO_ROOT / "reports" / cfg.profile


# what the pipeline writes into the repository: not code. A commit that only adds these (the default
# job's committed outputs) does not change the code version an output names, and regenerating
# them does not make the tree "dirty" (so a fresh clone's make run rewrites them byte for byte).
OUTPUT_PATHS = ("reports", "paper_tables", "dvc.lock", "pipelines/*/dvc.lock")
# nor do what no stage reads: the docs, the README, the tests, the helper scripts, CI, and the GPU
# campaign's committed checkpoints and ledger (models/: the campaign reads them, the smoke DAG does not).
# A commit of any of these leaves the smoke outputs byte for byte as they were.
NOT_CODE_PATHS = OUTPUT_PATHS + ("docs", "README.md", "models", "tests", "scripts", ".ci")


def _git(*args: str) -> str:
    r = subprocess.run(["git", *args], cwd=REPO_ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise OSError(r.stderr.strip())
    return r.stdout.strip()


def git_commit() -> str:
    """The code version: the newest commit that changed anything but the pipeline's committed
    outputs and what no stage reads (``NOT_CODE_PATHS``), "-dirty" if code or config differs from it."""
    excl = [f":(exclude){p}" for p in NOT_CODE_PATHS]
    try:
        sha = _git("log", "-1", "--format=%H", "--", ".", *excl) or _git("rev-parse", "HEAD")
        dirty = _git("status", "--porcelain", "--untracked-files=no", "--", ".", *excl)
        return sha + ("-dirty" if dirty else "")
    except OSError:
        return "unknown"


def code_date(commit: str) -> str:
    """The code commit's date (UTC ISO), the one timestamp an output carries: the time a stage ran
    would make every output differ between two runs of the same code (docs/decisions.md,
    "Determinism across machines")."""
    try:
        return _git("show", "-s", "--format=%cI", commit.removesuffix("-dirty"))
    except OSError:
        return "unknown"


def provenance(cfg: Config, stage: str, data_source: str, **extra) -> dict:
    """What every output says about itself: stage, profile, data source, config, code version (no
    wall-clock time: the same code and config give the same bytes)."""
    commit = git_commit()
    return {"stage": stage, "profile": cfg.profile, "variant": cfg.variant.name, "data_source": data_source,
            "git_commit": commit, "code_date": code_date(commit), **extra, "config": to_dict(cfg)}


def write_json(path: Path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=2, sort_keys=False, default=str) + "\n")


@contextmanager
def atomic_dir(final: Path) -> Iterator[Path]:
    """Yield a temporary sibling folder; on success replace ``final`` with it, on error delete it."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".{final.name}.tmp-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if final.exists():
        shutil.rmtree(final)
    tmp.rename(final)


def run_stage(main, name: str) -> None:
    """Run a stage's main(); turn expected input errors into one clear line and exit code 1."""
    log = get_logger(name)
    t0 = time.time()
    try:
        main()
    except (FileNotFoundError, ValueError, KeyError) as e:
        log.error("%s failed: %s", name, e)
        raise SystemExit(1)
    log.info("%s done in %.1f s", name, time.time() - t0)
