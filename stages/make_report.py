#!/usr/bin/env python
"""Stage make_report: reports/<profile>/report.md, a report a person reads.

Reads the metrics files (``results/<p>/eval/**/metrics.json``, missing ones read "not provided"),
the paper's numbers (``eval.paper_reported``), the training-curve PNGs the training stages wrote
(``reports/<p>/figures/train_*.png``), the policy rollouts of the main variant (base.yaml's, full)
(``results/<p>/eval/full/<split>/rollouts.npz``) or, where those are missing, the ground-truth
test clips (``results/<p>/preprocessed``), labelled as such. Writes ``reports/<p>/report.md``
(tables as Markdown, the same numbers as ``paper_tables/<p>/``; relative links),
``reports/<p>/figures/eval/{per_object,metrics_vs_paper}.png`` and
``reports/<p>/videos/<split>.gif`` (a few clips, a few seconds, under ``report.video_max_bytes``),
and a clip-by-clip section: each rollout's scores (``per_clip.json``) beside the still of its
rendered video, with links to the MP4/GIF and the exports (``reports/<p>/renders/<split>/``,
written by the render_rollouts stage).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.config.loader import REPO_ROOT  # noqa: E402
from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.registry import ABLATIONS, MAIN_VARIANT, TEST_SPLITS  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402
from fullbody_grasp.files import read_json, read_npz  # noqa: E402

NAME = "make_report"
SPLITS = TEST_SPLITS              # a GIF per test split
VIDEO_VARIANT = MAIN_VARIANT      # rollouts of the method itself (base.yaml's variant)


def parse(argv=None):
    return parse_stage_args(NAME, argv)


def reports_root(cfg) -> Path:
    return REPO_ROOT / "reports" / cfg.profile


def _object_points(root: Path, name: str, n: int):
    from fullbody_grasp.eval.hold import _visual_vertices
    from fullbody_grasp.report.video import sample_points

    return sample_points(_visual_vertices(root / "objects" / name), n)


def rollout_clips(cfg, root: Path, npz: Path, table_extents) -> list:
    """RenderClips of the first ``report.video_clips`` rollouts in ``npz``."""
    import numpy as np

    from fullbody_grasp.eval.rollout import table_footprint
    from fullbody_grasp.report.video import RenderClip

    d = read_npz(npz, "an evaluate rollouts.npz")
    out = []
    for i in range(min(cfg.report.video_clips, len(d["clip"]))):
        t = int(d["n_frames"][i])
        k = d["target_frames"][i] >= 0
        ok = "success" if bool(d["success"][i]) else "no success"
        if "clip_frames" in d and t < int(d["clip_frames"][i]):
            ok += f", terminated at {t / cfg.sim.policy_hz:.1f} s"
        out.append(RenderClip(f"{d['clip'][i]} ({ok})", d["joints"][i, :t], _object_points(root, str(d["object"][i]),
                              cfg.report.video_object_points), d["object_pos"][i, :t], d["object_quat"][i, :t],
                              table_footprint(d["table_pos"][i, 0], d["table_quat"][i, 0], table_extents),
                              d["targets"][i][k], d["target_frames"][i][k]))
    return out


def ground_truth_clips(cfg, root: Path, split: str, table: dict) -> list:
    """RenderClips of the split's first test clips as captured (no policy involved)."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from fullbody_grasp.data.preprocess_io import load_clips
    from fullbody_grasp.eval.ground_truth import at_policy_rate
    from fullbody_grasp.eval.rollout import table_footprint
    from fullbody_grasp.report.video import RenderClip

    out = []
    for c in load_clips(root / "preprocessed", split, cfg.report.video_clips or None):
        c = at_policy_rate(c, cfg.sim.policy_hz)
        R_t = Rotation.from_rotvec(c.table_global_orient[0])
        top = c.table_transl[0] + R_t.apply(np.asarray(table["top_center_local"], float))
        out.append(RenderClip(c.name, np.asarray(c.joints), _object_points(root, c.object_name, cfg.report.video_object_points),
                              np.asarray(c.object_transl), Rotation.from_rotvec(c.object_global_orient).as_quat(),
                              table_footprint(top, R_t.as_quat(), table["extents"]),
                              np.asarray(c.wrist_target_pos), np.asarray(c.target_frames)))
    return out


