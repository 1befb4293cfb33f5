"""Adding an ablation variant is one new YAML file plus `fbg dvc-gen`: in a temporary copy of the repo, a
fifth variant file appears in the DAG (Snakemake dry run), in the generated dvc.yaml and in the tables,
with its prior dependencies taken from its own switches (not from its name), and no code edit."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.pipeline import registry

NEW = "fullbody_tguid"   # not decoupled (one full-body prior) but two-stage with target guidance: not in Tab. 3
NEW_YAML = ("# a fifth ablation: one full-body prior, two-stage training, target guidance\n"
            "variant: {decoupling: false, two_stage: true, target_guidance: true}\n")


@pytest.fixture(scope="module")
def repo_copy(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("variant") / "repo"
    keep = ["Snakefile", "dvc.yaml", "pyproject.toml", "configs", "src", "stages", "profiles", "scripts"]
    d.mkdir()
    for name in keep:
        src = REPO_ROOT / name
        if src.is_dir():
            shutil.copytree(src, d / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        elif src.is_file():
            shutil.copy2(src, d / name)
    (d / "configs" / "ablations" / f"{NEW}.yaml").write_text(NEW_YAML)
    return d


def _run(d: Path, *args, timeout=300):
    env = {**os.environ, "PYTHONPATH": str(d / "src"), "GIT_PYTHON_REFRESH": "quiet"}
    bindir = str(Path(sys.executable).parent)
    env["PATH"] = bindir + os.pathsep + env.get("PATH", "")      # stage commands call `python`
    r = subprocess.run([sys.executable, *args], cwd=d, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    return r.stdout + r.stderr


def test_this_repo_has_the_four_tab3_variants():
    assert registry.VARIANTS == ["none", "decoupling", "no_tguid", "full"]       # Tab. 3 order, derived
    assert registry.MAIN_VARIANT == "full"
    assert registry.HOI_PRIOR_DEPS["none"] == ["results/{p}/priors/fullbody/"]
    assert NEW not in (REPO_ROOT / "dvc.yaml").read_text()


def test_fifth_variant_reaches_dvc_yaml(repo_copy):
    _run(repo_copy, "-m", "fullbody_grasp.cli", "dvc-gen")
    stages = yaml.safe_load((repo_copy / "dvc.yaml").read_text())["stages"]
    new = {k: v for k, v in stages.items() if NEW in k}
    assert set(new) == {f"train_hoi_stage1__{NEW}", f"train_hoi_stage2__{NEW}",
                        f"evaluate__{NEW}__goal_test", f"evaluate__{NEW}__s10_test"}
    deps = new[f"train_hoi_stage1__{NEW}"]["deps"]
    # prior dependencies from the variant's switch (decoupling: false), not from its name
    assert "results/smoke/priors/fullbody" in deps and "results/smoke/priors/hand" not in deps
    assert f"configs/ablations/{NEW}.yaml" in deps
    assert f"results/smoke/eval/{NEW}/goal_test/metrics.json" in stages["make_tables"]["deps"]
    assert f"--variant {NEW}" in new[f"evaluate__{NEW}__s10_test"]["cmd"]


def test_fifth_variant_reaches_the_snakemake_dag(repo_copy):
    out = _run(repo_copy, "-m", "snakemake", f"results/smoke/eval/{NEW}/goal_test/metrics.json", "-n", "--nolock",
               "--forceall", "--cores", "1", "--quiet", "rules")
    jobs = {line.split()[0] for line in out.splitlines() if len(line.split()) == 2 and line.split()[1].isdigit()}
    assert {f"train_hoi_stage1__{NEW}", f"train_hoi_stage2__{NEW}", f"evaluate__{NEW}__goal_test",
            "train_fullbody_prior"} <= jobs, out[-2000:]
    assert "train_hand_prior" not in jobs and "train_body_prior" not in jobs, "a full-body variant needs no split priors"
    out = _run(repo_copy, "-m", "snakemake", "all", "-n", "--nolock", "--forceall", "--cores", "1", "--quiet", "rules")
    assert f"evaluate__{NEW}__s10_test" in out


def test_fifth_variant_reaches_the_tables(repo_copy):
    _run(repo_copy, "stages/make_tables.py", "--profile", "smoke", "--allow-missing")
    tex = (repo_copy / "paper_tables" / "smoke" / "tab_ablation.tex").read_text()
    assert NEW.replace("_", r"\_") in tex
    # its row: the switches of its own file (x, check, check); no paper row has them (paper cells empty)
    rows = [line for line in tex.splitlines() if line.count(r"$\checkmark$") + line.count(r"$\times$") == 3]
    assert len(rows) == 5, rows
    assert any(r.startswith(r"$\times$ & $\checkmark$ & $\checkmark$") for r in rows), rows
