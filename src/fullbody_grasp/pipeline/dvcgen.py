"""Generate ``dvc.yaml`` from the stage registry, align Snakemake's and DVC's views, and share
a profile's outputs through a DVC remote (``fbg push`` / ``fbg pull``).

Outputs under ``results/`` are DVC-cached (``registry.dvc_cache``), so ``dvc push`` sends them;
reports and tables travel in git. DVC's default link type (reflink, else copy) re-creates a cached
single-file output when it commits it, which gives the file a new mtime behind Snakemake's back;
``align`` therefore commits first and lets ``snakemake --touch`` restore the DAG order of the
timestamps afterwards (also after ``dvc pull``, which writes files in no particular order).

The default job's profile (``DVC_PROFILE``) is recorded in ``dvc.yaml``; any other profile gets its
own pipeline file ``pipelines/<profile>/dvc.yaml`` (``wdir: ../..``, written by ``fbg dvc-gen
--profile P`` or the first ``fbg align --profile P``), so ``dvc repro`` (which reads ./dvc.yaml)
never starts a paper-scale run by accident.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import yaml

from ..config.loader import REPO_ROOT
from .registry import DVC_PROFILE, concrete_stages, dvc_cache
from .remote import NoRemote, check_remote, dvc_remotes, workflow_root  # noqa: F401  (NoRemote, dvc_remotes: re-exported)

HEADER = ("# GENERATED from src/fullbody_grasp/pipeline/registry.py by `fbg dvc-gen`; do not edit.\n"
          "# tests/pipeline/test_pipeline.py fails when this file is stale.\n")


def _path(p: str) -> str:
    return p.rstrip("/")


def pipeline_file(profile: str = DVC_PROFILE, root: Path | None = None) -> Path:
    """The DVC pipeline file recording ``profile``: ./dvc.yaml for the default job, else
    pipelines/<profile>/dvc.yaml (its dvc.lock beside it)."""
    root = Path(root) if root else REPO_ROOT
    return root / "dvc.yaml" if profile == DVC_PROFILE else root / "pipelines" / profile / "dvc.yaml"


def _out(path: str) -> dict:
    return {_path(path): {"cache": dvc_cache(path)}}


def dvc_dict(profile: str = DVC_PROFILE) -> dict:
    stages = {}
    for cs in concrete_stages(profile):
        entry: dict = {"wdir": "../.."} if profile != DVC_PROFILE else {}   # pipelines/<p>/ -> repo root
        entry.update({"cmd": cs.cmd, "deps": [_path(d) for d in cs.deps]})
        entry["params"] = [{"configs/base.yaml": list(cs.config_keys)}]
        entry["outs"] = [_out(o) for o in cs.outs]
        if cs.metrics:
            entry["metrics"] = [_out(m) for m in cs.metrics]
        if cs.plots:
            entry["plots"] = [_out(m) for m in cs.plots]
        stages[cs.rule] = entry
    return {"stages": stages}


def dvc_text(profile: str = DVC_PROFILE) -> str:
    return HEADER + yaml.safe_dump(dvc_dict(profile), sort_keys=False, width=120)


def write_dvc_yaml(path: Path | None = None, profile: str = DVC_PROFILE) -> Path:
    path = Path(path) if path else pipeline_file(profile)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dvc_text(profile))
    return path


def _numbers(name: str) -> tuple:
    return tuple(int(n) for n in re.findall(r"\d+", name))


IGNORE_HEADER = ("# written by `fbg align`: these files of the folders beside this file stay local (DVC neither\n"
                 "# caches nor pushes them): older prior checkpoints, HOI optimiser checkpoints (policy.pt is shared)\n")


def write_checkpoint_ignores(profile: str, root: Path) -> list[Path]:
    """For each stage with ``share_latest_only`` / ``share_leave_out``: a ``.dvcignore`` in the parent
    folder of its directory outputs naming every matching checkpoint but the newest / the glob itself. (DVC refuses a
    .dvcignore inside an output; the parent lies under results/, which git ignores.) Returns the
    files written."""
    entries: dict[Path, list[str]] = {}
    for cs in concrete_stages(profile):
        if not (cs.share_latest_only or cs.share_leave_out):
            continue
        for o in cs.outs:
            d = root / _path(o)
            if not (o.endswith("/") and d.is_dir()):
                continue
            lines = entries.setdefault(d.parent, [])
            if cs.share_latest_only:
                found = sorted(d.glob(cs.share_latest_only), key=lambda f: (_numbers(f.name), f.name))
                lines.extend(f"/{d.name}/{f.name}" for f in found[:-1])
            if cs.share_leave_out:
                lines.append(f"/{d.name}/{cs.share_leave_out}")
    written = []
    for parent, lines in entries.items():
        f = parent / ".dvcignore"
        text = IGNORE_HEADER + "".join(f"{ln}\n" for ln in sorted(lines))
        if not f.is_file() or f.read_text() != text:
            f.write_text(text)
        written.append(f)
    return written


def finished_stages(profile: str, root: Path) -> list:
    """The concrete stages of ``profile`` whose outputs all exist in ``root``, and whose upstream
    stages are finished too (a committed report in a fresh clone is not a finished make_report)."""
    stages = concrete_stages(profile)
    producer = {_path(o): cs for cs in stages for o in cs.outs + cs.metrics + cs.plots}
    memo: dict[str, bool] = {}

    def ok(cs) -> bool:
        if cs.rule not in memo:
            memo[cs.rule] = (all((root / _path(o)).exists() for o in cs.outs + cs.metrics + cs.plots)
                             and all(ok(producer[_path(d)]) for d in cs.deps if _path(d) in producer))
        return memo[cs.rule]

    return [cs for cs in stages if ok(cs)]


def _dvc(args: list[str], root: Path) -> None:
    dvc = Path(sys.executable).with_name("dvc")
    subprocess.run([str(dvc) if dvc.is_file() else "dvc"] + args, cwd=root, check=True)


def _say(msg: str) -> None:
    print(msg, flush=True)


def _size(paths: list[Path]) -> tuple[int, int]:
    """(files, bytes) under ``paths`` (files or folders)."""
    n = b = 0
    for top in paths:
        for f in ([top] if top.is_file() else top.rglob("*") if top.is_dir() else []):
            if f.is_file():
                n += 1
                b += f.stat().st_size
    return n, b


def _mb(b: int) -> str:
    return f"{b / 1e6:.1f} MB"


def stage_sizes(stages: list, root: Path) -> list[tuple[str, int, int]]:
    """(rule, files, bytes) of each stage's DVC-cached outputs: what `dvc commit` hashes and `dvc push` sends."""
    rows = []
    for cs in stages:
        n, b = _size([root / _path(o) for o in cs.outs + cs.metrics + cs.plots if dvc_cache(o)])
        rows.append((cs.rule, n, b))
    return rows