def training_figures(rep: Path, budgets: list, cap: str) -> list:
    """The training stages' curve figures, each captioned with that stage's budget (its summary.json)."""
    from fullbody_grasp.report.budget import stage_line
    from fullbody_grasp.report.document import Figure

    def stem(b):
        return (f"train_{b.stage.split()[0]}_prior" if b.kind == "prior"
                else f"train_hoi_stage{b.stage[-1]}_{b.variant}")
    by_stem = {stem(b): b for b in budgets}
    figs = []
    for p in sorted((rep / "figures").glob("train_*.png")):
        b = by_stem.get(p.stem)
        budget = (f"; budget: {stage_line(b)}; every logged value: `tensorboard --logdir "
                  f"{b.summary.parent.relative_to(REPO_ROOT) if b.summary.is_relative_to(REPO_ROOT) else b.summary.parent}`"
                  if b else "; budget: no summary.json found for this stage")
        figs.append(Figure(p, f"Training curves: {p.stem[len('train_'):]} ({cap}){budget}"))
    return figs


def render_videos(rep: Path, split: str, cfg) -> list:
    """Figures of the render_rollouts stage's GIFs of ``split`` (shaded SMPL-X meshes, rollout beside its
    ground truth, contacts red), one per clip, each linking its MP4; [] when the split has no renders."""
    from fullbody_grasp.report.document import Figure

    idx = rep / "renders" / split / "index.json"
    if not idx.is_file():
        return []
    index = read_json(idx)
    figs = []
    for c in index["clips"]:
        mp4, gif = (rep / "renders" / split / f for f in c["files"][:2])
        rows = " beside ".join(c.get("rows", ["policy rollout"]))
        ok = {True: "success", False: "no success"}.get(c.get("success"), "success not scored")
        secs = c["frames"] / float(c["fps"])
        figs.append(Figure(gif, f"{split}, `{c['clip']}` ({c['object']}; {ok}): {rows}; variant {index['variant']}, "
                                f"profile {index['profile']}, data {index['data_source']}. Shaded SMPL-X body with "
                                f"fingers, object (green, translucent), table; red: contact with the object. GIF "
                                f"every {cfg.render.gif_stride}th policy step; the [MP4]({mp4.name}) has every step "
                                f"({c['frames']} frames, {secs:.1f} s) and a hand close-up.", link=mp4))
    return figs


def make_videos(cfg, root: Path, out_dir: Path, rep: Path, source: str, log) -> list:
    """The report's videos: per test split the mesh renders (render_videos) or, for a split without
    renders, the stick-figure GIF drawn here into ``out_dir``."""
    from fullbody_grasp.eval import results
    from fullbody_grasp.report.document import Figure
    from fullbody_grasp.report.video import write_gif

    table = read_json(root / "objects" / "table.json")
    figs = []
    for split in SPLITS:
        rendered = render_videos(rep, split, cfg)
        if rendered:
            figs += rendered
            log.info("%s: %d mesh renders (reports/<p>/renders/%s)", split, len(rendered), split)
            continue
        npz = results.ours_path(root / "eval", VIDEO_VARIANT, split).parent / "rollouts.npz"
        if npz.is_file():
            clips, what = rollout_clips(cfg, root, npz, table["extents"]), f"policy rollouts (variant {VIDEO_VARIANT})"
        else:
            clips, what = ground_truth_clips(cfg, root, split, table), "GROUND-TRUTH test clips (no policy rollout yet)"
        if not clips:
            log.warning("%s: no clips to draw", split)
            continue
        title = f"{split}: {what}; profile {cfg.profile}, data {source}"
        path = write_gif(clips, out_dir / f"{split}.gif", title, cfg.report.video_frame_stride, cfg.report.video_fps,
                         cfg.report.video_dpi)
        size = path.stat().st_size
        if size > cfg.report.video_max_bytes:
            raise ValueError(f"{path}: {size} bytes > report.video_max_bytes = {cfg.report.video_max_bytes}; lower "
                             "report.video_dpi / report.video_clips or raise report.video_frame_stride")
        figs.append(Figure(rep / "videos" / path.name,
                           f"{title} (stick figures: the render_rollouts stage has not rendered this split). "
                           f"Skeleton: SMPL-X joints; green: object; brown: table top; red dashes: wrist "
                           f"target trajectory (x: current target); blue: right wrist."))
        log.info("%s: %d clips, %d bytes (%s)", path.name, len(clips), size, what)
    return figs


