#!/usr/bin/env python
"""Stage render_rollouts: shaded videos and exports of the evaluation rollouts of one test split.

Reads ``results/<p>/eval/full/<split>/rollouts.npz`` (the evaluate stage's states and scored
SMPL-X parameters of variant full), the split's ground-truth test clips
(``results/<p>/preprocessed``), the SMPL-X model, the object meshes and the table. For every
rollout (``render.clips``, 0 = all) writes

- ``reports/<p>/renders/<split>/<clip>.mp4``: one frame per policy step (30 Hz); top row the
  policy rollout, bottom row the ground-truth clip; each row a fixed view framing hand and object
  and a close-up following the right hand; right-hand vertices within ``eval.contact_m`` of the
  object in red (headless: pyvista/VTK with EGL on Mesa's CPU renderer);
- ``<clip>.gif`` (small, for the Markdown report), ``<clip>.png`` (the still: most contact);
- ``reports/<p>/renders/<split>/index.json``: per clip the files, frame counts, data source;
- ``results/<p>/exports/full/<split>/<clip>.npz`` (SMPL-X parameters, docs/data_format.md) and
  ``<clip>.rrd`` (rerun recording with meshes and contact forces; open with ``rerun FILE``).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from fullbody_grasp.config.loader import REPO_ROOT  # noqa: E402
from fullbody_grasp.log import get_logger  # noqa: E402
from fullbody_grasp.pipeline.stage import atomic_dir, parse_stage_args, provenance, results_dir, run_stage, write_json  # noqa: E402

NAME = "render_rollouts"
VARIANT = "full"


def parse(argv=None):
    return parse_stage_args(NAME, argv, splits=True)


def main(argv=None) -> None:
    import time

    import torch

    from fullbody_grasp.data.preprocess_io import read_index
    from fullbody_grasp.eval import results
    from fullbody_grasp.report.export import rollout_motions, safe_name
    from fullbody_grasp.report.show import Assets, ground_truth_motions, render_motion

    torch.set_num_threads(1)
    log = get_logger(NAME)
    args, cfg = parse(argv)
    root = results_dir(cfg)
    npz = results.ours_path(root / "eval", VARIANT, args.split).parent / "rollouts.npz"
    if not npz.is_file():
        raise FileNotFoundError(f"{npz}: no rollouts of variant {VARIANT}; run the evaluate stage first "
                                f"(snakemake {npz.relative_to(REPO_ROOT)})")
    source = read_index(root / "preprocessed").get("data_source", "unknown")
    motions = rollout_motions(npz, cfg.sim.policy_hz)
    if cfg.render.clips:
        motions = motions[:cfg.render.clips]
    assets = Assets(cfg, root)
    gt = ground_truth_motions(cfg, root, args.split, assets.table)
    out = REPO_ROOT / "reports" / cfg.profile / "renders" / args.split
    exp = root / "exports" / VARIANT / args.split
    index = []
    with atomic_dir(out) as tmp, atomic_dir(exp) as tmp_exp:
        for m in motions:
            t0 = time.perf_counter()
            rows = [m] + ([gt[m.name]] if m.name in gt else [])
            e = render_motion(assets, rows, tmp / safe_name(m.name), source, tmp_exp)
            e["exports"] = [str((exp / Path(p).name).relative_to(REPO_ROOT)) for p in e["exports"]]
            index.append(e)
            log.info("%s: %d frames (%s), %.1f s", m.name, e["frames"], " + ".join(e["rows"]), time.perf_counter() - t0)
        size = sum(f.stat().st_size for f in tmp.iterdir())
        if size > cfg.render.max_bytes:
            raise ValueError(f"{out}: renders take {size} bytes > render.max_bytes = {cfg.render.max_bytes}; raise "
                             "render.mp4_crf / render.gif_stride or lower render.view_width/view_height/clips")
        write_json(tmp / "index.json", {"split": args.split, "variant": VARIANT, "profile": cfg.profile,
                                        "data_source": source, "clips": index, "bytes": size})
        write_json(tmp_exp / "provenance.json", provenance(cfg, NAME, source, split=args.split, rollouts=str(npz)))
    log.info("wrote %d clips to %s (%d bytes) and %s", len(index), out.relative_to(REPO_ROOT), size,
             exp.relative_to(REPO_ROOT))


if __name__ == "__main__":
    run_stage(main, NAME)
