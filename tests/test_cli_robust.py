"""Commands that answer: a broken YAML is one message naming file and line (and other commands still
work), every reader names its file, the project root comes from the working directory, and push/pull
fail at once without a DVC remote."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fullbody_grasp.config.loader import REPO_ROOT, ConfigError, find_root, load_config
from fullbody_grasp.files import FileReadError, read_json, read_npz, read_yaml

SRC = str(REPO_ROOT / "src")


def _fbg(args, cwd, env_extra=None):
    env = {**os.environ, "PYTHONPATH": SRC, **(env_extra or {})}
    env.pop("FBG_ROOT", None)
    return subprocess.run([sys.executable, "-m", "fullbody_grasp.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def _mini_checkout(dst: Path) -> Path:
    """pyproject.toml + configs/ (what root discovery and the config loader need)."""
    dst.mkdir(parents=True, exist_ok=True)
    shutil.copy(REPO_ROOT / "pyproject.toml", dst / "pyproject.toml")
    shutil.copytree(REPO_ROOT / "configs", dst / "configs")
    return dst


def test_broken_ablation_yaml_is_one_message_and_other_commands_work(tmp_path):
    co = _mini_checkout(tmp_path / "co")
    (co / "configs" / "ablations" / "no_tguid.yaml").write_text("variant:\n  target_guidance: false\n   bad: [\n")
    r = _fbg(["--help"], co)
    assert r.returncode == 0 and "usage: fbg" in r.stdout, r.stderr
    r = _fbg(["config", "--variant", "full"], co)          # does not read no_tguid.yaml
    assert r.returncode == 0 and "profile: smoke" in r.stdout, r.stderr
    r = _fbg(["stages"], co)                              # the registry reads every variant: one message
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "configs/ablations/no_tguid.yaml:3:" in lines[0] and "not valid YAML" in lines[0]


def test_yaml_error_names_line(tmp_path):
    co = _mini_checkout(tmp_path)
    (co / "configs" / "profiles" / "smoke.yaml").write_text("data:\n  n: 1\n\tx: 2\n")
    with pytest.raises(ConfigError, match=r"profiles/smoke\.yaml:3:\d+: not valid YAML"):
        load_config("smoke", "full", config_dir=co / "configs")


def test_readers_name_their_file(tmp_path):
    empty = tmp_path / "clip.npz"
    empty.write_bytes(b"")
    with pytest.raises(FileReadError, match=r"clip\.npz: cannot be read as .*the file is empty"):
        read_npz(empty)
    trunc = tmp_path / "trunc.npz"
    np.savez(trunc, a=np.zeros(100))
    trunc.write_bytes(trunc.read_bytes()[:50])
    with pytest.raises(FileReadError, match=r"trunc\.npz: cannot be read"):
        read_npz(trunc)
    bad = tmp_path / "m.json"
    bad.write_text('{"a": 1,\n  oops}')
    with pytest.raises(FileReadError, match=r"m\.json:2:\d+: not valid JSON"):
        read_json(bad)
    y = tmp_path / "c.yaml"
    y.write_text("a: [1,\n")
    with pytest.raises(FileReadError, match=r"c\.yaml:\d+:\d+: not valid YAML"):
        read_yaml(y)
    with pytest.raises(FileNotFoundError, match=r"nope\.json: JSON not found"):
        read_json(tmp_path / "nope.json")


def test_empty_baseline_npz_names_the_file(tmp_path):
    from fullbody_grasp.eval.baselines import read_baseline_clip

    p = tmp_path / "goal" / "goal_test" / "s10_apple_pass_1.npz"
    p.parent.mkdir(parents=True)
    p.write_bytes(b"")
    with pytest.raises(ValueError, match=r"s10_apple_pass_1\.npz: cannot be read as a baseline clip.*empty"):
        read_baseline_clip(p)


def test_root_is_the_checkout_the_user_stands_in(tmp_path):
    """A copied checkout run with the original's package writes into the copy: the root comes from the
    working directory (walking up to pyproject.toml + configs/), not from where the package lives."""
    co = _mini_checkout(tmp_path / "copy")
    (co / "sub" / "deeper").mkdir(parents=True)
    assert find_root(co / "sub" / "deeper") == co.resolve()
    assert find_root(tmp_path) is None
    probe = "from fullbody_grasp.config.loader import REPO_ROOT; from fullbody_grasp.pipeline.stage import " \
            "results_dir; from fullbody_grasp.config import load_config; print(REPO_ROOT); " \
            "print(results_dir(load_config('smoke')))"
    r = subprocess.run([sys.executable, "-c", probe], cwd=co / "sub", capture_output=True, text=True, timeout=120,
                       env={**{k: v for k, v in os.environ.items() if k != "FBG_ROOT"}, "PYTHONPATH": SRC})
    assert r.returncode == 0, r.stderr
    root, results = r.stdout.split()
    assert Path(root) == co.resolve() and Path(results) == co.resolve() / "results" / "smoke"
    # the copy's configs are the ones read
    base = co / "configs" / "base.yaml"
    base.write_text(base.read_text().replace("seed: 0", "seed: 4711", 1))
    r = _fbg(["config"], co / "sub")
    assert r.returncode == 0 and "seed: 4711" in r.stdout, (r.stdout[:300], r.stderr)


def test_outside_a_checkout_help_works_and_commands_say_where_to_go(tmp_path):
    r = _fbg(["--help"], tmp_path)
    assert r.returncode == 0 and "usage: fbg" in r.stdout
    r = _fbg(["config"], tmp_path)
    assert r.returncode == 2 and "no fullbody-grasp checkout at or above" in r.stderr and "FBG_ROOT" in r.stderr
    assert "Traceback" not in r.stderr


def test_push_and_pull_check_the_remote_before_any_work(tmp_path, monkeypatch):
    from fullbody_grasp.pipeline import dvcgen

    (tmp_path / ".dvc").mkdir()
    (tmp_path / ".dvc" / "config").write_text("[core]\n    autostage = true\n")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "xdg"))

    def boom(*a, **k):
        raise AssertionError("aligned or ran dvc before checking the remote")

    monkeypatch.setattr(dvcgen, "align", boom)
    monkeypatch.setattr(dvcgen, "_dvc", boom)
    monkeypatch.setattr(dvcgen, "ensure_pipeline_file", boom)
    with pytest.raises(dvcgen.NoRemote, match=r"no default DVC remote set.*dvc remote add -d NAME URL"):
        dvcgen.push("smoke", None, root=tmp_path)
    with pytest.raises(dvcgen.NoRemote, match="no default DVC remote"):
        dvcgen.pull("smoke", None, root=tmp_path)
    (tmp_path / ".dvc" / "config").write_text("[core]\n    remote = store\n['remote \"store\"']\n    url = /x\n")
    assert dvcgen.check_remote(None, tmp_path) == "store"
    with pytest.raises(dvcgen.NoRemote, match="no DVC remote named 'other'.*known: store"):
        dvcgen.check_remote("other", tmp_path)
    (tmp_path / ".dvc" / "config.local").write_text("['remote \"mine\"']\n    url = /y\n[core]\n    remote = mine\n")
    assert dvcgen.check_remote(None, tmp_path) == "mine"      # config.local wins, as in DVC


def test_cli_dvc_profile_matches_registry():
    from fullbody_grasp import cli
    from fullbody_grasp.pipeline.registry import DVC_PROFILE

    assert cli.DVC_PROFILE == DVC_PROFILE


def test_fbg_metrics_groups_per_stage_within_120_columns(tmp_path):
    import json

    from fullbody_grasp.pipeline.registry import concrete_stages
    from fullbody_grasp.report.metrics_view import metrics_report

    stages = concrete_stages("smoke")
    f = tmp_path / "results" / "smoke" / "eval" / "full" / "goal_test" / "metrics.json"
    f.parent.mkdir(parents=True)
    doc = {"provided": True, "phases": {p: {m: 0.5 for m in ("success", "gd", "fs", "iv", "id", "ttr", "cr")}
                                        for p in ("approaching", "manipulation")}, "per_object": {"apple": {"success": 0}}}
    doc["phases"]["approaching"]["ttr"] = None
    f.write_text(json.dumps(doc))
    lines = metrics_report(stages, tmp_path)
    assert max(len(x) for x in lines) <= 120
    text = "\n".join(lines)
    head = "evaluate__full__goal_test: results/smoke/eval/full/goal_test/metrics.json"
    assert head in text and "phases.manipulation.cr 0.5" in text and "per_object.apple.success 0" in text
    assert "phases.approaching.ttr --" in text
    assert "evaluate__none__goal_test: results/smoke/eval/none/goal_test/metrics.json\n  not measured yet" in text


def test_readme_example_clip_exists_in_the_smoke_renders():
    """The README's `fbg show` example names a clip the default job renders (reports/smoke/renders/*/index.json)."""
    import json
    import re

    readme = (REPO_ROOT / "README.md").read_text()
    examples = set(re.findall(r"fbg show '([^']+)'", readme))
    assert examples, "the README shows no `fbg show CLIP` example"
    idx = sorted((REPO_ROOT / "reports" / "smoke" / "renders").glob("*/index.json"))
    assert idx, "reports/smoke/renders/*/index.json missing: run the default job (make run)"
    clips = {c["clip"] for f in idx for c in json.loads(f.read_text())["clips"]}
    assert examples <= clips, f"README examples {sorted(examples - clips)} are not smoke clips ({sorted(clips)})"
    assert "stages are added" not in readme and "~/gd/env.sh" not in readme and "schema_values_to_yaml" not in readme
    assert "reports/smoke/report.md" in readme and "tensorboard --logdir results/" in readme


def test_align_and_push_print_what_they_hash(tmp_path, capsys):
    from fullbody_grasp.pipeline import dvcgen
    from fullbody_grasp.pipeline.registry import concrete_stages

    st = [cs for cs in concrete_stages("smoke") if cs.rule == "train_body_prior"]
    d = tmp_path / "results" / "smoke" / "priors" / "body"
    d.mkdir(parents=True)
    (d / "model_3.pt").write_bytes(b"x" * 2_000_000)
    (d / "summary.json").write_text("{}")
    dvcgen.print_plan("fbg align: hashing", st, tmp_path)
    out = capsys.readouterr().out
    assert "fbg align: hashing 1 stages, 2 files, 2.0 MB:" in out and "train_body_prior" in out
