"""The one console entry point: ``fbg``.

    fbg stages                 list the registry's stages (and their concrete rules for a profile)
    fbg run STAGE [args...]    run one stage command (same as python stages/STAGE.py ...)
    fbg config [--profile P] [--variant V] [--set k=v]   print the resolved config (validates it)
    fbg dvc-gen                regenerate dvc.yaml from the registry
    fbg align                  after snakemake or dvc repro ran: make both see the same outputs
    fbg show CLIP [--out DIR]  render (MP4/GIF/PNG) and export (SMPL-X .npz, rerun .rrd) one clip
"""
from __future__ import annotations

import argparse
import runpy
import sys

import yaml


def main(argv=None) -> int:
    from .config import ConfigError, available, load_config, to_dict
    from .config.loader import REPO_ROOT
    from .pipeline import dvcgen
    from .pipeline.registry import STAGES, concrete_stages

    p = argparse.ArgumentParser(prog="fbg", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("stages", help="list stages")
    s.add_argument("--profile", default="smoke")
    r = sub.add_parser("run", help="run one stage command")
    r.add_argument("stage")
    r.add_argument("args", nargs=argparse.REMAINDER)
    c = sub.add_parser("config", help="print the resolved config")
    c.add_argument("--profile", default="smoke", help=f"one of {available('profiles')}")
    c.add_argument("--variant", default="full", help=f"one of {available('ablations')}")
    c.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    g = sub.add_parser("dvc-gen", help="regenerate dvc.yaml from the registry")
    g.add_argument("--check", action="store_true", help="exit 1 if dvc.yaml is stale, write nothing")
    a = sub.add_parser("align", help="align Snakemake's and DVC's view (after either tool ran)")
    a.add_argument("--profile", default="smoke")
    w = sub.add_parser("show", formatter_class=argparse.RawDescriptionHelpFormatter,
                       help="render and export one rollout or test clip (MP4, GIF, PNG, SMPL-X .npz, rerun .rrd)",
                       description="Render one clip headless (policy rollout of --variant above its ground truth, or "
                                   "the ground truth alone) and export it: <out>/<clip>.mp4/.gif/.png, .npz (SMPL-X "
                                   "parameters, docs/data_format.md) and .rrd (rerun recording).",
                       epilog="examples:\n  fbg show --list\n  fbg show 's1/apple_lift_1@133' --out /tmp/show --open\n"
                              "  fbg show 's1/apple_lift_1@133' --ground-truth")
    w.add_argument("clip", nargs="?", help="clip name as in per_clip.json / `fbg show --list` (e.g. s1/apple_lift_1@133)")
    w.add_argument("--list", action="store_true", help="list the test clips and whether a rollout exists, then exit")
    w.add_argument("--profile", default="smoke", help=f"one of {available('profiles')}")
    w.add_argument("--variant", default="full", help=f"whose rollouts (one of {available('ablations')})")
    w.add_argument("--split", default=None, choices=["goal_test", "s10_test"], help="where to look (default: both)")
    w.add_argument("--ground-truth", action="store_true", help="the ground-truth clip alone, even if a rollout exists")
    w.add_argument("--out", default=None, help="output folder (default results/<profile>/show)")
    w.add_argument("--open", action="store_true", help="open the .rrd in the rerun viewer (needs a display)")
    w.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="config override, e.g. render.view_width=640")
    args = p.parse_args(argv)

    if args.cmd == "stages":
        for st in STAGES:
            print(f"{st.name:28s} {st.doc}")
        print(f"\nconcrete rules for profile '{args.profile}':")
        for cs in concrete_stages(args.profile):
            print(f"  {cs.rule:40s} gpu={cs.resources.gpu} mem_mb={cs.resources.mem_mb} runtime={cs.resources.runtime_min}min")
        return 0
    if args.cmd == "run":
        script = REPO_ROOT / "stages" / f"{args.stage}.py"
        if not script.exists():
            print(f"unknown stage '{args.stage}'; `fbg stages` lists them", file=sys.stderr)
            return 2
        sys.argv = [str(script)] + args.args
        runpy.run_path(str(script), run_name="__main__")
        return 0
    if args.cmd == "config":
        try:
            cfg = load_config(args.profile, args.variant, args.overrides)
        except ConfigError as e:
            print(f"config error: {e}", file=sys.stderr)
            return 2
        print(yaml.safe_dump(to_dict(cfg), sort_keys=False))
        return 0
    if args.cmd == "dvc-gen":
        path = REPO_ROOT / "dvc.yaml"
        if args.check:
            stale = not path.exists() or path.read_text() != dvcgen.dvc_text()
            print("dvc.yaml is stale: run `fbg dvc-gen`" if stale else "dvc.yaml is current")
            return 1 if stale else 0
        print(f"wrote {dvcgen.write_dvc_yaml(path)}")
        return 0
    if args.cmd == "show":
        return _show(args)
    if args.cmd == "align":
        dvcgen.align(args.profile)
        return 0
    return 2


def _show(args) -> int:
    from pathlib import Path

    from .config import ConfigError, load_config
    from .config.loader import REPO_ROOT
    from .pipeline.stage import results_dir

    try:
        cfg = load_config(args.profile, args.variant, args.overrides)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        return 2
    import torch

    from .report import show

    torch.set_num_threads(1)
    root = results_dir(cfg)
    if not (root / "preprocessed").is_dir():
        print(f"{root / 'preprocessed'}: no test clips yet; run `snakemake results/{cfg.profile}/preprocessed` "
              f"(or `make run`) first", file=sys.stderr)
        return 2
    if args.list:
        print("\n".join(show.list_clips(cfg, root, args.variant)))
        return 0
    if not args.clip:
        print("fbg show: name a clip (see `fbg show --list`)", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else REPO_ROOT / "results" / cfg.profile / "show"
    try:
        entry = show.show(cfg, root, args.clip, out, args.variant, args.split, args.ground_truth, args.open)
    except (KeyError, FileNotFoundError) as e:
        print(f"fbg show: {e.args[0] if e.args else e}", file=sys.stderr)
        return 2
    print(f"{args.clip} ({entry['split']}; {' + '.join(entry['rows'])}; {entry['frames']} frames at {entry['fps']} fps):")
    for pth in entry["paths"]:
        print(f"  {pth}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