def print_plan(verb: str, stages: list, root: Path) -> None:
    """One line per stage (files, size) and a total, before a long DVC call, so its silence has a size."""
    rows = stage_sizes(stages, root)
    _say(f"{verb} {len(rows)} stages, {sum(r[1] for r in rows)} files, {_mb(sum(r[2] for r in rows))}:")
    for rule, n, b in rows:
        _say(f"  {rule:44s} {n:6d} files {_mb(b):>10s}")


def _stage_addr(profile: str, rule: str, root: Path) -> str:
    return f"{pipeline_file(profile, root).relative_to(root)}:{rule}"


def _targets(profile: str, rules: list[str], root: Path) -> list[str]:
    """DVC targets for ``rules``: the pipeline file itself when they are all its stages, else one
    ``file:rule`` per stage. DVC handles each target on its own and rewrites the whole dvc.lock after
    each (a parse and a dump of ~300 kB of YAML, ~4 CPU-s): one target per stage made `fbg align`
    of the smoke job 160 CPU-s, the file as one target 22 (issue 27); dvc.lock comes out the same."""
    if set(rules) == {cs.rule for cs in concrete_stages(profile)}:
        return [str(pipeline_file(profile, root).relative_to(root))]
    return [_stage_addr(profile, r, root) for r in rules]


def ensure_pipeline_file(profile: str, root: Path) -> Path:
    """The profile's pipeline file, (re)generated when it is missing or stale (other profiles than
    the default job's: their file is written on first use; ./dvc.yaml is committed and tested)."""
    f = pipeline_file(profile, root)
    if profile != DVC_PROFILE and (not f.is_file() or f.read_text() != dvc_text(profile)):
        write_dvc_yaml(f, profile)
        print(f"wrote {f.relative_to(root)} (commit it with its dvc.lock to share this profile's results)")
    if not f.is_file():
        raise FileNotFoundError(f"{f} missing: run `fbg dvc-gen` in {root}")
    return f


