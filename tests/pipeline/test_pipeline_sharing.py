"""Sharing a profile's outputs through a DVC remote (README "Sharing results").

Fast tests: what dvc.yaml caches, the checkpoint .dvcignore, which stages count as finished, the
per-profile pipeline files. The slow test: part of the smoke DAG (two ablation variants' first HOI
stage over their priors) runs in a fresh copy, `fbg push` sends it to a local-directory remote, a
`git clone` + `fbg pull` gets it back; then `dvc status` is clean and Snakemake plans nothing, and
after one ablation's config changes only that variant's job is planned (DVC agrees).
"""
import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import dry_run_jobs
from checkout_copy import copy_checkout, git_commit
from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.pipeline import dvcgen
from fullbody_grasp.pipeline.registry import DVC_PROFILE, concrete_stages, dvc_cache

BIN = Path(sys.executable).parent


# ---- fast ----------------------------------------------------------------------------------------
def test_results_are_cached_reports_travel_in_git():
    """Every results/ output in dvc.yaml is cached (a new registry entry inherits it); reports/ and
    paper_tables/ are not (git carries them, and DVC refuses to cache a git-tracked path)."""
    stages = yaml.safe_load((REPO_ROOT / "dvc.yaml").read_text())["stages"]
    seen = 0
    for name, st in stages.items():
        for kind in ("outs", "metrics", "plots"):
            for item in st.get(kind, []):
                (path, flags), = item.items()
                want = path.startswith("results/")
                assert flags["cache"] is want, f"{name}: {path} cache={flags['cache']}"
                seen += want
    assert seen >= 10
    tracked = subprocess.run(["git", "ls-files", "reports", "paper_tables"], cwd=REPO_ROOT, capture_output=True,
                             text=True, check=True).stdout.split()
    assert tracked and not any(dvc_cache(t) for t in tracked)


def test_other_profiles_get_their_own_pipeline_file(tmp_path):
    assert dvcgen.pipeline_file(DVC_PROFILE, tmp_path) == tmp_path / "dvc.yaml"
    f = dvcgen.write_dvc_yaml(dvcgen.pipeline_file("gpu", tmp_path), "gpu")
    assert f == tmp_path / "pipelines/gpu/dvc.yaml"
    stages = yaml.safe_load(f.read_text())["stages"]
    assert set(stages) == {cs.rule for cs in concrete_stages("gpu")}
    assert all(st["wdir"] == "../.." and "--profile gpu" in st["cmd"] for st in stages.values())
    assert "wdir" not in (REPO_ROOT / "dvc.yaml").read_text()


def test_committed_profile_pipeline_files_are_current():
    for f in sorted((REPO_ROOT / "pipelines").glob("*/dvc.yaml")):
        assert f.read_text() == dvcgen.dvc_text(f.parent.name), f"{f} is stale: fbg dvc-gen --profile {f.parent.name}"


def _fake_outputs(root: Path, rules: set, profile="smoke"):
    for cs in concrete_stages(profile):
        if cs.rule in rules:
            for o in cs.outs + cs.metrics + cs.plots:
                p = root / o.rstrip("/")
                if o.endswith("/"):
                    p.mkdir(parents=True, exist_ok=True)
                else:
                    p.parent.mkdir(parents=True, exist_ok=True)
                    p.write_text("x")


def test_only_the_newest_prior_checkpoint_is_shared(tmp_path):
    d = tmp_path / "results/smoke/priors/hand"
    d.mkdir(parents=True)
    for it in (0, 2, 10, 9):          # numeric, not lexical: model_10 is the newest
        (d / f"model_{it}.pt").write_bytes(b"w")
    (tmp_path / "results/smoke/priors/body").mkdir()
    (tmp_path / "results/smoke/priors/body/model_5.pt").write_bytes(b"w")
    written = dvcgen.write_checkpoint_ignores("smoke", tmp_path)
    assert written == [tmp_path / "results/smoke/priors/.dvcignore"]
    lines = [ln for ln in written[0].read_text().splitlines() if not ln.startswith("#")]
    assert lines == ["/hand/model_0.pt", "/hand/model_2.pt", "/hand/model_9.pt"]
    assert all(cs.share_latest_only for cs in concrete_stages("smoke") if cs.stage.endswith("_prior"))


