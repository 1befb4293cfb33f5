"""Ablations as config deltas (config/ablations.py): an ablation file may set any key of the whitelist
``ABLATION_KEYS`` (a reward ablation is one YAML file), and Tab. 3's switch columns come from the files."""
import shutil

import pytest

from fullbody_grasp.config import ConfigError, load_config
from fullbody_grasp.config.ablations import ABLATION_KEYS, ablation_table, allowed
from fullbody_grasp.config.loader import CONFIG_DIR
from fullbody_grasp.report import markdown, tables

NO_REG = ("# r_T without its regularisation term\n"
          "variant: {decoupling: true, two_stage: true, target_guidance: true}\n"
          "hoi: {reward: {terms: {r_reg: {weight: 0.0}}}}\n")


def _configs(tmp_path, extra: dict) -> "Path":
    d = tmp_path / "configs"
    shutil.copytree(CONFIG_DIR, d)
    for name, text in extra.items():
        (d / "ablations" / f"{name}.yaml").write_text(text)
    return d


def test_the_repository_table_is_the_papers():
    ab = ablation_table()
    assert ab.variants == ["none", "decoupling", "no_tguid", "full"] and ab.main == "full"
    assert ab.columns == ["variant.decoupling", "variant.two_stage", "variant.target_guidance"]
    assert ab.labels() == ["decoupling", "two-stage", "t-guid."]
    assert ab.flags["no_tguid"] == [True, True, False]


def test_a_reward_ablation_is_one_yaml_file(tmp_path):
    d = _configs(tmp_path, {"no_reg": NO_REG})
    cfg = load_config("smoke", "no_reg", config_dir=d)
    w = cfg.hoi.reward.terms
    assert w["r_reg"]["weight"] == 0.0 and w["r_x"]["weight"] == 1.0 and cfg.variant.name == "no_reg"
    assert w["r_reg"]["order"] == 2 and cfg.variant.target_guidance      # the rest of the block stays
    ab = ablation_table(config_dir=d)
    assert ab.columns[-1] == "hoi.reward.terms.r_reg.weight" and ab.labels()[-1] == "r_reg"
    assert ab.flag("no_reg", "hoi.reward.terms.r_reg.weight") is False
    assert all(ab.flag(v, "hoi.reward.terms.r_reg.weight") for v in ("none", "decoupling", "no_tguid", "full"))
    assert set(ab.variants) == {"none", "decoupling", "no_tguid", "full", "no_reg"}


def test_tab3_columns_and_rows_come_from_the_files(tmp_path):
    d = _configs(tmp_path, {"no_reg": NO_REG})
    ab = ablation_table(config_dir=d)
    paper = tables.load_paper_reported(CONFIG_DIR.parent / "configs" / "paper_reported.yaml")
    ms = tables.load_metrics_set(tmp_path / "eval", "smoke", [], ab, ["goal_test", "s10_test"])
    tex = tables.tab_ablation(ms, paper, with_paper=True)
    assert r"\textit{r\_reg}" in tex and r"\textit{t-guid.}" in tex
    assert tex.count(r"\\") - tex.count(r"\\ \midrule") >= 5      # a row per file
    assert tables.paper_ablation_row(ab, paper, "no_reg") is None  # the paper has no such row
    assert tables.paper_ablation_row(ab, paper, "full")["success"] == 0.79
    md = markdown.md_ablation(ms, paper)
    assert "r_reg" in md and "`no_reg`" in md


@pytest.mark.parametrize("text,key", [("hoi: {num_envs: 4}\n", "hoi.num_envs"),
                                      ("hoi: {reward: {contact_force_threshold: 2.0}}\n", "hoi.reward.contact_force_threshold"),
                                      ("sim: {policy_hz: 60}\n", "sim")])
def test_a_key_off_the_whitelist_is_rejected(tmp_path, text, key):
    d = _configs(tmp_path, {"bad": text})
    with pytest.raises(ConfigError) as e:
        load_config("smoke", "bad", config_dir=d)
    msg = str(e.value)
    assert "bad.yaml" in msg and key in msg and "hoi.reward.terms.*.weight" in msg


def test_whitelist_matches_whole_segments():
    assert allowed("hoi.reward.terms.r_x.weight") and allowed("variant.decoupling") and allowed("hoi.reward.w_style")
    assert not allowed("hoi.reward.terms.r_x") and not allowed("hoi.reward.terms.r_x.alpha_all")
    assert not allowed("hoi.reward.terms.r_x.weight.y") and not allowed("variant.name")
    assert "hoi.reward.terms.*.weight" in ABLATION_KEYS