def align(profile: str = DVC_PROFILE, targets: list[str] | None = None, root: Path | None = None) -> list[str]:
    """After Snakemake, `dvc repro` or `dvc pull`: make each tool see the other's outputs.

    Acts on the stages of ``profile`` whose outputs all exist (a partial run aligns its part):
    1. the checkpoint .dvcignore files (``write_checkpoint_ignores``);
    2. ``dvc commit --force`` of those stages: DVC records their hashes in the profile's dvc.lock and
       caches them (a single-file output comes back from the cache with a new mtime);
    3. ``snakemake --touch`` on their outputs: Snakemake marks them current in DAG order, which
       also repairs the order of the timestamps step 2 or a ``dvc pull`` left.
    Never run while either tool is running. Returns the stages aligned.
    """
    root = Path(root) if root else workflow_root()
    done = finished_stages(profile, root)
    if targets:
        wanted = {t.rstrip("/") for t in targets}
        done = [cs for cs in done if cs.rule in wanted or wanted & {_path(o) for o in cs.outs + cs.metrics + cs.plots}]
    if not done:
        print(f"nothing to align: no stage of profile '{profile}' has all its outputs in {root}")
        return []
    ensure_pipeline_file(profile, root)
    write_checkpoint_ignores(profile, root)
    t0 = time.monotonic()
    print_plan("fbg align: hashing and caching (dvc commit)", done, root)
    # no --quiet: on a terminal DVC draws its own per-file progress bars
    _dvc(["commit", "--force"] + _targets(profile, [cs.rule for cs in done], root), root)
    outs = sorted({_path(o) for cs in done for o in cs.outs + cs.metrics + cs.plots})
    _say(f"fbg align: hashed in {time.monotonic() - t0:.0f} s; marking {len(outs)} outputs current for Snakemake "
         "(snakemake --touch)")
    # targets first: --resources and --config take every following word as a key=value pair;
    # --resources: a gpu token is a scheduling limit, and touching needs none
    snk = [sys.executable, "-m", "snakemake"] + outs + ["--touch", "--cores", "1", "--quiet",
                                                        "--resources", "gpu=64", "--config", f"profile={profile}"]
    subprocess.run(snk, cwd=root, check=True)
    return [cs.rule for cs in done]


def _dvc_changed(profile: str, rules: list[str], root: Path) -> set[str]:
    """The stages among ``rules`` that `dvc status` reports (deps or outs differ from dvc.lock)."""
    import json

    dvc = Path(sys.executable).with_name("dvc")
    r = subprocess.run([str(dvc) if dvc.is_file() else "dvc", "status", "--json"]
                       + _targets(profile, rules, root), cwd=root, check=True,
                       capture_output=True, text=True)
    return {k.split(":")[-1] for k in json.loads(r.stdout or "{}")}


OLD_MTIME = 86400.0   # 1970-01-02: older than any input, so Snakemake plans the stage


def align_pulled(profile: str, root: Path) -> tuple[list[str], list[str]]:
    """After ``dvc pull``: DVC's content hashes decide, Snakemake's timestamps follow.

    A fresh clone has no Snakemake metadata and ``dvc pull`` writes files in no particular order,
    so timestamps say nothing yet. Stages whose pulled outputs match dvc.lock and whose deps are
    unchanged (``dvc status``), and whose upstream stages are such too, get ``snakemake --touch``
    (current, in DAG order). A stage whose deps changed since the push (another config or code in
    this checkout) gets its outputs dated 1970, so Snakemake reruns it and what depends on it; no
    ``dvc commit`` here, so dvc.lock keeps saying what was pushed. Returns (current, stale)."""
    done = finished_stages(profile, root)
    if not done:
        return [], []
    changed = _dvc_changed(profile, [cs.rule for cs in done], root)
    producer = {_path(o): cs for cs in done for o in cs.outs + cs.metrics + cs.plots}
    stale: set[str] = set()
    for cs in done:   # registry order is a topological order
        if cs.rule in changed or any(producer[_path(d)].rule in stale for d in cs.deps if _path(d) in producer):
            stale.add(cs.rule)
    current = [cs for cs in done if cs.rule not in stale]
    if current:
        outs = sorted({_path(o) for cs in current for o in cs.outs + cs.metrics + cs.plots})
        snk = [sys.executable, "-m", "snakemake"] + outs + ["--touch", "--cores", "1", "--quiet",
                                                            "--resources", "gpu=64", "--config", f"profile={profile}"]
        subprocess.run(snk, cwd=root, check=True)
    for cs in done:
        if cs.rule in changed:
            for o in cs.outs + cs.metrics + cs.plots:
                top = root / _path(o)
                for f in [top, *(top.rglob("*") if top.is_dir() else [])]:
                    os.utime(f, (OLD_MTIME, OLD_MTIME), follow_symlinks=False)
    if stale:
        print(f"changed in this checkout since they were pushed (dvc status), so Snakemake will rerun them: "
              f"{', '.join(sorted(changed))} (and {len(stale) - len(changed)} stages downstream)")
    return [cs.rule for cs in current], sorted(stale)