def test_hoi_optimiser_checkpoints_are_not_shared(tmp_path):
    """An HOI stage folder shares policy.pt (what stage 2 and evaluate load), not model_<it>.pt."""
    d = tmp_path / "results/smoke/hoi/full/stage1"
    d.mkdir(parents=True)
    (d / "model_3.pt").write_bytes(b"w")
    (d / "policy.pt").write_bytes(b"w")
    written = dvcgen.write_checkpoint_ignores("smoke", tmp_path)
    assert written == [tmp_path / "results/smoke/hoi/full/.dvcignore"]
    assert [ln for ln in written[0].read_text().splitlines() if not ln.startswith("#")] == ["/stage1/model_*.pt"]


def test_finished_stages_need_their_upstream(tmp_path):
    """A committed report in a fresh clone is not a finished make_report: its inputs are missing."""
    _fake_outputs(tmp_path, {"make_tables", "make_report", "prepare_body_model"})
    assert [cs.rule for cs in dvcgen.finished_stages("smoke", tmp_path)] == ["prepare_body_model"]
    _fake_outputs(tmp_path, {"prepare_dataset"})
    assert [cs.rule for cs in dvcgen.finished_stages("smoke", tmp_path)] == ["prepare_body_model", "prepare_dataset"]


def test_a_whole_pipeline_goes_to_dvc_as_one_target(tmp_path):
    """DVC rewrites dvc.lock once per target: every stage of the file -> the file itself (one rewrite);
    a part of it -> one ``file:rule`` per stage (issue 27: `fbg align` spent 160 CPU-s on 33 rewrites)."""
    rules = [cs.rule for cs in concrete_stages("smoke")]
    assert dvcgen._targets("smoke", rules, tmp_path) == ["dvc.yaml"]
    assert dvcgen._targets("smoke", rules[:2], tmp_path) == [f"dvc.yaml:{r}" for r in rules[:2]]
    gpu = [cs.rule for cs in concrete_stages("gpu")]
    assert dvcgen._targets("gpu", gpu, tmp_path) == ["pipelines/gpu/dvc.yaml"]


def test_cli_help_names_the_sharing_commands():
    r = subprocess.run([sys.executable, "-m", "fullbody_grasp.cli", "pull", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--models" in r.stdout and "--remote" in r.stdout


# ---- slow: push, clone, pull ---------------------------------------------------------------------
# The smoke DAG's structure and data at a smaller training scale: a profile "share" that the test
# writes into its copy (2 iterations per prior, 1 per HOI stage, 4 worlds), so the test also walks
# the route of a gpu/paper run (pipelines/<profile>/dvc.yaml). The smallest part of the DAG with a
# training job of two ablation variants: "decoupling" and "no_tguid", first HOI stage each, over the
# body and hand priors they share.
PROFILE = "share"
SHARE_PROFILE = """# test profile (tests/pipeline/test_pipeline_sharing.py): smoke's data, two iterations per training stage
run: {device: cpu}
data:
  synthetic: {n_subjects: 3, sequences_per_object: 1, max_objects_per_subject: 4, workers: 2}
preprocess: {refine_iterations: 5, refine_surface_points: 500}
hand_prior: &prior {num_envs: 4, max_iterations: 2, ppo: {num_mini_batches: 2, save_interval: 1}}
body_prior: *prior
fullbody_prior: *prior
hoi: {num_envs: 4, max_iterations: 2, ppo: {save_interval: 1}}
eval: {max_test_clips: 2}
objects: {target_faces: 600, coacd_threshold: 0.3, coacd_max_convex_hull: 4, coacd_preprocess_resolution: 20, coacd_resolution: 500, coacd_mcts_iterations: 20}
"""
TARGETS = [f"results/{PROFILE}/hoi/decoupling/stage1", f"results/{PROFILE}/hoi/no_tguid/stage1"]
BUILT = {"prepare_body_model", "prepare_dataset", "preprocess", "prepare_objects", "build_humanoid",
         "train_body_prior", "train_hand_prior", "train_hoi_stage1__decoupling", "train_hoi_stage1__no_tguid"}
CHANGED = "no_tguid"
SNK = ["--cores", "2", "--resources", "gpu=1", "--config", f"profile={PROFILE}"]   # gpu: a token only (run.device cpu)


def _env(root: Path) -> dict:
    return dict(os.environ, PATH=f"{BIN}:{os.environ.get('PATH', '')}", GIT_PYTHON_REFRESH="quiet",
                FBG_NO_PROGRESS="1", PYTHONPATH=str(root / "src"))


def _run(cmd, cwd, timeout=1800, check=True):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=_env(Path(cwd)))
    if check:
        assert r.returncode == 0, f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-5000:]}"
    return r.stdout + r.stderr


def _fbg(args, cwd):
    return _run([sys.executable, "-m", "fullbody_grasp.cli"] + args + ["--profile", PROFILE], cwd)


