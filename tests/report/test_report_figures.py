"""Figures: byte-stable PNGs; training curves from tensorboard events and from CSV."""
from pathlib import Path

import numpy as np
import pytest

from fullbody_grasp.config import load_config
from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.report import figures as F
from fullbody_grasp.report import tables as T
from fullbody_grasp.pipeline.registry import ABLATIONS, TEST_SPLITS

FIXTURE = Path(__file__).parents[1] / "golden" / "metrics_fixture" / "eval"
CFG = load_config("smoke", None)


def _png_size(path):
    b = Path(path).read_bytes()
    assert b[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(b[16:20], "big"), int.from_bytes(b[20:24], "big")


def test_per_object_and_metrics_plots_are_byte_stable(tmp_path):
    ms = T.load_metrics_set(FIXTURE, "smoke", CFG.eval.baselines, ABLATIONS, TEST_SPLITS)
    paper = T.load_paper_reported(REPO_ROOT / CFG.eval.paper_reported)
    po = ms.ours[("full", "goal_test")]["per_object"]
    a = F.plot_per_object(po, paper["tab_trajectory_per_object"], tmp_path / "a.png")
    b = F.plot_per_object(po, paper["tab_trajectory_per_object"], tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes() and _png_size(a) == (800, 320)
    assert b"Software" not in a.read_bytes()
    rows = [(name, vals, pv) for _s, _g, name, _d, vals, pv in T.evaluation_rows(ms, paper)]
    assert len(rows) == 7 and rows[4][1] is None          # IMoS not provided: no bars, "n/a"
    c = F.plot_metrics_vs_paper(rows, tmp_path / "c.png")
    d = F.plot_metrics_vs_paper(rows, tmp_path / "d.png")
    assert c.read_bytes() == d.read_bytes()


def test_training_curves_from_tensorboard(tmp_path):
    from torch.utils.tensorboard import SummaryWriter
    w = SummaryWriter(log_dir=str(tmp_path / "run"))
    for i in range(5):
        w.add_scalar("Train/mean_reward", float(i * i), i)
        w.add_scalar("Loss/value", 1.0 / (i + 1), i)
    w.close()
    sc = F.read_scalars(tmp_path / "run")
    assert set(sc) == {"Train/mean_reward", "Loss/value"}
    steps, vals = sc["Train/mean_reward"]
    assert steps.tolist() == [0, 1, 2, 3, 4] and vals.tolist() == [0, 1, 4, 9, 16]
    p = F.plot_training_curves(sc, tmp_path / "curves.png")
    assert p.read_bytes() == F.plot_training_curves(sc, tmp_path / "curves2.png").read_bytes()


def test_training_curves_from_csv(tmp_path):
    wide = tmp_path / "wide.csv"
    wide.write_text("step,reward,loss\n0,1.0,3\n2,2.0,\n1,1.5,2\n")
    sc = F.read_scalars(wide)
    assert sc["reward"][0].tolist() == [0, 1, 2] and sc["reward"][1].tolist() == [1.0, 1.5, 2.0]
    assert sc["loss"][0].tolist() == [0, 1]
    long = tmp_path / "long.csv"
    long.write_text("step,tag,value\n0,a,1\n1,a,2\n0,b,5\n")
    assert F.read_scalars(long)["b"][1].tolist() == [5.0]
    (tmp_path / "bad.csv").write_text("iter,x\n0,1\n")
    with pytest.raises(ValueError, match="'step' column"):
        F.read_scalars(tmp_path / "bad.csv")
    with pytest.raises(FileNotFoundError, match="no tensorboard event files"):
        (tmp_path / "empty").mkdir()
        F.read_scalars(tmp_path / "empty")
    with pytest.raises(ValueError, match="no scalars to plot"):
        F.plot_training_curves(sc, tmp_path / "x.png", tags=["nope"])


def test_write_eval_figures_with_nothing_computed(tmp_path):
    ms = T.load_metrics_set(tmp_path / "eval", "smoke", CFG.eval.baselines, ABLATIONS, TEST_SPLITS)
    paper = T.load_paper_reported(REPO_ROOT / CFG.eval.paper_reported)
    paths = F.write_eval_figures(ms, paper, tmp_path / "fig")
    assert [p.name for p in paths] == ["per_object.png", "metrics_vs_paper.png"]
    assert all(_png_size(p)[0] > 0 for p in paths)


def test_every_declared_curve_tag_has_a_readable_name_and_unit():
    """Each tag an env declares (LOG_KEYS) and each algorithm tag the figures plot has a readable title and a
    y-label: a new reward term without an entry in figures.CURVE_LABELS fails here."""
    from fullbody_grasp.pipeline.training import HOI_CURVE_TAGS, HOI_FINAL_TAGS, PRIOR_ALGO_TAGS, curve_tags
    from fullbody_grasp.report.figures import curve_label
    from fullbody_grasp.tasks.envs import ENV_CLASSES
    from fullbody_grasp.tasks.envs.hoi_env import HOIEnv
    from fullbody_grasp.compose.hierarchical_hoi import HOIHierarchicalEnv

    tags = set(PRIOR_ALGO_TAGS + HOI_CURVE_TAGS + HOI_FINAL_TAGS)
    for cls in [*ENV_CLASSES.values(), HOIEnv, HOIHierarchicalEnv]:
        tags |= set(curve_tags(cls.LOG_KEYS))
    unlabelled = sorted(t for t in tags if curve_label(t) is None)
    assert not unlabelled, f"add these to report.figures.CURVE_LABELS: {unlabelled}"
    assert curve_label("HOI/weighted/r_x") == ("weighted r_x: hand joint positions", "reward per step")
    assert curve_label("HOI/wrist_object_dist")[1] == "m"
    assert curve_label("Episode//body/root_target_dist") == ("Root-target distance [body]", "m")
    # the term table's names (tasks.terms): raw, weighted and per-episode values of one term, a termination
    assert curve_label("/body/episode/r_xi") == ("weighted r_ξ: root and wrist targets, summed over the last "
                                                 "episode [body]", "reward per episode")
    assert curve_label("/body/weighted/r_reg") == ("weighted r_reg: smoothness [body]", "reward per step")
    assert curve_label("/body/fell") == ("Humanoid fell [body]", "fraction of worlds")


def test_training_figure_puts_return_and_episode_length_first(tmp_path):
    from PIL import Image

    from fullbody_grasp.report.figures import curve_order, plot_training_curves

    sc = {t: ([0, 1, 2], [1.0, 2.0, 3.0]) for t in ("HOI/r_x", "Loss/value", "Train/mean_episode_length",
                                                    "Train/mean_reward")}
    assert curve_order(sc, ["HOI/r_x", "Loss/value"]) == ["Train/mean_reward", "Train/mean_episode_length",
                                                          "HOI/r_x", "Loss/value"]
    png = plot_training_curves(sc, tmp_path / "c.png", tags=["HOI/r_x", "Loss/value"], title="t")
    assert Image.open(png).size[0] >= 1000                        # four readable panels in a row