def _locked_stages(profile: str, root: Path) -> list[str]:
    lock = pipeline_file(profile, root).with_name("dvc.lock")
    if not lock.is_file():
        return []
    return list((yaml.safe_load(lock.read_text()) or {}).get("stages", {}))


def _locked_sizes(profile: str, root: Path) -> dict[str, tuple[int, int]]:
    """rule -> (files, bytes) of its outputs as its dvc.lock entry records them (DVC writes size and nfiles)."""
    lock = pipeline_file(profile, root).with_name("dvc.lock")
    if not lock.is_file():
        return {}
    try:
        stages = (yaml.safe_load(lock.read_text()) or {}).get("stages", {})
    except yaml.YAMLError as e:
        raise FileNotFoundError(f"{lock}: not valid YAML ({e}); restore it with `git checkout -- {lock}`") from e
    out = {}
    for rule, entry in stages.items():
        outs = (entry or {}).get("outs", []) + (entry or {}).get("metrics", []) + (entry or {}).get("plots", [])
        out[rule] = (sum(int(o.get("nfiles", 1)) for o in outs if isinstance(o, dict)),
                     sum(int(o.get("size", 0)) for o in outs if isinstance(o, dict)))
    return out


def push(profile: str = DVC_PROFILE, remote: str | None = None, root: Path | None = None) -> list[str]:
    """Align, then send every finished stage's cached outputs of ``profile`` to the DVC remote
    (the default remote, or ``remote``). Commit the pipeline file and its dvc.lock with git so that
    others can pull what the lock names."""
    root = Path(root) if root else workflow_root()
    used = check_remote(remote, root)          # before the minutes of hashing
    done = align(profile, root=root)
    if done:
        by = {cs.rule: cs for cs in concrete_stages(profile)}
        print_plan(f"fbg push: sending to DVC remote '{used}' (only what it lacks travels)", [by[r] for r in done], root)
        _dvc(["push"] + (["-r", remote] if remote else []) + _targets(profile, done, root), root)
    return done


def pull(profile: str = DVC_PROFILE, remote: str | None = None, models_only: bool = False,
         root: Path | None = None) -> list[str]:
    """Fetch ``profile``'s outputs that the committed dvc.lock names from the DVC remote, then
    ``align_pulled``. Returns the stages that are current after the pull.

    ``models_only``: the trained priors and policies (the ``train_*`` stages) and everything they
    were trained from (``dvc pull --with-deps``), not the evaluation, so Snakemake then plans only
    what comes after training."""
    root = Path(root) if root else workflow_root()
    used = check_remote(remote, root)
    ensure_pipeline_file(profile, root)
    locked = _locked_stages(profile, root)
    if not locked:
        raise FileNotFoundError(f"{pipeline_file(profile, root).with_name('dvc.lock')} names no stage: nothing to "
                                "pull (the producer runs `fbg push` and commits the pipeline file and its dvc.lock)")
    rules = [r for r in locked if r.startswith("train_")] if models_only else locked
    sizes = _locked_sizes(profile, root)
    _say(f"fbg pull: fetching {len(rules)} stages from DVC remote '{used}'"
         + (" (and what they were trained from)" if models_only else "")
         + f", {sum(sizes.get(r, (0, 0))[0] for r in rules)} files, {_mb(sum(sizes.get(r, (0, 0))[1] for r in rules))}"
         " by dvc.lock (what the cache has already is not fetched again):")
    for r in rules:
        n, b = sizes.get(r, (0, 0))
        _say(f"  {r:44s} {n:6d} files {_mb(b):>10s}")
    # --allow-missing: a lock entry whose files the remote lacks (a stage run but never pushed) is
    # reported below instead of failing the whole pull
    _dvc(["pull", "--allow-missing"] + (["-r", remote] if remote else []) + (["--with-deps"] if models_only else [])
         + _targets(profile, rules, root), root)
    done, stale = align_pulled(profile, root)
    missing = [r for r in rules if r not in set(done) | set(stale)]
    if missing:
        print(f"not in the remote (or incomplete there), so still to run: {', '.join(missing)}\n"
              f"  snakemake all --config profile={profile}   # runs only these and what depends on them")
    return done
