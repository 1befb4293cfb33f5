"""The one console entry point: ``fbg``.

    fbg stages                 list the registry's stages (and their concrete rules for a profile)
    fbg run STAGE [args...]    run one stage command (same as python stages/STAGE.py ...)
    fbg config [--profile P] [--variant V] [--set k=v]   print the resolved config (validates it)
    fbg dvc-gen [--profile P]  regenerate dvc.yaml (or pipelines/P/dvc.yaml) from the registry
    fbg align [--profile P]    after snakemake or dvc repro (--pulled: after dvc pull): make both see the same outputs
    fbg push [--profile P]     align, then dvc push the profile's finished outputs to the DVC remote
    fbg pull [--profile P] [--models]   dvc pull what the committed dvc.lock names, then align
    fbg show CLIP [--out DIR]  render (MP4/GIF/PNG) and export (SMPL-X .npz, rerun .rrd) one clip
    fbg metrics [--profile P] [--stage S]   the metrics files DVC tracks, grouped per stage (fits 120 columns)
    fbg trace TABLE ROW COLUMN where a cell of Tab. 1 / Tab. 3 comes from (e.g. fbg trace tab_ablation full success)
"""
from __future__ import annotations

import argparse
import runpy
import sys

import yaml


DVC_PROFILE = "smoke"   # = pipeline.registry.DVC_PROFILE (tests/test_cli_robust.py checks); not imported here, so
#                         that --help and commands that need no registry work while a variant's YAML is broken


def main(argv=None) -> int:
    from .config import ConfigError   # lazy: configs load only when a command runs (--help works with a broken YAML)

    try:
        return _main(argv)
    except ConfigError as e:    # one message naming the file (and line), no traceback
        print(f"config error: {e}", file=sys.stderr)
        return 2


