"""The typed config: every profile x variant validates; typos and wrong types fail early and clearly."""
import dataclasses
import itertools
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from fullbody_grasp.config import ConfigError, available, load_config
from fullbody_grasp.config.loader import CONFIG_DIR, REPO_ROOT

PROFILES = available("profiles")
VARIANTS = available("ablations")


def test_profiles_and_variants_exist():
    assert set(PROFILES) == {"smoke", "gpu", "paper"}
    assert set(VARIANTS) == {"none", "decoupling", "no_tguid", "full"}


@pytest.mark.parametrize("profile,variant", list(itertools.product(PROFILES, VARIANTS)))
def test_every_combination_validates(profile, variant):
    cfg = load_config(profile, variant)
    assert cfg.profile == profile and cfg.variant.name == variant
    assert cfg.sim.sim_hz % cfg.sim.policy_hz == 0
    assert cfg.hand_prior.num_envs > 0 and cfg.hoi.max_iterations > 0


def test_ablation_rows_match_tab3():
    rows = {v: load_config("smoke", v).variant for v in VARIANTS}
    assert (rows["none"].decoupling, rows["none"].two_stage, rows["none"].target_guidance) == (False, False, False)
    assert (rows["decoupling"].decoupling, rows["decoupling"].two_stage) == (True, False)
    assert (rows["no_tguid"].two_stage, rows["no_tguid"].target_guidance) == (True, False)
    assert rows["full"].target_guidance


def test_paper_constants():
    cfg = load_config("paper", "full")
    assert (cfg.sim.sim_hz, cfg.sim.policy_hz) == (120, 30)
    assert cfg.hand_prior.actor_hidden == [1024, 1024, 512, 512]
    assert cfg.hand_prior.learning_rate == 2e-5 and cfg.hoi.gamma == 0.99
    assert (cfg.hand_prior.num_envs, cfg.hoi.num_envs) == (8192, 2048)
    assert (cfg.body_prior.max_iterations, cfg.hoi.max_iterations) == (40000, 190000)
    r = cfg.body_prior_reward
    assert (r.beta_b, r.beta_h, r.alpha_b, r.alpha_h) == (0.2, 0.005, 2.0, 3.0)
    h = cfg.hoi.reward
    assert (h.beta_b, h.beta_h, h.alpha_b, h.alpha_h, h.alpha_s) == (0.01, 0.01, 1.25, 3.0, 0.008)
    assert (h.beta_x, h.beta_theta, h.beta_c) == (0.01, 0.1, 15.0)


def _leaf_paths(obj, prefix=""):
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            yield from _leaf_paths(v, prefix + f.name + ".")
        else:
            yield prefix + f.name


def _yaml_paths(d, prefix=""):
    """Every key path of the YAML, sections included (a dict-valued field such as
    humanoid.collision_shapes is a section in YAML and one leaf in the schema)."""
    for k, v in d.items():
        yield prefix + k
        if isinstance(v, dict):
            yield from _yaml_paths(v, prefix + k + ".")


def test_base_yaml_sets_every_field():
    """No constant silently falls back to a dataclass default: base.yaml is the record."""
    base = yaml.safe_load((CONFIG_DIR / "base.yaml").read_text())
    missing = set(_leaf_paths(load_config("smoke", None))) - set(_yaml_paths(base))
    assert not missing, f"configs/base.yaml lacks: {sorted(missing)}"


def _write_cfg_tree(tmp_path: Path, profile_text: str = "", variant_text: str = "variant: {}\n") -> Path:
    (tmp_path / "profiles").mkdir()
    (tmp_path / "ablations").mkdir()
    (tmp_path / "base.yaml").write_text((CONFIG_DIR / "base.yaml").read_text())
    (tmp_path / "profiles" / "p.yaml").write_text(profile_text or "run: {device: cpu}\n")
    (tmp_path / "ablations" / "v.yaml").write_text(variant_text)
    return tmp_path


def test_typo_names_key_and_file(tmp_path):
    d = _write_cfg_tree(tmp_path, "hand_prior:\n  lr_typo: 1\n")
    with pytest.raises(ConfigError) as e:
        load_config("p", "v", config_dir=d)
    msg = str(e.value)
    assert "hand_prior.lr_typo" in msg and "p.yaml" in msg


def test_wrong_type_rejected(tmp_path):
    d = _write_cfg_tree(tmp_path, "hoi: {num_envs: many}\n")
    with pytest.raises(ConfigError, match="hoi.num_envs"):
        load_config("p", "v", config_dir=d)


def test_profile_may_not_change_constants(tmp_path):
    d = _write_cfg_tree(tmp_path, "hand_prior: {learning_rate: 0.1}\n")
    with pytest.raises(ConfigError, match="constant of the method"):
        load_config("p", "v", config_dir=d)


def test_variant_may_only_touch_variant(tmp_path):
    d = _write_cfg_tree(tmp_path, variant_text="hoi: {num_envs: 4}\n")
    with pytest.raises(ConfigError, match="variant"):
        load_config("p", "v", config_dir=d)


def test_override_and_unknown_profile():
    cfg = load_config("smoke", "full", ["hoi.num_envs=3", "data.grab_root=/x"])
    assert cfg.hoi.num_envs == 3 and cfg.data.grab_root == "/x"
    with pytest.raises(ConfigError, match="not found"):
        load_config("nonexistent", "full")


def test_cli_typo_fails_before_work():
    r = subprocess.run([sys.executable, "-m", "fullbody_grasp.cli", "config", "--set", "hand_prior.lr_typo=1"],
                       cwd=REPO_ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and "hand_prior.lr_typo" in r.stderr
