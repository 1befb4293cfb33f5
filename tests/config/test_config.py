"""The typed config: every profile x variant validates; typos and wrong types fail early and clearly."""
import dataclasses
import itertools
import re
import typing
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
    assert cfg.hand_prior.ppo.actor_hidden_dims == [1024, 1024, 512, 512]
    assert cfg.hand_prior.ppo.learning_rate == 2e-5 and cfg.hoi.ppo.gamma == 0.99
    assert (cfg.hand_prior.num_envs, cfg.hoi.num_envs) == (8192, 2048)
    assert (cfg.body_prior.max_iterations, cfg.hoi.max_iterations) == (40000, 190000)
    r = cfg.body_prior_reward.terms
    assert r["r_xi"] == {"weight": 1.0, "beta_b": 0.2, "beta_h": 0.005, "alpha_b": 2.0, "alpha_h": 3.0}
    assert r["r_reg"] == {"weight": 1.0, "v_ref": 0.8, "cap": 10.0}
    h = cfg.hoi.reward.terms
    assert h["r_xi"] == {"weight": 1.0, "beta_b": 0.01, "beta_h": 0.01, "alpha_b": 1.25, "alpha_h": 3.0, "alpha_s": 0.008}
    assert (h["r_x"]["beta_x"], h["r_theta"]["beta_theta"], h["r_c_force"]["beta_c"]) == (0.01, 0.1, 15.0)
    assert (h["r_x"]["w_all"], h["r_x"]["alpha_all"], h["r_x"]["alpha_wrist"], h["r_theta"]["alpha"]) == (0.5, 1.25, 1.5, 2.5)
    assert (h["r_c_mask"]["alpha"], h["r_c_force"]["alpha"], h["r_reg"]["order"]) == (1.6, 0.25, 2)
    assert all(b["weight"] == 1.0 for b in h.values()) and cfg.hand_prior_reward.terms == {}


@pytest.mark.parametrize("override,new", [("hoi.reward.r_x_alpha_all=2", "hoi.reward.terms.r_x.alpha_all"),
                                          ("hoi.reward.weights.r_reg=0", "hoi.reward.terms.r_reg.weight"),
                                          ("body_prior_reward.v_wrist_ref=1", "body_prior_reward.terms.r_reg.v_ref"),
                                          ("hoi.reward.hand_fd_order=3", "hoi.reward.terms.r_reg.order")])
def test_an_old_reward_key_names_its_new_place(override, new):
    """Issue 26 moved each reward term's constants and weight into its own block: an old key fails naming
    the new one (command line here; base.yaml, profiles and ablation files go through the same check)."""
    with pytest.raises(ConfigError, match=re.escape(new)):
        load_config("smoke", overrides=[override])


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
    d = _write_cfg_tree(tmp_path, "hand_prior: {ppo: {learning_rate: 0.1}}\n")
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


# ---- one source for each value: base.yaml holds it, the schema declares type/permission/help -----

def _schema_fields(cls=None, prefix=""):
    from fullbody_grasp.config.schema import Config
    cls = cls or Config
    for f in dataclasses.fields(cls):
        tp = typing.get_type_hints(cls)[f.name]
        if dataclasses.is_dataclass(tp):
            yield from _schema_fields(tp, prefix + f.name + ".")
        else:
            yield prefix + f.name, f


def test_schema_holds_no_values():
    """No field of the schema carries a value (a default, a default_factory or an old-style const(value, help)):
    the only value of every constant is the one in configs/base.yaml."""
    from fullbody_grasp.config.schema import LEGACY, Config
    from fullbody_grasp.config.loader import build  # noqa: F401  (the loader builds Config from base.yaml)

    def walk(cls, prefix=""):
        for f in dataclasses.fields(cls):
            yield prefix + f.name, f
            tp = typing.get_type_hints(cls)[f.name]
            if dataclasses.is_dataclass(tp):
                yield from walk(tp, prefix + f.name + ".")

    with_value = [k for k, f in walk(Config) if f.default is not dataclasses.MISSING
                  or f.default_factory is not dataclasses.MISSING or LEGACY in f.metadata]
    assert not with_value, (f"schema.py fields with a value (also in configs/base.yaml): {with_value}; run "
                            f"`python scripts/schema_values_to_yaml.py` to keep only base.yaml's")
    assert all(("scale" in f.metadata and "help" in f.metadata) for _, f in _schema_fields()), \
        "every leaf field is declared with const(\"help\") or scale(\"help\")"