def _main(argv=None) -> int:
    # lazy: the config and the registry load only for commands that need them (--help, issue 27)
    from .config import ConfigError, available, load_config, to_dict
    from .config.loader import REPO_ROOT, find_root, no_checkout_message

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
    g.add_argument("--profile", default=DVC_PROFILE,
                   help=f"default {DVC_PROFILE} (./dvc.yaml); another profile: pipelines/<profile>/dvc.yaml")
    a = sub.add_parser("align", help="align Snakemake's and DVC's view (after snakemake, dvc repro or dvc pull)")
    a.add_argument("--profile", default="smoke")
    a.add_argument("--pulled", action="store_true",
                   help="after a plain `dvc pull`: no dvc commit; stages dvc status reports stay stale for Snakemake")
    pu = sub.add_parser("push", help="align, then dvc push the profile's finished outputs (README: Sharing results)")
    pu.add_argument("--profile", default="smoke")
    pu.add_argument("--remote", default=None, help="a DVC remote name (`dvc remote list`); default: the default remote")
    pl = sub.add_parser("pull", help="dvc pull the profile's outputs named in its committed dvc.lock, then align")
    pl.add_argument("--profile", default="smoke")
    pl.add_argument("--remote", default=None, help="a DVC remote name (`dvc remote list`); default: the default remote")
    pl.add_argument("--models", action="store_true",
                    help="only the trained priors and policies and what they were trained from, not the evaluation")
    w = sub.add_parser("show", formatter_class=argparse.RawDescriptionHelpFormatter,
                       help="render and export one rollout or test clip (MP4, GIF, PNG, SMPL-X .npz, rerun .rrd)",
                       description="Render one clip headless (policy rollout of --variant above its ground truth, or "
                                   "the ground truth alone) and export it: <out>/<clip>.mp4/.gif/.png, .npz (SMPL-X "
                                   "parameters, docs/data_format.md) and .rrd (rerun recording).",
                       epilog="examples:\n  fbg show --list\n  fbg show 's1/apple_lift_1@131' --out /tmp/show --open\n"
                              "  fbg show 's1/apple_lift_1@131' --ground-truth")
    w.add_argument("clip", nargs="?", help="clip name as in per_clip.json / `fbg show --list` (e.g. s1/apple_lift_1@131)")
    w.add_argument("--list", action="store_true", help="list the test clips and whether a rollout exists, then exit")
    w.add_argument("--profile", default="smoke", help=f"one of {available('profiles')}")
    w.add_argument("--variant", default="full", help=f"whose rollouts (one of {available('ablations')})")
    w.add_argument("--split", default=None, choices=["goal_test", "s10_test"], help="where to look (default: both)")
    w.add_argument("--ground-truth", action="store_true", help="the ground-truth clip alone, even if a rollout exists")
    w.add_argument("--out", default=None, help="output folder (default results/<profile>/show)")
    w.add_argument("--open", action="store_true", help="open the .rrd in the rerun viewer (needs a display)")
    w.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="config override, e.g. render.view_width=640")
    mt = sub.add_parser("metrics", help="the metrics files (what `dvc metrics show` reads), grouped per stage")
    mt.add_argument("--profile", default="smoke", help=f"one of {available('profiles')}")
    mt.add_argument("--stage", default=None, help="only rules whose name contains this (e.g. evaluate__full)")
    mt.add_argument("--width", type=int, default=120, help="line width (default 120)")
    t = sub.add_parser("trace", formatter_class=argparse.RawDescriptionHelpFormatter,
                       help="where one cell of Tab. 1 or Tab. 3 comes from: metrics key, rule, stage and function, config keys",
                       description="Print, in four lines, the metrics JSON key, the rule, the stage and function and the "
                                   "config keys that made one table cell (read from the metrics file's computed_by).",
                       epilog="examples:\n  fbg trace tab_ablation full success\n  fbg trace tab_ablation none decoupling\n"
                              "  fbg trace tab_evaluation manipulation_s10/imos gd\n  fbg trace tab_evaluation --list")
    t.add_argument("table", choices=["tab_evaluation", "tab_ablation"])
    t.add_argument("row", nargs="?", help="Tab. 1: a paper_reported.yaml key (approaching/ours, ...); Tab. 3: a variant")
    t.add_argument("column", nargs="?", help="a metric (success, gd, fs, iv, id, ttr, cr) or a Tab. 3 switch column")
    t.add_argument("--list", action="store_true", help="list the table's rows and columns, then exit")
    t.add_argument("--profile", default="smoke", help=f"one of {available('profiles')}")
    args = p.parse_args(argv)
    if find_root() is None:
        print(f"fbg {args.cmd}: {no_checkout_message()}", file=sys.stderr)
        return 2
    if args.cmd in ("push", "pull"):          # before the registry import and the minutes of hashing
        # lazy: push/pull check the remote before the registry is imported (fails in under a second)
        from .pipeline.remote import NoRemote, check_remote, workflow_root

        try:
            check_remote(args.remote, workflow_root())
        except NoRemote as e:
            print(f"fbg {args.cmd}: {e}", file=sys.stderr)
            return 1
    if args.cmd in ("stages", "dvc-gen", "align", "push", "pull", "metrics"):
        # lazy: the registry reads every ablation YAML; commands above work without it
        from .pipeline import dvcgen
        from .pipeline.registry import STAGES, concrete_stages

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
        path = dvcgen.pipeline_file(args.profile)
        if args.check:
            stale = not path.exists() or path.read_text() != dvcgen.dvc_text(args.profile)
            print(f"{path} is stale: run `fbg dvc-gen --profile {args.profile}`" if stale else f"{path} is current")
            return 1 if stale else 0
        print(f"wrote {dvcgen.write_dvc_yaml(path, args.profile)}")
        return 0
    if args.cmd == "show":
        return _show(args)
    if args.cmd == "metrics":
        from .report.metrics_view import metrics_report   # lazy: only `fbg metrics` needs it

        stages = [cs for cs in concrete_stages(args.profile) if cs.metrics and (not args.stage or args.stage in cs.rule)]
        if not stages:
            print(f"fbg metrics: no stage with metrics matches '{args.stage}' (`fbg stages` lists them)", file=sys.stderr)
            return 2
        print("\n".join(metrics_report(stages, dvcgen.workflow_root(), None, args.width)))
        return 0
    if args.cmd == "trace":
        return _trace(args)
    if args.cmd in ("align", "push", "pull"):
        import subprocess

        try:
            if args.cmd == "align" and args.pulled:
                done, _ = dvcgen.align_pulled(args.profile, dvcgen.workflow_root())
            elif args.cmd == "align":
                done = dvcgen.align(args.profile)
            elif args.cmd == "push":
                done = dvcgen.push(args.profile, args.remote)
            else:
                done = dvcgen.pull(args.profile, args.remote, models_only=args.models)
        except subprocess.CalledProcessError as e:
            print(f"fbg {args.cmd}: `{' '.join(map(str, e.cmd[:4]))} ...` failed (exit {e.returncode}); see its "
                  "output above. A missing remote: `dvc remote add -d NAME URL` (README: Sharing results)",
                  file=sys.stderr)
            return 1
        except (FileNotFoundError, dvcgen.NoRemote) as e:
            print(f"fbg {args.cmd}: {e}", file=sys.stderr)
            return 1
        print(f"fbg {args.cmd}: {len(done)} stages of profile '{args.profile}'")
        return 0
    return 2


def _show(args) -> int:
    from pathlib import Path

    from .config import ConfigError, load_config   # lazy: configs load only when a command runs
    from .config.loader import REPO_ROOT

    try:
        cfg = load_config(args.profile, args.variant, args.overrides)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        return 2
    import torch

    from .pipeline.stage import results_dir   # lazy: with the rest of `fbg show` (--help needs none of it)
    from .report import show   # lazy: pulls scipy, trimesh and the renderer; fbg --help and fbg stages stay fast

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


def _trace(args) -> int:
    # lazy: the registry reads every ablation YAML (--help works while one is broken)
    from .config.loader import CONFIG_DIR, REPO_ROOT
    from .pipeline.registry import ABLATIONS
    from .report import trace

    if args.list or not (args.row and args.column):
        print(f"rows:    {', '.join(trace.rows(args.table, ABLATIONS))}")
        print(f"columns: {', '.join(trace.columns(args.table, ABLATIONS))}")
        return 0 if args.list else 2
    try:
        lines = trace.trace(args.table, args.row, args.column, REPO_ROOT / "results" / args.profile / "eval", ABLATIONS,
                            REPO_ROOT, CONFIG_DIR)
    except trace.TraceError as e:
        print(f"fbg trace: {e}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
