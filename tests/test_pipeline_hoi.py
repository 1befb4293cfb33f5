"""The HOI stages in the DAG: one chain per ablation variant, each with only its own priors."""
import subprocess
import sys

from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.pipeline.registry import VARIANTS, concrete_stages

UPSTREAM = {"prepare_body_model", "prepare_dataset", "preprocess", "prepare_objects", "build_humanoid"}


def _dry_run(target: str) -> set:
    # the target before the options: --quiet takes several values
    cmd = [sys.executable, "-m", "snakemake", target, "-n", "--nolock", "--forceall", "--cores", "1", "--quiet",
           "rules", "--config", "profile=smoke"]
    r = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    jobs = set()
    for line in (r.stdout + r.stderr).splitlines():
        parts = line.split()
        if len(parts) >= 2 and parts[-1].isdigit() and parts[0] not in ("total", "job", "Job", "count"):
            jobs.add(parts[0])
    return jobs


def test_hoi_stage2_target_runs_only_its_variant_chain():
    jobs = _dry_run("results/smoke/hoi/full/stage2")
    assert jobs == UPSTREAM | {"train_body_prior", "train_hand_prior", "train_hoi_stage1__full",
                               "train_hoi_stage2__full"}, jobs
    jobs = _dry_run("results/smoke/hoi/none/stage2")
    assert jobs == UPSTREAM | {"train_fullbody_prior", "train_hoi_stage1__none", "train_hoi_stage2__none"}, jobs


def test_hoi_stages_per_variant_with_their_priors():
    rules = {cs.rule: cs for cs in concrete_stages("smoke")}
    for v in VARIANTS:
        s1, s2 = rules[f"train_hoi_stage1__{v}"], rules[f"train_hoi_stage2__{v}"]
        assert s1.outs == (f"results/smoke/hoi/{v}/stage1/",) and s2.outs == (f"results/smoke/hoi/{v}/stage2/",)
        assert f"results/smoke/hoi/{v}/stage1/" in s2.deps and f"--variant {v}" in s2.cmd
        priors = {d for d in s1.deps if d.startswith("results/smoke/priors/")}
        assert priors == ({"results/smoke/priors/fullbody/"} if v == "none" else
                          {"results/smoke/priors/body/", "results/smoke/priors/hand/"})
