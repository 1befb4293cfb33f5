# The DAG of record. Rules are built from the stage registry
# (src/fullbody_grasp/pipeline/registry.py), the same list dvc.yaml is generated from.
#   snakemake all                          # smoke profile (default)
#   snakemake all --config profile=gpu     # another scale profile; outputs under results/<profile>/
#   snakemake results/paper/eval/no_tguid/goal_test/metrics.json --config profile=paper
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "src"))
from fullbody_grasp.pipeline.registry import concrete_stages  # noqa: E402

PROFILE = config.get("profile", "smoke")
STAGES = concrete_stages(PROFILE)


def _io(paths):
    return [directory(p.rstrip("/")) if p.endswith("/") else p for p in paths]


def _inputs(paths):
    # a code folder counts through its files (a folder's mtime does not change when a file is edited)
    out = []
    for p in paths:
        p = p.rstrip("/")
        if p.startswith("src/") and Path(p).is_dir():
            out += sorted(str(f) for f in Path(p).rglob("*.py"))
        else:
            out.append(p)
    return out


rule all:
    default_target: True
    input: [p.rstrip("/") for cs in STAGES for p in cs.outs + cs.metrics + cs.plots]


def _make_rule(cs):
    # a factory, so each rule keeps its own command (snakemake#2832: shell built in a loop)
    rule:
        name: cs.rule
        input: _inputs(cs.deps)
        output: _io(list(cs.outs) + list(cs.metrics) + list(cs.plots))
        params: cmd=cs.cmd
        resources:
            gpu=cs.resources.gpu,
            mem_mb=cs.resources.mem_mb,
            runtime=cs.resources.runtime_min,
        threads: cs.resources.threads
        log: f"results/{PROFILE}/logs/{cs.rule}.log"
        # `times`: the job's CPU seconds (its children's user and sys) for scripts/bench_make_run.py
        shell: "{params.cmd} 2>&1 | tee {log}; rc=${{PIPESTATUS[0]}}; times > {log}.times; exit $rc"


for _cs in STAGES:
    _make_rule(_cs)
