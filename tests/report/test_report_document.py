"""stages/make_report.py on a fixture: report.md with the tables (same numbers as the LaTeX), a
GIF per test split with more than one frame, relative links, captions with profile and data."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import load_stage
from fullbody_grasp.config.loader import REPO_ROOT
from fullbody_grasp.pipeline.registry import ABLATIONS, TEST_SPLITS

FIXTURE = Path(__file__).parents[1] / "golden" / "metrics_fixture" / "eval"


def _rollouts(path: Path, n=2, T=12):
    """A rollouts.npz like stages/evaluate.py writes: a stick body walking towards a box."""
    from fullbody_grasp.bodymodel.skeleton import rest_joints

    J = rest_joints()                                   # (55, 3) T-pose, y up
    J = J[:, [0, 2, 1]] * np.array([1, -1, 1])          # z up
    J[:, 2] -= J[:, 2].min()
    joints = np.stack([np.stack([J + [0.05 * t, 0.0, 0.0] for t in range(T)]) for _ in range(n)]).astype(np.float32)
    quat = np.tile([0, 0, 0, 1.0], (n, T, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, clip=np.array([f"s1/box_{i}@0" for i in range(n)]), object=np.array(["box"] * n),
                        n_frames=np.array([T, T - 2][:n]), clip_frames=np.full(n, T), joints=joints, success=np.array([True, False][:n]),
                        object_pos=np.tile([0.8, 0.0, 0.8], (n, T, 1)), object_quat=quat,
                        table_pos=np.tile([0.8, 0.0, 0.75], (n, T, 1)), table_quat=quat,
                        body_pos=np.zeros((n, T, 3, 3)), hand_contact=np.zeros((n, T), bool),
                        targets=np.tile([0.7, -0.1, 1.0], (n, 3, 1)), target_frames=np.tile([4, 6, 8], (n, 1)))


@pytest.fixture()
def stage(tmp_path, monkeypatch):
    import trimesh

    from fullbody_grasp.data.preprocess_io import FORMAT_VERSION

    mod = load_stage("make_report")
    (tmp_path / "configs").mkdir()
    shutil.copy(REPO_ROOT / "configs" / "paper_reported.yaml", tmp_path / "configs")
    res = tmp_path / "results" / "smoke"
    shutil.copytree(FIXTURE, res / "eval")
    for d in ("priors", "hoi"):                          # the training stages' summary.json (the budget)
        shutil.copytree(FIXTURE.parent / d, res / d)
    for split in ("goal_test", "s10_test"):
        _rollouts(res / "eval" / "full" / split / "rollouts.npz")
    (res / "objects" / "box").mkdir(parents=True)
    trimesh.creation.box(extents=(0.06, 0.06, 0.06)).export(res / "objects" / "box" / "visual.ply")
    (res / "objects" / "table.json").write_text(json.dumps({"extents": [0.6, 1.0, 0.05], "top_center_local": [0, 0, 0]}))
    (res / "preprocessed").mkdir()
    (res / "preprocessed" / "index.json").write_text(json.dumps({"format_version": FORMAT_VERSION,
                                                                  "data_source": "synthetic"}))
    figs = tmp_path / "reports" / "smoke" / "figures"
    figs.mkdir(parents=True)
    shutil.copy(Path(__file__).parents[1] / "golden" / "tables" / "tab_evaluation.tex", figs / "not_a_figure.tex")
    from fullbody_grasp.report.figures import plot_training_curves
    plot_training_curves({"loss": ([0, 1, 2], [3.0, 2.0, 1.5])}, figs / "train_hand_prior.png")
    monkeypatch.setattr(mod, "REPO_ROOT", tmp_path)
    monkeypatch.setattr(mod, "results_dir", lambda cfg: res)
    monkeypatch.setattr(mod, "reports_root", lambda cfg: tmp_path / "reports" / cfg.profile)
    return mod, tmp_path


def test_help():
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "stages/make_report.py", "--help"], cwd=REPO_ROOT, capture_output=True, text=True)
    assert r.returncode == 0 and "--profile" in r.stdout


def _renders(rep: Path, split: str = "goal_test") -> None:
    """What render_rollouts leaves for one split: per clip MP4, GIF, still and the index."""
    from PIL import Image

    d = rep / "renders" / split
    d.mkdir(parents=True)
    Image.new("RGB", (768, 288)).save(d / "s1_box_0_0.gif")
    (d / "s1_box_0_0.mp4").write_bytes(b"mp4")
    (d / "s1_box_0_0.png").write_bytes(b"png")
    (d / "index.json").write_text(json.dumps({
        "split": split, "variant": "full", "profile": "smoke", "data_source": "synthetic", "clips": [
            {"clip": "s1/box_0@0", "object": "box", "rows": ["policy rollout", "ground truth"], "frames": 12,
             "fps": 30, "success": False, "files": ["s1_box_0_0.mp4", "s1_box_0_0.gif", "s1_box_0_0.png"]}]}))


def test_report_with_tables_figures_and_gifs(stage):
    """Also: where render_rollouts rendered a split (here goal_test), the report shows its per-clip mesh GIFs
    linked to the MP4, not the stick-figure GIF; a split without renders keeps the stick figures, labelled."""
    from PIL import Image

    mod, tmp = stage
    _renders(tmp / "reports" / "smoke")
    mod.main(["--profile", "smoke", "--set", "report.video_clips=2", "--set", "report.video_frame_stride=4"])
    rep = tmp / "reports" / "smoke"
    text = (rep / "report.md").read_text()
    gt_g = json.loads((FIXTURE / "ground_truth" / "goal_test" / "metrics.json").read_text())
    gd = f"| {gt_g['phases']['approaching']['gd']:.1f} | 5.9 |"    # GD ours | GD paper, Tab. 1 ground-truth row
    assert gd in text
    assert 'columns labelled "paper"' in text and "parenthes" not in text
    for title in ("Tab. 1", "Tab. 2", "Tab. 3", "Tab. 4", "Tab. 5"):
        assert f"### {title}" in text
    assert "`no_tguid` [not measured: its evaluate stage has not run]" in text   # the fixture lacks that variant
    assert "IMoS (S10 test set) [not provided]" in text and "Ground-truth [not" not in text   # baseline files only
    first = text.split("\n\n")[1]                                # the first paragraph: the budget, far below the paper's
    assert first.startswith("**Training budget far below the paper's.**"), first
    assert "trained the priors 4 iterations each" in first and "HOI policy (`full`) 4 iterations" in first
    assert "cpu" in first
    assert "40,000 prior and 190,000 HOI iterations" in first
    assert "Training budget: priors 4 it." in text.split("### Tab. 1")[1].split("|")[0]   # Tab. 1's caption
    assert "| HOI stage 2 | full | 2 | 8 | 32 | 512 | cpu |" in text                     # the budget table
    assert "tensorboard --logdir results/smoke" in text
    assert "Profile `smoke`; data: synthetic" in text
    videos = text.split("## Videos")[1].split("\n## ")[0]
    assert "[![goal_test, s1/box_0@0 (box; no success): policy rollout beside ground truth; variant full, profile " \
           "smoke, data synthetic](renders/goal_test/s1_box_0_0.gif)](renders/goal_test/s1_box_0_0.mp4)" in videos
    assert "[MP4](renders/goal_test/s1_box_0_0.mp4)" in videos and "red: contact" in videos
    assert "videos/goal_test.gif" not in videos and not (rep / "videos" / "goal_test.gif").exists()
    gif = rep / "videos" / "s10_test.gif"                          # no renders: the stick figures
    assert "](videos/s10_test.gif)" in videos and "stick figures" in videos   # relative link
    im = Image.open(gif)
    assert im.n_frames == 3 and gif.stat().st_size < 2_000_000   # 12 frames, every 4th
    assert "s10_test: policy rollouts (variant full); profile smoke, data synthetic" in text
    assert "](figures/train_hand_prior.png)" in text and "not_a_figure" not in text
    assert "](figures/eval/per_object.png)" in text and (rep / "figures" / "eval" / "per_object.png").is_file()


def test_markdown_tables_carry_the_latex_numbers():
    """Every number printed in a LaTeX table (ours and paper columns) appears in its Markdown twin."""
    import re

    from fullbody_grasp.report import markdown, tables

    ms = tables.load_metrics_set(FIXTURE, "smoke", [["goal", "approaching", "goal_test"], ["imos", "manipulation", "s10_test"]], ABLATIONS, TEST_SPLITS)
    paper = tables.load_paper_reported(REPO_ROOT / "configs" / "paper_reported.yaml")
    num = re.compile(r"(?<![\w.])\d+\.\d+(?:/\d+\.\d+\*)?")
    for tex, md in ((tables.tab_evaluation, markdown.md_evaluation), (tables.tab_ablation, markdown.md_ablation),
                    (tables.tab_no_smoothing, markdown.md_no_smoothing),
                    (tables.tab_trajectory_per_object, markdown.md_per_object)):
        body = tex(ms, paper, with_paper=True).split(r"\midrule\midrule")[1].split(r"\bottomrule")[0]
        text = md(ms, paper)
        latex_nums = num.findall(body)
        assert latex_nums, tex.__name__
        md_nums = num.findall(text.split("|---", 1)[1])
        assert sorted(latex_nums) == sorted(md_nums), tex.__name__


def test_rollout_clip_labels_say_success_and_termination(stage):
    from fullbody_grasp.config import load_config

    mod, tmp = stage
    res = tmp / "results" / "smoke"
    clips = mod.rollout_clips(load_config("smoke"), res, res / "eval" / "full" / "goal_test" / "rollouts.npz",
                              [0.6, 1.0, 0.05])
    assert [c.label for c in clips] == ["s1/box_0@0 (success)", "s1/box_1@0 (no success, terminated at 0.3 s)"]
    assert clips[1].joints.shape == (10, 55, 3)        # cut at the termination


def _md_rows(text: str) -> tuple[list, list]:
    """(header cells, body rows as cell lists) of the one Markdown table in ``text``."""
    lines = [ln for ln in text.splitlines() if ln.startswith("|")]
    split = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in lines]
    assert set(lines[1]) <= set("|-"), lines[1]
    return split[0], split[2:]


def test_markdown_ours_and_paper_in_separate_labelled_columns():
    """No cell mixes ours and the paper's; each metric has an "ours" and a "paper" column, cell for cell
    equal (bold included) to the LaTeX *_vs_paper table's; the captions say which columns are the paper's."""
    import re

    from fullbody_grasp.report import markdown, tables

    ms = tables.load_metrics_set(FIXTURE, "smoke", [["goal", "approaching", "goal_test"], ["imos", "manipulation", "s10_test"]], ABLATIONS, TEST_SPLITS)
    paper = tables.load_paper_reported(REPO_ROOT / "configs" / "paper_reported.yaml")
    num = re.compile(r"(?<![\w.])\d+\.\d+(?:/\d+\.\d+\*)?")
    n_bold = 0
    for tex, md, cols in ((tables.tab_evaluation, markdown.md_evaluation, tables.EVAL_COLUMNS),
                          (tables.tab_ablation, markdown.md_ablation, tables.SUCCESS_TTR),
                          (tables.tab_no_smoothing, markdown.md_no_smoothing, tables.NOSMOOTH_COLUMNS),
                          (tables.tab_trajectory_per_object, markdown.md_per_object, tables.SUCCESS_TTR)):
        text = md(ms, paper)
        assert "parenthes" not in text and 'Columns "… paper": the numbers printed in Braun et al.' in text
        assert "on GRAB; not comparable with ours, computed on synthetic data" in text
        header, rows = _md_rows(text)
        metric_heads = header[-2 * len(cols):]
        assert metric_heads[0::2] == [f"{markdown._HEAD[c.key]} ours" for c in cols], tex.__name__
        assert metric_heads[1::2] == [f"{markdown._HEAD[c.key]} paper" for c in cols], tex.__name__
        body = tex(ms, paper, with_paper=True).split(r"\midrule\midrule")[1].split(r"\bottomrule")[0]
        latex_rows = [ln.strip()[:-2].strip().split(" & ") for ln in body.splitlines()
                      if ln.strip().endswith("\\\\") and "multicolumn" not in ln]
        assert len(rows) == len(latex_rows) > 0, tex.__name__
        for r, lr in zip(rows, latex_rows):
            assert len(r) == len(header), r
            for cell in r:
                assert not re.search(r"\d \(\d", cell) and len(num.findall(cell)) <= 1, (tex.__name__, cell)
            ours_md = r[-2 * len(cols)::2]
            ours_tex = [re.sub(r"\\textbf\{(.*)\}", r"**\1**", c) for c in lr[-2 * len(cols)::2]]
            assert ours_md == ours_tex, (tex.__name__, r, lr)          # same numbers, same bold
            assert r[-2 * len(cols) + 1::2] == lr[-2 * len(cols) + 1::2], (tex.__name__, r, lr)
            n_bold += sum(c.startswith("**") for c in ours_md)
    assert n_bold > 0                                                  # the fixture has best-of-block cells


def test_prior_skill_section_shows_the_metrics():
    from fullbody_grasp.report.markdown import md_prior_skill

    assert "Not provided" in md_prior_skill(None)
    s = {"n": 4, "median_m": 0.15, "p90_m": 0.4, "within_10cm": 0.25, "within_20cm": 0.5}
    m = {"profile": "smoke", "data_source": "synthetic", "heldout_seed": 1000,
         "body": {"root_error": s, "wrist_error": s, "root_distance_at_draw": s, "wrist_distance_at_draw": s,
                  "fall_rate": 0.125, "falls": 1, "episodes": 8, "target_hold_s": 2.5},
         "hand": {"heldout_split": "goal_test",
                  "style": {"disc_reference_mean": 0.61, "disc_rollout_mean": 0.42},
                  "grasp": {"min_contacts": 3, "object": "mug", "closure_rate": 0.375, "closure_rate_open_hand": 0.0,
                            "mean_finger_contacts": 2.5, "mean_finger_contacts_open_hand": 0.0}}}
    text = md_prior_skill(m)
    for want in ("| root error at the end of the hold | 0.150 | 0.400 | 0.25 | 0.50 | 4 |", "Fall rate: 0.125",
                 "| 0.610 |", "| 0.420 |", "(object `mug`) | 0.38 |", "synthetic"):
        assert want in text, (want, text)
    assert "reference grasp pose" not in text and "reference's own grasp pose" not in text
    m["hand"]["grasp"]["closure_rate_reference_pose"] = 0.156
    assert "references' grasps would score) | 0.16 |" in md_prior_skill(m)