def test_schema_source_has_no_values_and_script_agrees():
    """The same from the source text (also catches a class not reachable from Config): the conversion
    script finds nothing to move and nothing that disagrees."""
    r = subprocess.run([sys.executable, "scripts/schema_values_to_yaml.py", "--check"], cwd=REPO_ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_help_is_not_a_value():
    """const("relu") in the new style reads as help; it must not be the value itself (an old-style field
    without help would be misread so)."""
    base = load_config("smoke", None)
    clash = []
    for key, f in _schema_fields():
        obj = base
        for k in key.split("."):
            obj = getattr(obj, k)
        if isinstance(obj, str) and obj and f.metadata["help"] == obj:
            clash.append(key)
    assert not clash, f"help text equals the value for {clash}: write const(\"<what it means>\")"


def test_base_yaml_missing_field_names_file_key_and_fix(tmp_path):
    d = _write_cfg_tree(tmp_path)
    text = (d / "base.yaml").read_text()
    assert "  impratio: 10.0" in text
    (d / "base.yaml").write_text(text.replace("  impratio: 10.0", "  # impratio removed"))
    with pytest.raises(ConfigError) as e:
        load_config("p", "v", config_dir=d)
    msg = str(e.value)
    assert "base.yaml" in msg and "missing config key 'sim.impratio'" in msg and "add `impratio:" in msg


def test_base_yaml_unknown_field_names_file_key_and_fix(tmp_path):
    d = _write_cfg_tree(tmp_path)
    (d / "base.yaml").write_text((d / "base.yaml").read_text().replace("  impratio: 10.0", "  impratio: 10.0\n  imp_ratio: 1.0"))
    with pytest.raises(ConfigError) as e:
        load_config("p", "v", config_dir=d)
    msg = str(e.value)
    assert "base.yaml" in msg and "unknown config key 'sim.imp_ratio'" in msg and "Did you mean 'sim.impratio'" in msg


def _run_script(tmp_path, schema_text, base_text, *args):
    (tmp_path / "schema.py").write_text(schema_text)
    (tmp_path / "base.yaml").write_text(base_text)
    r = subprocess.run([sys.executable, str(REPO_ROOT / "scripts/schema_values_to_yaml.py"), "--schema",
                        str(tmp_path / "schema.py"), "--base", str(tmp_path / "base.yaml"), *args],
                       capture_output=True, text=True)
    return r, (tmp_path / "schema.py").read_text()


_OLD = '''from dataclasses import dataclass, field
from .schema_helpers import const, scale


@dataclass
class PPO:
    lr: float = const(2e-5, "Adam (Sec. 5.1)")
    dims: list = const([256, 128],
                       "hidden " "sizes")
    n: int = scale(8, "worlds")
    ok: float = const("already new")


@dataclass
class Config:
    profile: str = scale("smoke", "profile")
    a: PPO = field(default_factory=PPO)
    b: PPO = field(default_factory=PPO)
'''


def test_script_moves_values_idempotently(tmp_path):
    base = "profile: smoke\na: {lr: 2.0e-5, dims: [256, 128], n: 8, ok: 1.0}\nb: {lr: 2.0e-5, dims: [256, 128], n: 4, ok: 1.0}\n"
    r, new = _run_script(tmp_path, _OLD, base)
    assert r.returncode == 1, r.stdout     # one disagreement (below): reported, the rest converted
    assert 'lr: float = const("Adam (Sec. 5.1)")' in new and 'dims: list = const("hidden sizes")' in new
    assert "a: PPO\n" in new and "default_factory" not in new and "2e-5" not in new
    assert 'profile: str = scale("profile")' in new
    # b.n = 4 in base.yaml: the schema's 8 is only a default that never ran; every key that uses the class is checked
    assert 'n: int = scale(8, "worlds")' in new and "DISAGREE b.n" in r.stdout
    r2, new2 = _run_script(tmp_path, new, base.replace("n: 4", "n: 8"))
    assert r2.returncode == 0 and 'n: int = scale("worlds")' in new2
    r3, new3 = _run_script(tmp_path, new2, base)      # idempotent: nothing left to move
    assert new3 == new2 and "0 field key(s) moved" in r3.stdout
    compile(new3, "schema.py", "exec")


def test_script_reports_missing_and_accepts_yaml(tmp_path):
    base = "profile: smoke\na: {lr: 1.0e-3, dims: [256, 128], ok: 1.0}\nb: {lr: 1.0e-3, dims: [256, 128], n: 8, ok: 1.0}\n"
    r, new = _run_script(tmp_path, _OLD, base, "--check")
    assert r.returncode == 1 and new == _OLD
    assert "MISSING a.n" in r.stdout and "DISAGREE a.lr" in r.stdout
    r, new = _run_script(tmp_path, _OLD, base, "--accept-yaml")
    assert r.returncode == 1 and 'lr: float = const("Adam (Sec. 5.1)")' in new and 'scale(8, "worlds")' in new


# ---- one PPO section (rsl-rl's key names) and one builder of the rsl-rl train config -----------------

_PPO_PATH = {"actor_hidden_dims": ("actor", "hidden_dims"), "critic_hidden_dims": ("critic", "hidden_dims"),
             "init_std": ("actor", "distribution_cfg", "init_std"), "activation": ("actor", "activation"),
             "obs_normalization": ("actor", "obs_normalization"), "num_steps_per_env": ("num_steps_per_env",),
             "save_interval": ("save_interval",),
             "init_at_random_ep_len": ("init_at_random_ep_len",),   # rsl-rl's learn argument, read by rl.runner
             # the project's levers (rl.perf.DeferredPPO's perf_cfg), not rsl-rl keys
             "fused_adam": ("algorithm", "perf_cfg", "fused_adam"),
             "defer_loss_reads": ("algorithm", "perf_cfg", "defer_loss_reads"),
             "tf32_matmul": ("algorithm", "perf_cfg", "tf32_matmul")}


def test_one_rsl_rl_builder_for_priors_and_hoi():
    import inspect

    from rsl_rl.algorithms import PPO

    from fullbody_grasp.config import replace
    from fullbody_grasp.config.schema import PPOConfig
    from fullbody_grasp.rl.train import hoi_train_cfg, rsl_train_cfg

    cfg = load_config("paper", "full")
    ppo_args = set(inspect.signature(PPO.__init__).parameters)
    for built, sec in ((rsl_train_cfg(cfg.hand_prior), cfg.hand_prior), (hoi_train_cfg(cfg.hoi, 64, 64), cfg.hoi)):
        for f in dataclasses.fields(PPOConfig):       # every PPO field lands at rsl-rl's key of the same name
            node = built
            for k in _PPO_PATH.get(f.name, ("algorithm", f.name)):
                node = node[k]
            assert node == getattr(sec.ppo, f.name), f.name
        extra = set(built["algorithm"]) - {"class_name", "ase_cfg", "tguid_cfg", "perf_cfg"}
        assert extra <= ppo_args, f"not rsl-rl PPO arguments: {extra - ppo_args}"
    a, b = rsl_train_cfg(cfg.hand_prior), hoi_train_cfg(cfg.hoi, 64, 64)
    assert set(a) == set(b) and set(a["algorithm"]) - {"ase_cfg"} == set(b["algorithm"]) - {"tguid_cfg"}
    h = replace(cfg.hoi, num_envs=3, learning_rate=1e-3)   # reaches hoi.ppo
    assert (h.num_envs, h.ppo.learning_rate, cfg.hoi.ppo.learning_rate) == (3, 1e-3, 2e-5)
    assert hoi_train_cfg(h, 1, 1)["algorithm"]["learning_rate"] == 1e-3
    with pytest.raises(TypeError, match="lr_typo"):
        replace(cfg.hoi, lr_typo=1)


def test_ppo_scale_keys_from_profiles():
    smoke, paper = load_config("smoke", "full"), load_config("paper", "full")
    assert (smoke.hand_prior.ppo.num_mini_batches, smoke.hoi.ppo.save_interval) == (2, 2)
    assert (paper.body_prior.ppo.num_mini_batches, paper.hoi.ppo.num_mini_batches) == (16, 4)
    assert paper.hoi.ppo.num_steps_per_env == paper.hand_prior.ppo.num_steps_per_env == 32     # Sec. 5.1


def test_script_migrates_ppo_fields_into_the_ppo_section(tmp_path):
    """An old-style PriorConfig (PPO fields flat, values in the schema) comes out with its PPO fields in
    PPOConfig (``ppo``), the preamble's const()/scale() without values, and no value left."""
    old = '''from dataclasses import dataclass, field


def const(default, help=""):
    return field(default=default)


def scale(default, help=""):
    return field(default=default)


@dataclass
class PriorConfig:
    num_envs: int = scale(8192, "worlds")
    max_iterations: int = scale(40000, "epochs")
    learning_rate: float = const(2e-5, "Adam")
    latent_dim: int = const(64, "ASE")
    save_interval: int = scale(500, "")


@dataclass
class Config:
    hand_prior: PriorConfig = field(default_factory=PriorConfig)
'''
    base = "hand_prior: {num_envs: 8, max_iterations: 4, latent_dim: 64, ppo: {learning_rate: 2.0e-5}}\n"
    r, new = _run_script(tmp_path, old, base.replace("num_envs: 8", "num_envs: 8192").replace("max_iterations: 4",
                                                                                              "max_iterations: 40000"))
    assert r.returncode == 0, r.stdout
    assert "class PPOConfig" in new and "    ppo: PPOConfig\n" in new and "learning_rate: float = const(\"Adam\")" not in new
    assert 'latent_dim: int = const("ASE")' in new and "def _declare(" in new and "hand_prior: PriorConfig\n" in new
    ns: dict = {}
    exec(compile(new.replace("from __future__ import annotations\n", ""), "schema.py", "exec"), ns)
    assert {f.name for f in dataclasses.fields(ns["PriorConfig"])} == {"num_envs", "max_iterations", "latent_dim", "ppo"}
    r2, new2 = _run_script(tmp_path, new, base)
    assert new2 == new and r2.returncode == 0