def _planned(cwd) -> set:
    """The jobs a Snakemake dry run of TARGETS plans (no --forceall: what is missing or changed)."""
    out = _run([sys.executable, "-m", "snakemake"] + TARGETS + ["-n", "--quiet", "rules"] + SNK, cwd)
    return dry_run_jobs(out)


def _reasons(cwd) -> str:
    return _run([sys.executable, "-m", "snakemake"] + TARGETS + ["-n", "-r"] + SNK, cwd)[-4000:]


def _dvc_changed(cwd, addrs) -> set:
    """The stages `dvc status` names (clean: none)."""
    out = _run([str(BIN / "dvc"), "status"] + addrs, cwd)
    names = {ln.rstrip(":").split(":")[-1] for ln in out.splitlines()
             if ln.strip() and not ln[0].isspace() and ln.endswith(":")}
    assert names or "up to date" in out, out
    return names


def _md5(p: Path) -> str:
    return hashlib.md5(p.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def origin(tmp_path_factory):
    return copy_checkout(tmp_path_factory.mktemp("origin"), {f"configs/profiles/{PROFILE}.yaml": SHARE_PROFILE})


@pytest.mark.slow
def test_push_clone_pull_then_nothing_to_do_and_one_variant_replans(origin, tmp_path_factory):
    remote = tmp_path_factory.mktemp("remote")
    _run([sys.executable, "-m", "snakemake"] + TARGETS + SNK, origin)
    _run([str(BIN / "dvc"), "remote", "add", "-d", "store", str(remote)], origin)
    out = _fbg(["push"], origin)
    assert f"{len(BUILT)} stages" in out, out[-2000:]
    addrs = [f"pipelines/{PROFILE}/dvc.yaml:{r}" for r in sorted(BUILT)]
    status = _run([str(BIN / "dvc"), "status", "--cloud"] + addrs, origin)
    assert "in sync" in status, status            # the remote holds everything the lock names
    assert _dvc_changed(origin, addrs) == set()
    assert _planned(origin) == set(), _reasons(origin)   # the producer's Snakemake agrees after the push
    git_commit(origin, "results of part of the DAG")    # the pipeline file, its dvc.lock, the remote's name

    # what was pushed: a prior's newest checkpoint only; nothing under reports/
    pushed = {p.parent.name + p.name for p in remote.rglob("*") if p.is_file()}
    hand = origin / f"results/{PROFILE}/priors/hand"
    ckpts = sorted(hand.glob("model_*.pt"), key=lambda f: int(f.stem.split("_")[1]))
    assert len(ckpts) > 1, "the test profile's prior keeps several checkpoints (save_interval < max_iterations)"
    assert _md5(ckpts[-1]) in pushed and not any(_md5(c) in pushed for c in ckpts[:-1])
    assert _md5(origin / f"reports/{PROFILE}/figures/train_hand_prior.png") not in pushed
    hoi = origin / f"results/{PROFILE}/hoi/decoupling/stage1"
    assert _md5(hoi / "policy.pt") in pushed and not any(_md5(c) in pushed for c in hoi.glob("model_*.pt"))

    clone = tmp_path_factory.mktemp("clone") / "repo"
    _run(["git", "clone", "-q", str(origin), str(clone)], origin.parent)
    assert not (clone / "results").exists()
    out = _fbg(["pull"], clone)
    assert f"{len(BUILT)} stages" in out, out[-2000:]
    assert sorted(p.name for p in (clone / f"results/{PROFILE}/priors/hand").glob("model_*.pt")) == [ckpts[-1].name]
    for v in ("decoupling", "no_tguid"):
        f = f"results/{PROFILE}/hoi/{v}/stage1/policy.pt"
        assert _md5(clone / f) == _md5(origin / f)
        assert not list((clone / f).parent.glob("model_*.pt"))

    assert _dvc_changed(clone, addrs) == set()
    planned = _planned(clone)
    assert planned == set(), f"after the pull Snakemake plans {planned}:\n{_reasons(clone)}"

    # one ablation's config changes: only that variant's job is planned, by both tools
    f = clone / f"configs/ablations/{CHANGED}.yaml"
    f.write_text(f.read_text().replace("two_stage: true", "two_stage: false"))
    planned = _planned(clone)
    assert planned == {f"train_hoi_stage1__{CHANGED}"}, f"{planned}:\n{_reasons(clone)}"
    assert _dvc_changed(clone, addrs) == {f"train_hoi_stage1__{CHANGED}"}
