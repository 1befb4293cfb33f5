"""Generate ``dvc.yaml`` from the stage registry, and align Snakemake's and DVC's views.

Outputs are declared ``cache: false``: DVC records their hashes in ``dvc.lock`` but never moves
or re-links the files, so it does not rewrite their timestamps behind Snakemake's back.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import yaml

from ..config.loader import REPO_ROOT
from .registry import DVC_PROFILE, concrete_stages

HEADER = ("# GENERATED from src/fullbody_grasp/pipeline/registry.py by `fbg dvc-gen`; do not edit.\n"
          "# tests/test_pipeline.py fails when this file is stale.\n")


def _path(p: str) -> str:
    return p.rstrip("/")


def dvc_dict(profile: str = DVC_PROFILE) -> dict:
    stages = {}
    for cs in concrete_stages(profile):
        entry: dict = {"cmd": cs.cmd, "deps": [_path(d) for d in cs.deps]}
        entry["params"] = [{"configs/base.yaml": list(cs.config_keys)}]
        entry["outs"] = [{_path(o): {"cache": False}} for o in cs.outs]
        if cs.metrics:
            entry["metrics"] = [{_path(m): {"cache": False}} for m in cs.metrics]
        if cs.plots:
            entry["plots"] = [{_path(m): {"cache": False}} for m in cs.plots]
        stages[cs.rule] = entry
    return {"stages": stages}


def dvc_text(profile: str = DVC_PROFILE) -> str:
    return HEADER + yaml.safe_dump(dvc_dict(profile), sort_keys=False, width=120)


def write_dvc_yaml(path: Path | None = None, profile: str = DVC_PROFILE) -> Path:
    path = Path(path) if path else REPO_ROOT / "dvc.yaml"
    path.write_text(dvc_text(profile))
    return path


def workflow_root(start: Path | None = None) -> Path:
    """The checkout to act on: the current directory (or a parent) holding a Snakefile and dvc.yaml,
    else the one this package was imported from. (An installed package may come from another
    checkout than the one the user stands in, e.g. a copy of the repository using the same venv.)"""
    here = Path(start or Path.cwd()).resolve()
    for d in [here, *here.parents]:
        if (d / "Snakefile").is_file() and (d / "dvc.yaml").is_file():
            return d
    return REPO_ROOT


def align(profile: str = DVC_PROFILE, targets: list[str] | None = None, root: Path | None = None) -> None:
    """After Snakemake or `dvc repro` ran to completion: make each tool see the other's outputs.

    1. ``snakemake --touch``: Snakemake marks existing outputs as current (it cannot see DVC runs).
    2. ``dvc commit --force``: DVC records the outputs' hashes in dvc.lock (it cannot see Snakemake runs).
    Never run while either tool is running.
    """
    root = Path(root) if root else workflow_root()
    run = lambda cmd: subprocess.run(cmd, cwd=root, check=True)  # noqa: E731
    # targets before --config: --config takes every following word as a key=value pair
    snk = [sys.executable, "-m", "snakemake", "--touch", "--cores", "1", "--quiet"] + (targets or ["all"])
    run(snk + ["--config", f"profile={profile}"])
    if profile == DVC_PROFILE:
        run(["dvc", "commit", "--force", "--quiet"])
