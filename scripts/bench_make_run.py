#!/usr/bin/env python
"""Benchmark of the two commands a newcomer runs (issue 27): `make run` on a fresh clone, install
included, stage by stage, and (``--tests``) `make test` with pytest's slowest durations.

    python scripts/bench_make_run.py                        # fresh clone of HEAD into a temp dir, fresh venv
    python scripts/bench_make_run.py --venv /path/.venv     # reuse an installed venv (install not measured)
    python scripts/bench_make_run.py --tests                # then `make test` in the same clone (its --durations)
    python scripts/bench_make_run.py --parse-only CLONE     # re-read a finished clone's Snakemake log

Writes (appends one entry to) ``reports/bench_make_run.json``: per step (install, snakemake,
align, tests) the wall time and the CPU time (user + sys of every child process), per Snakemake
job its start/finish from the Snakemake log (``[date]`` / ``rule X:`` / ``Finished jobid``) and,
from the ``times`` the Snakefile's shell writes after each job (``results/<p>/logs/<rule>.log.times``), its CPU seconds; the machine (cores,
CPU model) and the 1-minute load average before and after each step. On a shared machine the
wall times are inflated by other processes: compare CPU times, or re-measure on a quiet machine.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "reports" / "bench_make_run.json"
_TS = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
_RULE = re.compile(r"^(?:local)?rule (\S+):$")
_JOBID = re.compile(r"^\s+jobid: (\d+)$")
_DONE = re.compile(r"^Finished jobid: (\d+) \(Rule: (\S+)\)$")
_DUR = re.compile(r"^([\d.]+)s (call|setup|teardown)\s+(\S+)$")


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def machine() -> dict:
    model = ""
    try:
        model = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                     if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cores": os.cpu_count(), "cpu": model, "python": sys.version.split()[0]}


def timed(name: str, cmd: list, cwd: Path, env: dict, log: Path) -> dict:
    """Run ``cmd``; its output goes to ``log``; wall and CPU (children's user + sys) seconds."""
    print(f"[bench] {name}: {' '.join(cmd)} (log {log})", flush=True)
    load0, c0, t0 = _load(), _cpu_children(), time.time()
    with open(log, "w") as fh:
        rc = subprocess.run(cmd, cwd=cwd, env=env, stdout=fh, stderr=subprocess.STDOUT).returncode
    wall, cpu = time.time() - t0, _cpu_children() - c0
    print(f"[bench] {name}: rc {rc}, {wall:.0f} s wall, {cpu:.0f} s CPU", flush=True)
    return {"step": name, "cmd": " ".join(cmd), "rc": rc, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
            "load_1min_before": load0, "load_1min_after": _load()}


def snakemake_jobs(clone: Path) -> list:
    """Per job of the newest Snakemake log: rule, start, finish, wall seconds (log timestamps have
    1 s resolution), plus its CPU seconds (children's user + sys, from bash `times`)."""
    logs = sorted((clone / ".snakemake" / "log").glob("*.snakemake.log"))
    if not logs:
        return []
    fmt = "%a %b %d %H:%M:%S %Y"
    ts, rule, start, jobs = None, None, {}, []
    for ln in logs[-1].read_text().splitlines():
        if m := _TS.match(ln.strip()):
            ts = _dt.datetime.strptime(re.sub(" +", " ", m.group(1)), fmt)
        elif m := _RULE.match(ln):
            rule = m.group(1)
        elif (m := _JOBID.match(ln)) and rule is not None:
            start[int(m.group(1))] = (rule, ts)
            rule = None
        elif m := _DONE.match(ln):
            r, t = start.pop(int(m.group(1)), (m.group(2), None))
            jobs.append({"rule": r, "start": t.strftime("%H:%M:%S") if t else None,
                         "finish": ts.strftime("%H:%M:%S") if ts else None,
                         "wall_s": (ts - t).total_seconds() if t and ts else None})
    for j in jobs:                 # the Snakefile's rule shell writes `times` after each job
        for f in (clone / "results").glob(f"*/logs/{j['rule']}.log.times"):
            lines = f.read_text().split("\n")
            if len(lines) >= 2:
                j["cpu_s"] = round(sum(_bash_seconds(x) for x in lines[1].split()), 1)
    return jobs


def _bash_seconds(tok: str) -> float:
    """bash `times` field, e.g. ``1m2.345s``."""
    m = re.fullmatch(r"(\d+)m([\d.]+)s", tok)
    return int(m.group(1)) * 60 + float(m.group(2)) if m else 0.0


def pytest_durations(log: Path, top: int = 40) -> dict:
    """The slowest test phases pytest printed (--durations) and its summary line."""
    text = log.read_text() if log.exists() else ""
    rows = []
    for ln in text.splitlines():
        if m := _DUR.match(ln.strip()):
            rows.append({"seconds": float(m.group(1)), "phase": m.group(2), "test": m.group(3)})
    summary = next((ln.strip("= ") for ln in reversed(text.splitlines()) if " in " in ln and ("passed" in ln or
                                                                                              "failed" in ln)), "")
    return {"slowest": sorted(rows, key=lambda r: -r["seconds"])[:top], "summary": summary}


def append(entry: dict, out: Path = OUT) -> None:
    doc = json.loads(out.read_text()) if out.exists() else {
        "about": "make run / make test on a fresh clone (scripts/bench_make_run.py). wall_s: wall-clock seconds; "
                 "cpu_s: user + sys seconds of every child process. On a shared machine (see load_1min_*) wall "
                 "times are inflated; CPU times are the comparable number. Stage rows: Snakemake log "
                 "timestamps (1 s resolution); job cpu_s from bash `times` after the job.",
        "runs": []}
    doc["runs"].append(entry)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")   # the committed file's indent (one-line diffs)
    print(f"[bench] wrote {out}")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--source", default=str(ROOT), help="repository to clone (default: this checkout's HEAD)")
    p.add_argument("--workdir", default=None, help="where to clone (default: a new temp dir, kept)")
    p.add_argument("--venv", default=None, help="an installed venv to reuse (VENV=...); default: fresh install, timed")
    p.add_argument("--cores", type=int, default=2)
    p.add_argument("--tests", action="store_true", help="also run `make test` (the Makefile's pytest line, with its --durations)")
    p.add_argument("--no-run", action="store_true", help="skip make run (with --tests: time the tests only)")
    p.add_argument("--parse-only", metavar="CLONE", default=None, help="only parse CLONE's Snakemake log")
    p.add_argument("--label", default="", help="free text stored with the entry (e.g. 'before', 'after')")
    p.add_argument("--note", default="", help="free text on the conditions (machine load, venv, what ran)")
    p.add_argument("--out", default=str(OUT))
    a = p.parse_args(argv)
    entry = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "label": a.label,
             "note": a.note, "machine": machine(), "load_1min_now": _load(), "steps": []}
    if a.parse_only:
        entry["clone"] = a.parse_only
        entry["jobs"] = snakemake_jobs(Path(a.parse_only))
        done = [j for j in entry["jobs"] if j["wall_s"] is not None]
        if done:
            t = [_dt.datetime.strptime(j[k], "%H:%M:%S") for j in done for k in ("start", "finish")]
            entry["snakemake_span_s"] = (max(t) - min(t)).total_seconds() % 86400
        append(entry, Path(a.out))
        return
    work = Path(a.workdir or tempfile.mkdtemp(prefix="fbg-bench-"))
    clone = work / "repo"
    if clone.exists():
        shutil.rmtree(clone)
    subprocess.run(["git", "clone", "-q", a.source, str(clone)], check=True)
    entry["commit"] = subprocess.run(["git", "rev-parse", "HEAD"], cwd=clone, capture_output=True,
                                     text=True).stdout.strip()
    entry["clone"] = str(clone)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
    env["PATH"] = ":".join(x for x in env.get("PATH", "").split(":") if "/.venv/" not in x)
    # a reused venv is not re-installed (``-o`` its stamp): the clone's newer lock would otherwise make the
    # Makefile re-install the package editable from the clone, leaving the venv pointing at a temp dir
    make = ["make", f"CORES={a.cores}"] + ([f"VENV={a.venv}", "-o", f"{a.venv}/.installed"] if a.venv else [])
    entry["venv"] = a.venv or "fresh (.venv in the clone)"
    steps = entry["steps"]
    if not a.venv:
        steps.append(timed("install", make + ["install"], clone, env, work / "install.log"))
    bindir = Path(a.venv or clone / ".venv") / "bin"
    venv_env = dict(env, PATH=f"{bindir}:{env['PATH']}", GIT_PYTHON_REFRESH="quiet", PYTHONHASHSEED="0")
    if a.venv:
        # a reused venv's editable install points at another checkout: the clone's package goes first, or
        # `fbg align` (and `make test`) would import that checkout's code with the clone's configs
        venv_env["PYTHONPATH"] = str(clone / "src")
    if not a.no_run:
        # make run = snakemake all + fbg align (the Makefile's two lines, same environment), timed apart
        steps.append(timed("snakemake", [str(bindir / "snakemake"), "all", "--cores", str(a.cores)], clone, venv_env,
                           work / "snakemake.log"))
        steps.append(timed("align", [str(bindir / "fbg"), "align"], clone, venv_env, work / "align.log"))
        entry["jobs"] = snakemake_jobs(clone)
    if a.tests:
        tl = work / "tests.log"
        # the Makefile's test line itself (pytest-xdist workers, --durations), so the benchmark times what CI runs
        steps.append(timed("tests", make + ["test"], clone, venv_env, tl))
        entry["tests"] = pytest_durations(tl)
    entry["total_wall_s"] = round(sum(s["wall_s"] for s in steps if s["step"] != "tests"), 1)
    entry["total_cpu_s"] = round(sum(s["cpu_s"] for s in steps if s["step"] != "tests"), 1)
    append(entry, Path(a.out))


if __name__ == "__main__":
    main()
