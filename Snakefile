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


def _depths(stages):
    """Each rule's count of jobs on its longest path to the end of the DAG. As Snakemake's priority,
    a free core takes the job that starts the longest remaining chain (a training chain before a
    ground-truth evaluation that nothing waits for), so the 2-core run ends without one core idle
    behind a late chain (issue 27). Order only: no output depends on it."""
    producer = {o.rstrip("/"): cs.rule for cs in stages for o in list(cs.outs) + list(cs.metrics) + list(cs.plots)}
    below = {cs.rule: set() for cs in stages}
    for cs in stages:
        for d in cs.deps:
            if d.rstrip("/") in producer:
                below[producer[d.rstrip("/")]].add(cs.rule)
    depth = {}

    def walk(rule):
        if rule not in depth:
            depth[rule] = 1 + max((walk(r) for r in below[rule]), default=0)
        return depth[rule]

    return {cs.rule: walk(cs.rule) for cs in stages}


PRIORITY = _depths(STAGES)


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
        priority: PRIORITY[cs.rule]
        log: f"results/{PROFILE}/logs/{cs.rule}.log"
        # `times`: the job's CPU seconds (its children's user and sys) for scripts/bench_make_run.py
        shell: "{params.cmd} 2>&1 | tee {log}; rc=${{PIPESTATUS[0]}}; times > {log}.times; exit $rc"


for _cs in STAGES:
    _make_rule(_cs)
