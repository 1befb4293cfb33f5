"""The stage registry is the one source of truth: dvc.yaml is generated from it and must not be
stale, and Snakemake's DAG and DVC's stage list must name the same stages."""
import json
import shutil
import subprocess
import sys
from dataclasses import replace

import pytest
import yaml

from conftest import snakemake_dry_run
from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.pipeline import dvcgen
from fullbody_grasp.pipeline.registry import DVC_PROFILE, STAGES, Stage, concrete_stages


def test_dvc_yaml_is_current():
    committed = (REPO_ROOT / "dvc.yaml").read_text()
    assert committed == dvcgen.dvc_text(), "dvc.yaml is stale: run `fbg dvc-gen` and commit dvc.yaml"


def test_staleness_is_detected_when_a_stage_is_added():
    """What the check above guards against: a new registry entry changes the generated file."""
    extra = Stage(name="new_stage", doc="x", deps=[], outs=["results/{p}/new/"], config_keys=["run"])
    text = dvcgen.HEADER + yaml.safe_dump(
        {"stages": {cs.rule: {} for cs in concrete_stages(DVC_PROFILE, STAGES + [extra])}})
    assert "new_stage" in text and "new_stage" not in (REPO_ROOT / "dvc.yaml").read_text()


@pytest.mark.parametrize("name", [st.name for st in STAGES])
def test_every_stage_has_a_script_with_help(name):
    script = REPO_ROOT / "stages" / f"{name}.py"
    assert script.is_file(), f"registry names {name} but {script} is missing"
    r = subprocess.run([sys.executable, str(script), "--help"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "--profile" in r.stdout, r.stderr[-2000:]


def test_stage_rejects_config_typo_before_work(tmp_path):
    """A typo fails with the key named, exit code 2, and nothing written."""
    name = STAGES[0].name
    r = subprocess.run([sys.executable, f"stages/{name}.py", "--profile", "smoke", "--set", "hand_prior.lr_typo=1"],
                       cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "hand_prior.lr_typo" in r.stderr


def test_rule_names_unique_and_outputs_under_profile():
    for profile in ("smoke", "gpu", "paper"):
        rules = concrete_stages(profile)
        assert len({r.rule for r in rules}) == len(rules)
        for r in rules:
            for o in r.outs + r.metrics:   # generated tables and reports are per profile too
                assert o.startswith((f"results/{profile}/", f"paper_tables/{profile}/", f"reports/{profile}/")), o
            assert f"--profile {profile}" in r.cmd
        outs = [o for r in rules for o in r.outs + r.metrics + r.plots]
        assert len(outs) == len(set(outs)), "two stages write the same output"


def test_registry_dependencies_are_produced_or_source():
    """Every results/ dependency of a stage is an output of another stage (no dangling inputs)."""
    rules = concrete_stages("smoke")
    produced = {o.rstrip("/") for r in rules for o in r.outs + r.metrics + r.plots}
    for r in rules:
        for d in r.deps:
            if d.startswith(("results/", "reports/", "paper_tables/")):
                assert d.rstrip("/") in produced, f"{r.rule} needs {d}, which no stage produces"
            else:
                assert (REPO_ROOT / d.rstrip("/")).exists() or d.startswith("src/"), f"{r.rule}: {d} missing"


def _snakemake_jobs(profile: str) -> set:
    return snakemake_dry_run(["all"], config=(f"profile={profile}",)) - {"all"}


def test_snakemake_dry_run_matches_dvc_stage_list():
    dvc = shutil.which("dvc")
    if dvc is None:
        pytest.fail("dvc is not installed: run `make install`")
    r = subprocess.run([dvc, "stage", "list", "--name-only"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    dvc_stages = set(r.stdout.split())
    snk = _snakemake_jobs(DVC_PROFILE)
    assert snk == dvc_stages, f"only in snakemake: {snk - dvc_stages}; only in dvc: {dvc_stages - snk}"
    assert snk == {cs.rule for cs in concrete_stages(DVC_PROFILE)}