def prior_skill_section(rep: Path) -> str:
    """## Prior skill: the evaluate_priors metrics (issue 13) and their figure."""
    from fullbody_grasp.report.markdown import md_prior_skill

    mp = rep / "priors" / "metrics.json"
    m = read_json(mp) if mp.is_file() else None
    out = ["## Prior skill", "", "What the frozen priors can do before any hand-object training "
           "(`reports/<p>/priors/metrics.json`, stage evaluate_priors).", "", md_prior_skill(m)]
    fig = rep / "priors" / "skill.png"
    if m and fig.is_file():
        cap = f"Prior skill (profile {m['profile']}, data {m['data_source']})"
        out += [f"![{cap}](priors/skill.png)", "", f"*{cap}*", ""]
    return "\n".join(out)


def add_clip_gallery(text: str, rep: Path, root: Path) -> str:
    """The report with its clip-by-clip section (render_rollouts' stills beside each rollout's scores)."""
    from fullbody_grasp.report.gallery import gallery_section

    section = gallery_section(rep, root / "eval", SPLITS, REPO_ROOT, VIDEO_VARIANT)
    return text.rstrip() + "\n\n" + section if section else text


def main(argv=None) -> None:
    import torch

    from fullbody_grasp.data.preprocess_io import read_index
    from fullbody_grasp.report import tables
    from fullbody_grasp.report.document import Figure, render_report
    from fullbody_grasp.report.figures import write_eval_figures

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    rep = reports_root(cfg)
    ms = tables.load_metrics_set(root / "eval", cfg.profile, cfg.eval.baselines, ABLATIONS, TEST_SPLITS)
    paper = tables.load_paper_reported(REPO_ROOT / cfg.eval.paper_reported)
    source = read_index(root / "preprocessed").get("data_source", "unknown")
    cap = f"profile {cfg.profile}, data {source}"
    with atomic_dir(rep / "figures" / "eval") as tmp:
        pngs = write_eval_figures(ms, paper, tmp)
    budget = ms.budget_text([VIDEO_VARIANT]).strip()
    evaluation = [Figure(rep / "figures" / "eval" / p.name, c) for p, c in zip(pngs, (
        f"Success and TTR per object, GOAL test set, variant {VIDEO_VARIANT} ({cap}); grey: the paper (GRAB); "
        f"hatched: missing (not computed, or the object has no clip in our split). {budget}",
        f"Tab. 1 metrics per row ({cap}); grey: the paper (GRAB); hatched: missing (not computed or not "
        f"provided), 0: a measured zero. {budget}"))]
    training = training_figures(rep, ms.budgets, cap)
    with atomic_dir(rep / "videos") as tmp:
        videos = make_videos(cfg, root, tmp, rep, source, log)
        write_json(tmp / "provenance.json", provenance(cfg, NAME, source,
                                                       videos=[str(v.path.relative_to(rep)) for v in videos]))
    notes = []
    if source == "synthetic":
        notes.append("Data: the synthetic GRAB-format stand-in (procedural motions and objects), not GRAB: the "
                     "numbers test the pipeline, they are not comparable with the paper's.")
    missing = [f"{v}/{s}" for (v, s), d in ms.ours.items() if d is None]
    if missing:
        notes.append(f"Policy metrics missing for {', '.join(missing)} (the evaluate stage has not run for them): "
                     "their rows read 'not measured'.")
    for (name, split), d in ms.baselines.items():
        if d is not None and not d.get("provided"):
            notes.append(f"Baseline {name} ({split}) not provided: {d.get('reason')}.")
    notes.append("Hand pose references are refined by a contact/penetration optimisation instead of ContactOpt "
                 "(a learned model not available offline; SPEC decision 5).")
    text = render_report(ms, paper, rep, source, training, evaluation, videos, notes)
    text = text.rstrip() + "\n\n" + prior_skill_section(rep).rstrip() + "\n"
    text = add_clip_gallery(text, rep, root)
    rep.mkdir(parents=True, exist_ok=True)
    tmp = rep / ".report.md.tmp"
    tmp.write_text(text)
    tmp.replace(rep / "report.md")
    log.info("wrote %s (%d training figures, %d videos)", (rep / "report.md").relative_to(REPO_ROOT),
             len(training), len(videos))


if __name__ == "__main__":
    run_stage(main, NAME)
