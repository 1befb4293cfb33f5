"""One training run that grows across short GPU periods (issue 22): ``python -m fullbody_grasp.pipeline.campaign``.

The store (``models/gpu/`` by default, committed) holds one compact checkpoint per stage
(``rl.compact``: ``hand/``, ``body/``, ``fullbody/``, ``hoi_<variant>_stage1/``, ...) and the ledger
``ledger.json`` (one row per GPU call). Commands:

``train --stage S --budget-s N --out DIR``  (on the GPU machine, or any machine)
    imports the stage's compact checkpoint from the store into the stage's work folder (resume
    state; frozen priors for the HOI stages), runs the training stage with ``--budget-s`` (env build
    included), evaluates the stage's skill (``eval.priors`` at the profile's scale: body prior:
    targets reached within 10/20 cm at the end of each ``prior_eval.target_hold_s`` hold, fall rate;
    hand prior: closure rate, >= 3 finger contacts, on held-out objects, discriminator gap), exports
    the new compact checkpoint to ``DIR/ckpt/<stage>/`` and the call's ledger row to ``DIR/row.json``.
    With ``--store-in-place`` (a user's own GPU) it also writes both into the store.
``record --from DIR --card C --device-s X --cold-start-s Y``  (at home, after a call)
    moves ``DIR/ckpt/<stage>/`` into the store (overwriting), folds ``DIR/warpcache.tar.xz`` (the kernels
    the call compiled) into the store's ``warpcache_gpu.tar.xz`` (merged over calls), appends the row with the lease's
    numbers (device seconds, cold-start seconds: how they were measured goes in ``--cold-start-how``)
    and renders the report.
``next``
    which stage the next GPU call trains (issue 22 §4's order and targets, a plateau rule declared
    before any row) and the commands for it.
``report``
    renders ``reports/gpu/campaign/report.md`` (table + ``ledger.png`` curves) from the ledger.

Every row names the data it came from (``results/<p>/DATA_NOTE.txt``) and the config keys that
changed since the checkpoint was trained (``config_changes``).

A stage's rows form *runs*: a checkpoint resumes only on the data it was trained on (``data_id``: the
carried pack's profile and the md5 of ``preprocessed/train.npz``, the references and training clips).
``train`` stops when the call's data is not the store's; ``train --new-run`` starts the stage from scratch
on the new data as run N+1 (cumulative counters from zero; the ledger keeps run N's rows, ``next`` and the
plateau rule read the latest run; docs/decisions.md "A new campaign run when the data changes").
"""
from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Optional

from ..config.loader import REPO_ROOT
from .data_pack import MANIFEST, NOTE
from .data_pack import check as check_pack

STORE = REPO_ROOT / "models" / "gpu"
REPORT = REPO_ROOT / "reports" / "gpu" / "campaign"   # reports/gpu/report.md is make_report's
REPORT_DIR_HELP = "where the ledger is rendered (default: reports/gpu/campaign for models/gpu, else <store>/report)"


def report_dir_for(store: Path, report_dir: Optional[str] = None) -> Path:
    """Where a store's ledger is rendered: ``--report-dir`` if given; the committed campaign report
    (``reports/gpu/campaign``) for the committed store; ``<store>/report`` for any other store (a
    rehearsal or a user's own store must not overwrite the campaign's report)."""
    if report_dir is not None:
        return Path(report_dir)
    return REPORT if Path(store).resolve() == STORE.resolve() else Path(store) / "report"


PRIOR_STAGES = {"hand": "train_hand_prior", "body": "train_body_prior", "fullbody": "train_fullbody_prior"}
HOI_STAGES = {"hoi1": ("train_hoi_stage1", 1), "hoi2": ("train_hoi_stage2", 2)}
# the HOI stages' skill: the tested task (stage-2 env, object free) on the synthetic-goal test split that no
# training stage or filter saw (issue 22 §4; docs/decisions.md "Campaign skill")
HOI_SKILL_SPLIT = "goal_test"
GPU_CACHE = "warpcache_gpu.tar.xz"   # the kernel binaries GPU calls compiled, merged over the calls
MAX_CACHE_BYTES = 16 * 1024 * 1024   # one file a call can return, and what the store keeps of it
CURVE_KEYS = ("mean_reward", "style_reward", "encoder_reward", "disc_acc_demo", "disc_acc_policy",
              "mean_episode_length", "value")


def store_name(stage: str, variant: str = "full") -> str:
    return stage if stage in PRIOR_STAGES else f"hoi_{variant}_stage{HOI_STAGES[stage][1]}"


def stage_folders(cfg, stage: str) -> tuple[Path, Path]:
    """(work, final) folders of a training stage (``pipeline.training``)."""
    from .stage import results_dir  # lazy: ledger/report commands run without torch, rsl_rl, warp

    res = results_dir(cfg)
    if stage in PRIOR_STAGES:
        return res / "priors" / f".{stage}.work", res / "priors" / stage
    k = HOI_STAGES[stage][1]
    return res / "hoi" / cfg.variant.name / f".stage{k}.work", res / "hoi" / cfg.variant.name / f"stage{k}"


def data_note(res: Path) -> str:
    f = Path(res) / "DATA_NOTE.txt"
    if f.is_file():
        return f.read_text().strip()
    from .training import data_source  # lazy: ledger/report commands run without torch, rsl_rl, warp

    return f"data source: {data_source(Path(res) / 'preprocessed')} (no DATA_NOTE.txt in {res})"


def data_id(res: Path) -> dict:
    """What a stage in ``res`` trains on: the carried pack's profile (``DATA_MANIFEST.json``; None for data
    built in place) and the md5 (12 hex digits) of ``preprocessed/train.npz``, the training references."""
    res = Path(res)
    man = res / MANIFEST
    prof = json.loads(man.read_text()).get("profile") if man.is_file() else None
    f = res / "preprocessed" / "train.npz"
    return {"profile": prof, "train_md5": hashlib.md5(f.read_bytes()).hexdigest()[:12] if f.is_file() else None}


def stored_data_id(meta: dict) -> dict:
    """A compact checkpoint's ``data_id``; checkpoints written before the field have only their data note
    (``results/gpu data = results/<profile>'s ...``), which names the profile."""
    if meta.get("data_id"):
        return meta["data_id"]
    import re

    m = re.search(r"results/(\w+)'s", meta.get("data_note") or "")
    return {"profile": m.group(1) if m else None, "train_md5": None}


def same_data(a: dict, b: dict) -> bool:
    """Two ``data_id``s name the same training data: the same references (md5) where both are known (the data
    stages give the same bytes on any machine, so a user's own build of a profile resumes the lent machines'
    run), else (a checkpoint from before the md5 was recorded) the same profile."""
    if a.get("train_md5") and b.get("train_md5"):
        return a["train_md5"] == b["train_md5"]
    return a.get("profile") == b.get("profile")


def _data_str(d: dict) -> str:
    return (f"the {d.get('profile') or 'locally built'} profile's data"
            f" (train.npz md5 {d.get('train_md5') or 'not recorded'})")


def run_of(row: dict) -> int:
    """A ledger row's run (rows before runs existed: 1)."""
    return int(row.get("run", 1))


def card_name() -> str:
    try:
        import torch

        if torch.cuda.is_available():
            return torch.cuda.get_device_name(0)
    except Exception:   # noqa: BLE001 - the name is informative only
        pass
    import platform

    return f"cpu ({platform.processor() or platform.machine()})"


def _cubins(cache: Optional[Path]) -> set:
    if cache is None or not Path(cache).is_dir():
        return set()
    return {p.relative_to(cache).as_posix() for p in Path(cache).rglob("*") if p.suffix in (".cubin", ".ptx")}


def warp_cache_dir() -> Optional[Path]:
    try:
        import warp as wp

        wp.init()
        return Path(wp.config.kernel_cache_dir)
    except Exception:   # noqa: BLE001
        return None


def _skill(cfg, res: Path, stage: str, folder: Path, device: str, log) -> dict:
    """The stage's skill metrics on held-out targets / objects (the ledger's columns)."""
    from ..eval.priors import evaluate_body, evaluate_hand  # lazy: ledger/report commands run without torch, rsl_rl, warp

    if stage == "body":
        m, _ = evaluate_body(cfg, res, device, folder)
        return {"body_within_20cm": m["root_error"].get("within_20cm"),
                "body_within_10cm": m["root_error"].get("within_10cm"),
                "body_wrist_within_20cm": m["wrist_error"].get("within_20cm"),
                "body_root_error_median_m": m["root_error"].get("median_m"),
                "body_fall_rate": m["fall_rate"], "body_target_hold_s": m["target_hold_s"],
                "body_targets": m["root_error"].get("n")}
    if stage == "hand":
        m, _ = evaluate_hand(cfg, res, device, folder)
        g, s = m["grasp"], m["style"]
        return {"hand_closure_rate": g["closure_rate"], "hand_closure_rate_open_hand": g["closure_rate_open_hand"],
                "hand_closure_rate_reference_pose": g.get("closure_rate_reference_pose"),
                "hand_mean_finger_contacts": g["mean_finger_contacts"], "hand_disc_gap": s["disc_gap"],
                "hand_disc_reference": s["disc_reference_mean"], "hand_disc_rollout": s["disc_rollout_mean"],
                "hand_object": g.get("object"), "hand_heldout_split": m["heldout_split"], "hand_latents": g["latents"]}
    if stage in HOI_STAGES:
        from ..eval.policy_eval import hoi_skill  # lazy: ledger/report commands run without torch, rsl_rl, warp

        return hoi_skill(cfg, res, folder, HOI_SKILL_SPLIT, log)
    return {}   # the single full-body prior (an ablation): no skill metric of its own yet


def _kernel_counts(cache: Optional[Path], before: set) -> dict:
    after = _cubins(cache)
    return {"cache": str(cache) if cache else None, "cached_before": len(before),
            "compiled_this_call": len(after - before), "compiled": sorted(after - before)[:400]}


KERNEL_SUFFIXES = (".cubin", ".ptx", ".o", ".meta")


def pack_new_kernels(cache: Path, since: Path, dest: Path) -> dict:
    """Pack the kernel binaries (+ their metadata, not the sources) that ``cache`` gained after ``since``
    (a file whose mtime marks the call's start) into ``dest`` (tar.xz), for the next GPU period.
    Written to a temporary name and renamed, so an interrupted pack leaves no truncated archive."""
    import subprocess

    cache, dest = Path(cache), Path(dest)
    t0 = Path(since).stat().st_mtime
    files = sorted(p.relative_to(cache).as_posix() for p in cache.rglob("*")
                   if p.is_file() and p.suffix in KERNEL_SUFFIXES and p.stat().st_mtime > t0)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(dest.name + ".part")
    with open(tmp, "wb") as fh:
        tar = subprocess.Popen(["tar", "--null", "-T", "-", "-cf", "-"], cwd=cache, stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE)
        xz = subprocess.Popen(["xz", "-T0", "-6"], stdin=tar.stdout, stdout=fh)
        tar.stdout.close()
        tar.communicate(b"\0".join(f.encode() for f in files) + (b"\0" if files else b""))
        if xz.wait() != 0 or tar.returncode != 0:
            raise RuntimeError(f"packing {len(files)} kernel files of {cache} into {dest} failed (tar/xz exit "
                               f"{tar.returncode}/{xz.returncode})")
    tmp.replace(dest)
    return {"files": len(files), "bytes": dest.stat().st_size}


def _curve(rows: list) -> list:
    return [[r["it"]] + [r.get(k) for k in CURVE_KEYS] for r in rows]


def adopt_config(work: Path, resolved: dict) -> list:
    """Let the run in ``work`` resume under ``resolved``: the config keys that differ from the work folder's
    ``config.yaml`` (rewritten to ``resolved``). Without it, a warm follow-up call with another ``--set``
    would find a work folder of "another config", and the stage would delete it and start over from
    iteration 0 (``pipeline.training.prepare_work``); the store's import resumes across config changes
    the same way (``rl.compact.import_resume``)."""
    import yaml

    from ..rl.compact import config_changes  # lazy: ledger/report commands run without torch, rsl_rl, warp

    f = Path(work) / "config.yaml"
    old = yaml.safe_load(f.read_text()) if f.is_file() else None
    if old == resolved:
        return []
    f.write_text(yaml.safe_dump(resolved, sort_keys=False))
    return config_changes(old, resolved) if old is not None else ["(the work folder had no config.yaml)"]


def stage1_policy(store: Path, res: Path, variant: str) -> tuple[Path, dict]:
    """HOI stage 2 starts from stage 1's ``policy.pt`` (``pipeline.training.run_hoi_training``): the
    one in ``res/hoi/<variant>/stage1/`` when stage 1 ended on this machine, else rebuilt from the
    store's stage-1 compact checkpoint (a fresh machine, or stage 1 ended by the campaign's plateau
    rule before its last iteration, so no final folder exists anywhere). Returns its path and what it
    is ({"store_name", "iteration", "run"}), which stage 2's checkpoint and rows record."""
    import tempfile

    import torch

    from ..rl.compact import import_resume, read_meta  # lazy: ledger/report commands run without torch, rsl_rl, warp
    from .training import write_policy  # lazy: pulls the training stack only when called

    s1 = store_name("hoi1", variant)
    policy = Path(res) / "hoi" / variant / "stage1" / "policy.pt"
    meta = read_meta(Path(store) / s1) if (Path(store) / s1 / "meta.json").is_file() else None
    if not policy.is_file():
        if meta is None:
            raise FileNotFoundError(f"{policy} and {Path(store) / s1} missing: HOI stage 2 starts from stage 1; "
                                    f"train it first (campaign train --stage hoi1)")
        if meta["mode"] != "resume":
            raise ValueError(f"{Path(store) / s1}: a {meta['mode']} checkpoint has no critic; stage 2 starts from "
                             "stage 1's actor and critic (keep stage 1 in resume mode, do not freeze it)")
        policy.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            model, _ = import_resume(Path(store) / s1, Path(tmp) / "work")
            write_policy(model, policy)
    it = int(torch.load(policy, map_location="cpu", weights_only=False)["iter"])
    return policy, {"store_name": s1, "iteration": it, "run": int(meta.get("run", 1)) if meta else 1}


def check_stage2_init(stage2_meta: dict, init: dict, store: Path) -> None:
    """Stop when the store's stage-2 checkpoint was started from another stage-1 policy than the one
    this call would give it (stage 1 trained on after stage 2 began)."""
    was = stage2_meta.get("init")
    if was is not None and (int(was["iteration"]), int(was.get("run", 1))) != (init["iteration"], init["run"]):
        raise SystemExit(
            f"{store / stage2_meta.get('store_name', 'hoi stage 2')} (iteration {stage2_meta['iteration']}) started from "
            f"{was['store_name']} iteration {was['iteration']} (run {was.get('run', 1)}); the stage-1 policy now is "
            f"iteration {init['iteration']} (run {init['run']}). Resuming would continue from another policy: "
            f"remove {store / stage2_meta.get('store_name', '')} (git rm -r) to start stage 2 over from this one")


def train(args) -> dict:
    """The ``train`` command (see the module docstring); returns the ledger row."""
    import torch

    from ..config import load_config, to_dict  # lazy: ledger/report commands run without torch, rsl_rl, warp
    from ..log import get_logger  # lazy: ledger/report commands run without torch, rsl_rl, warp
    from ..rl.compact import export_compact, import_frozen, import_resume, read_meta  # lazy: ledger/report commands run without torch, rsl_rl, warp
    from ..rl.train import latest_checkpoint  # lazy: ledger/report commands run without torch, rsl_rl, warp
    from ..log import setup_logging  # lazy: ledger/report commands run without torch, rsl_rl, warp
    from .stage import results_dir, write_json  # lazy: ledger/report commands run without torch, rsl_rl, warp

    t_call0 = float(os.environ.get("FBG_CALL_T0", time.time()))
    setup_logging()
    log = get_logger("campaign")
    cfg = load_config(args.profile, args.variant, args.overrides)
    res = results_dir(cfg)
    if (res / NOTE).is_file():    # carried data (data_pack): stop unless the current tree builds exactly it
        man = check_pack(res)
        log.info("carried data in %s is current (packed at %s)", res, man["git_commit"][:12])
    store = Path(args.store)
    name = store_name(args.stage, cfg.variant.name)
    work, final = stage_folders(cfg, args.stage)
    resolved = to_dict(cfg)
    cache = warp_cache_dir()
    before = _cubins(cache)
    import warp as wp

    wp.config.load_module_max_workers = os.cpu_count() or 1   # any explicit module load: in parallel
    changed, imported, prev = [], None, {}
    init = None
    if args.stage == "hoi2":
        s1_policy, init = stage1_policy(store, res, cfg.variant.name)
        log.info("HOI stage 2 starts from %s (%s iteration %d, run %d)", s1_policy, init["store_name"],
                 init["iteration"], init["run"])
    cur_data, run = data_id(res), 1
    meta = read_meta(store / name) if (store / name / "meta.json").is_file() else None
    if meta is not None:
        run = int(meta.get("run", 1))
        old = stored_data_id(meta)
        if not same_data(old, cur_data):
            if not args.new_run:
                raise SystemExit(
                    f"{store / name} (run {run}, iteration {meta['iteration']}) was trained on {_data_str(old)}; this "
                    f"call's data in {res} is {_data_str(cur_data)}. Resuming would mix the two. Carry the data it "
                    f"was trained on, or start run {run + 1} of {name} on this data from scratch: add --new-run (the "
                    f"store's checkpoint is replaced when the row is recorded; the ledger keeps run {run}'s rows)")
            run += 1
            log.info("%s: run %d on %s (the store's run %d, iteration %d, trained on %s): training from scratch",
                     name, run, _data_str(cur_data), run - 1, meta["iteration"], _data_str(old))
            for d in (work, final):
                shutil.rmtree(d, ignore_errors=True)
            meta = None     # nothing to resume: the new run starts from scratch
        elif args.new_run:
            raise SystemExit(f"--new-run: {store / name} (run {run}) was trained on this data already "
                             f"({_data_str(cur_data)}); drop --new-run to resume it")
    if meta is not None:
        prev = meta.get("cumulative") or {}
        here = latest_checkpoint(work)
        here_it = -1 if here is None else int(torch.load(here, map_location="cpu", weights_only=False)["iter"])
        if meta["mode"] == "frozen":
            log.info("%s: finished (%s, iteration %d); nothing to train", name, meta["mode"], meta["iteration"])
            if not (final / "summary.json").is_file():
                import_frozen(store / name, final)
            return {}
        if here_it >= int(meta["iteration"]):
            log.info("%s holds iteration %d, the store %d: resuming from the local work folder", work, here_it,
                     meta["iteration"])
            changed = adopt_config(work, resolved)
            if changed:
                log.info("config keys changed since the work folder's run: %s (kept: the stage resumes, as from "
                         "the store)", changed)
        else:
            if init is not None:
                check_stage2_init(meta, init, store)
            _, changed = import_resume(store / name, work, resolved)
            if init is not None:   # the stage keeps an imported stage-2 folder only if it names its stage-1 policy
                from .training import file_id  # lazy: pulls the training stack only when called

                write_json(work / "init.json", {"init_checkpoint": str(s1_policy), "id": file_id(s1_policy)})
            imported = int(meta["iteration"])
            log.info("imported %s (iteration %d) into %s%s", store / name, imported, work,
                     f"; config keys changed since: {changed}" if changed else "")
    if args.stage in HOI_STAGES:
        for kind in ("hand", "body"):
            pdir = res / "priors" / kind
            if not (pdir / "env.json").is_file():
                if not (store / kind / "meta.json").is_file():
                    raise FileNotFoundError(f"{pdir} and {store / kind} missing: train the {kind} prior first "
                                            f"(campaign train --stage {kind})")
                import_frozen(store / kind, pdir)
    argv = ["--profile", args.profile, "--budget-s", str(args.budget_s)]
    argv += [f"--set={o}" for o in args.overrides]
    from .training import run_hoi_training, run_prior_training  # lazy: ledger/report commands run without torch, rsl_rl, warp

    t_stage = time.time()
    if args.stage in PRIOR_STAGES:
        run_prior_training(PRIOR_STAGES[args.stage], args.stage, argv)
    else:
        st, k = HOI_STAGES[args.stage]
        run_hoi_training(st, k, argv + ["--variant", cfg.variant.name])
    finished = (final / "summary.json").is_file()
    folder = final if finished else work
    prog = json.loads((folder / "progress.json").read_text())
    ckpt = latest_checkpoint(folder)
    if ckpt is None:
        raise FileNotFoundError(f"{folder}: no checkpoint after training (see the log above)")
    cum = {"iterations": int(prog["next_iteration"]),
           "env_steps": int(prev.get("env_steps", 0)) + int(prog["env_steps_this_run"]),
           "train_s": float(prev.get("train_s", 0.0)) + float(prog["train_s"]),
           "calls": int(prev.get("calls", 0)) + 1}
    mode = "resume"   # the stage being trained keeps its resume state; `campaign freeze` when moving on
    env_info = json.loads((folder / "env.json").read_text()) if (folder / "env.json").is_file() else None
    note = data_note(res)
    out = Path(args.out)
    # the checkpoint, the row and the kernels go to --out before the skill evaluation: a call that the
    # device's time limit ends during the evaluation still returns what it trained (skill "pending")
    meta = export_compact(ckpt, out / "ckpt" / name, mode,
                          {"stage": args.stage, "store_name": name, "profile": cfg.profile, "variant": cfg.variant.name,
                           "config": resolved, "env": env_info, "cumulative": cum, "data_note": note,
                           "run": run, "data_id": cur_data, **({"init": init} if init is not None else {})})
    it_rows = prog["iterations"]
    first, last = (it_rows[0], it_rows[-1]) if it_rows else ({}, {})
    row = {"date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "card": card_name(),
           "stage": args.stage, "store_name": name, "run": run, "data_id": cur_data, "profile": cfg.profile,
           "num_envs": int((getattr(cfg, f"{args.stage}_prior") if args.stage in PRIOR_STAGES else cfg.hoi).num_envs),
           "iteration_start": int(prog["start_iteration"]), "iteration_end": int(prog["next_iteration"]) - 1,
           "iterations_call": int(prog["iterations_this_run"]), "iterations_cumulative": cum["iterations"],
           "env_steps_call": int(prog["env_steps_this_run"]), "env_steps_cumulative": cum["env_steps"],
           "env_steps_per_s": prog["env_steps_per_s"], "train_s": prog["train_s"],
           "in_call_to_first_iteration_s": (t_stage - t_call0) + (prog["setup_s"] or 0.0),
           "stage_setup_s": prog["setup_s"], "first_iteration_s": prog["first_iteration_s"], "eval_s": None,
           "stopped_by_budget": prog["stopped_by_budget"], "finished": finished, "budget_s": args.budget_s,
           "resumed_from_store_iteration": imported, "warm_restart_optimizer": imported is not None,
           "config_changes": changed, **({"init_from": init} if init is not None else {}), "skill": {},
           "skill_status": "skipped (--no-eval)" if args.no_eval else "pending",
           "first": {k: first.get(k) for k in CURVE_KEYS}, "last": {k: last.get(k) for k in CURVE_KEYS},
           "curve_keys": ["it", *CURVE_KEYS], "curve": _curve(it_rows),
           "kernels": _kernel_counts(cache, before),
           "checkpoint": {"mode": mode, "iteration": meta["iteration"], "bytes": sum(meta["files"].values())},
           "data_note": note}
    write_json(out / f"row_{name}.json", row)
    if not args.no_eval:
        since = os.environ.get("FBG_KERNELS_SINCE")
        if since and cache is not None:
            pack_new_kernels(cache, Path(since), out / "warpcache.tar.xz")
        log.info("campaign %s: checkpoint (iteration %d) and row in %s; evaluating the skill", name,
                 meta["iteration"], out)
        t_eval = time.time()
        row["skill"] = _skill(cfg, res, args.stage, folder, cfg.run.device, log)
        row["eval_s"] = time.time() - t_eval
        row["skill_status"] = "measured"
        row["kernels"] = _kernel_counts(cache, before)
        write_json(out / f"row_{name}.json", row)
    skill = row["skill"]
    log.info("campaign %s: iterations %d..%d (%d this call, %s env-steps/s), cumulative %d iterations / %d env-steps; "
             "skill %s; %d kernels compiled this call -> %s", name, row["iteration_start"], row["iteration_end"],
             row["iterations_call"], f"{row['env_steps_per_s']:.0f}" if row["env_steps_per_s"] else "-",
             cum["iterations"], cum["env_steps"], skill, row["kernels"]["compiled_this_call"], out)
    if args.store_in_place:
        record_row(out, store, Path(args.report_dir),
                   {"device_s": None, "cold_start_s": None, "cold_start_how": "own machine"}, name)
    return row


def merge_kernel_cache(new: Path, store: Path) -> dict:
    """Fold the kernel binaries a call returned (``warpcache.tar.xz``: what it compiled) into the store's
    ``warpcache_gpu.tar.xz``, which ``scripts/gpu_campaign.sh`` unpacks into the next call's kernel cache.
    A call that compiled nothing returns an empty archive, so the store's is merged, not replaced; a member
    the newer call returned wins. Returns counts for the ledger row."""
    import io
    import tarfile

    store = Path(store)
    old = store / GPU_CACHE
    members: dict = {}
    counts = {"returned": 0, "stored": 0, "bytes": 0}
    for k, arc in (("stored", old), ("returned", Path(new))):
        if not arc.is_file():
            continue
        with tarfile.open(arc, "r:*") as t:
            for m in t.getmembers():
                if m.isfile():
                    members[m.name.removeprefix("./")] = t.extractfile(m).read()
                    counts[k] += 1
    if not members:
        return counts
    tmp = store / f".{GPU_CACHE}.new"
    with tarfile.open(tmp, "w:xz") as t:
        for n in sorted(members):
            info = tarfile.TarInfo(n)
            info.size, info.mtime = len(members[n]), 0
            t.addfile(info, io.BytesIO(members[n]))
    size = tmp.stat().st_size
    if size > MAX_CACHE_BYTES:
        tmp.unlink()
        raise ValueError(f"{old}: merging {new} would make it {size / 2**20:.1f} MiB, more than one call returns "
                         f"({MAX_CACHE_BYTES / 2**20:.0f} MiB); keep only the newest call's archive: "
                         f"cp {new} {old}")
    tmp.replace(old)
    counts.update(stored=len(members), bytes=size)
    return counts


def record_row(src: Path, store: Path, report_dir: Path, lease: dict, name: Optional[str] = None) -> dict:
    """Move ``src/ckpt/<name>/`` into ``store``, fold ``src/warpcache.tar.xz`` into the store's GPU kernel
    archive and append ``src/row_<name>.json`` (+ ``lease``) to the ledger (``name``: the only row in
    ``src`` if not given)."""
    src, store = Path(src), Path(store)
    rows = sorted(src.glob("row_*.json"))
    if name is not None:
        rows = [r for r in rows if r.name == f"row_{name}.json"]
    if len(rows) != 1:
        raise FileNotFoundError(f"{src}: expected one row_<stage>.json{f' for {name}' if name else ''}, "
                                f"found {[r.name for r in rows]} (pass --name)")
    row = json.loads(rows[0].read_text())
    row.update(lease)
    name = row["store_name"]
    ck = src / "ckpt" / name
    if not (ck / "meta.json").is_file():
        raise FileNotFoundError(f"{ck}/meta.json missing: the call returned no checkpoint for {name}")
    store.mkdir(parents=True, exist_ok=True)
    tmp = store / f".{name}.new"
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(ck, tmp, copy_function=shutil.copyfile)   # the device tool returns read-only files
    tmp.chmod(0o755)
    if (store / name).exists():
        shutil.rmtree(store / name)
    tmp.rename(store / name)
    if (src / "warpcache.tar.xz").is_file():
        row.setdefault("kernels", {})["archive"] = merge_kernel_cache(src / "warpcache.tar.xz", store)
    ledger = read_ledger(store)
    ledger["rows"].append(row)
    (store / "ledger.json").write_text(json.dumps(ledger, indent=1) + "\n")
    render_report(store, report_dir)
    return row


def freeze(store: Path, name: str) -> dict:
    """Replace the store's resume checkpoint ``name`` by its frozen form (actor + discriminator: what
    the hand-object policy uses) when the campaign moves on to the next stage."""
    from ..rl.compact import export_compact, import_frozen, read_meta  # lazy: ledger/report commands run without torch, rsl_rl, warp

    store = Path(store)
    meta = read_meta(store / name)
    if meta["mode"] == "frozen":
        return meta
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        model = import_frozen(store / name, Path(d) / "prior")
        keep = {k: v for k, v in meta.items() if k not in ("version", "mode", "iteration", "source", "float16",
                                                             "dropped", "files")}
        return export_compact(model, store / name, "frozen", keep)


def read_ledger(store: Path) -> dict:
    f = Path(store) / "ledger.json"
    if not f.is_file():
        return {"about": "one row per GPU call of the training campaign (issue 22); "
                         "python -m fullbody_grasp.pipeline.campaign report renders reports/gpu/campaign/report.md",
                "rows": []}
    return json.loads(f.read_text())


def _fmt(v, nd=2):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def _rewards(r: dict) -> str:
    """The row's training rewards, first -> last iteration of the call: a prior's ASE style and encoder
    rewards (and its task reward, which the hand prior has none of), a hand-object stage's mean reward."""
    a, b = r.get("first") or {}, r.get("last") or {}
    pair = lambda k: f"{_fmt(a.get(k))} -> {_fmt(b.get(k))}"  # noqa: E731
    if r["stage"] in PRIOR_STAGES:
        parts = [f"style {pair('style_reward')}", f"encoder {pair('encoder_reward')}"]
        if r["stage"] != "hand":
            parts.append(f"task {pair('mean_reward')}")
        return ", ".join(parts)
    return f"mean {pair('mean_reward')}"


def render_report(store: Path, report_dir: Path) -> Path:
    """``report_dir/report.md`` (the ledger as a table, skill per row) and ``ledger.png`` (curves)."""
    rows = read_ledger(store)["rows"]
    report_dir = Path(report_dir)
    report_dir.mkdir(parents=True, exist_ok=True)
    L = ["# GPU training campaign (issue 22)", "",
         f"{len(rows)} GPU call(s) in `models/gpu/ledger.json`. Device seconds and cold-start seconds are the "
         "lease's numbers (see each row's `cold_start_how`); env-steps/s is over the call's training iterations "
         "only; skill is measured after the call on held-out targets / objects (priors: `eval.priors`, the profile's "
         "`prior_eval` scale; hand-object stages: `eval.policy_eval.hoi_skill`, the evaluate stage's protocol on "
         "`goal_test` in the stage-2 env). A `-` is a number that was not measured.", "",
         "A stage's *run* resumes only on the data it was trained on; a new run starts from scratch on new data "
         "(its iterations and env-steps count from zero).", "",
         "| # | date | card | stage | run | device s | cold start s | iterations (call / cum.) | env-steps cum. | "
         "env-steps/s | training rewards, the call's first -> last iteration | skill |", "|" + "---|" * 12]
    for i, r in enumerate(rows, 1):
        s = r.get("skill") or {}
        if r["stage"] == "hand":
            ref = s.get("hand_closure_rate_reference_pose")
            sk = (f"closure {_fmt(s.get('hand_closure_rate'))} (open hand {_fmt(s.get('hand_closure_rate_open_hand'))}"
                  + (f", reference pose {_fmt(ref)}" if ref is not None else "") + f"), D gap {_fmt(s.get('hand_disc_gap'))}")
        elif r["stage"] == "body":
            sk = (f"within 20 cm {_fmt(s.get('body_within_20cm'))} (hold {_fmt(s.get('body_target_hold_s'), 1)} s), "
                  f"fall {_fmt(s.get('body_fall_rate'))}")
        elif r["stage"] in HOI_STAGES:
            sk = (f"approach {_fmt(s.get('hoi_approach_success'))}, manipulation "
                  f"{_fmt(s.get('hoi_manipulation_success'))}, TTR {_fmt(s.get('hoi_ttr'))} "
                  f"({s.get('hoi_clips', '-')} {s.get('hoi_split', '-')} clips, stage-2 env)")
        else:
            sk = ", ".join(f"{k} {_fmt(v)}" for k, v in s.items()) or "-"
        if r.get("skill_status", "measured") != "measured":   # rows before the field: measured or --no-eval
            sk = f"not measured ({r['skill_status']})"
        L.append(f"| {i} | {r['date']} | {r['card']} | {r['store_name']} | {run_of(r)} | {_fmt(r.get('device_s'), 0)} | "
                 f"{_fmt(r.get('cold_start_s'), 0)} | {r['iterations_call']} / {r['iterations_cumulative']} | "
                 f"{r['env_steps_cumulative']:,} | {_fmt(r.get('env_steps_per_s'), 0)} | "
                 f"{_rewards(r)} | {sk} |")
    L += ["", "Per call: kernels compiled on the device (the rest loaded from the carried cache), "
          "optimiser warm restart (a compact checkpoint keeps no Adam moments), config keys changed since the "
          "checkpoint was trained, data.", ""]
    for i, r in enumerate(rows, 1):
        k = r.get("kernels") or {}
        L.append(f"{i}. {r['store_name']} iterations {r['iteration_start']}..{r['iteration_end']}: "
                 f"{k.get('compiled_this_call', '-')} kernel module(s) compiled, {k.get('cached_before', '-')} cached "
                 f"before; warm restart: {r.get('warm_restart_optimizer')}; in-call seconds to the first iteration: "
                 f"{_fmt(r.get('in_call_to_first_iteration_s'), 0)}; cold start measured as: "
                 f"{r.get('cold_start_how') or '-'}; config changes: {r.get('config_changes') or 'none'}; "
                 f"data: {r.get('data_note', '-')}")
    att = read_ledger(store).get("attempts") or []
    if att:
        lost = sum(a.get("device_s") or 0 for a in att)
        L += ["", f"Device calls that trained nothing ({len(att)}, {lost:.0f} device-s in all): staging calls, "
              "refusals and failed starts.", "", "| date | what | device s |", "|---|---|---|"]
        L += [f"| {a['date']} | {a['what']} | {_fmt(a.get('device_s'), 0)} |" for a in att]
    fig = _plot(rows, report_dir / "ledger.png")
    if fig is not None:
        L += ["", f"![curves]({fig.name})", "",
              "Curves: every training iteration of every call, by cumulative iteration; a dotted line marks where "
              "a call resumed from the committed checkpoint (a jump there would be the warm restart's doing)."]
    out = report_dir / "report.md"
    out.write_text("\n".join(L) + "\n")
    return out


def _plot(rows: list, out: Path) -> Optional[Path]:
    if not any(r.get("curve") for r in rows):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = ["mean_reward", "style_reward", "encoder_reward", "disc_acc_policy"]
    stages = list(dict.fromkeys((r["store_name"], run_of(r)) for r in rows))
    fig, ax = plt.subplots(len(stages), len(keys), figsize=(3.2 * len(keys), 2.6 * len(stages)), squeeze=False)
    for si, (st, rn) in enumerate(stages):
        for r in (r for r in rows if (r["store_name"], run_of(r)) == (st, rn)):
            ck = r.get("curve_keys") or ["it", *CURVE_KEYS]
            cur = r.get("curve") or []
            for ki, k in enumerate(keys):
                if k not in ck:
                    continue
                j = ck.index(k)
                xs = [c[0] for c in cur if c[j] is not None]
                ys = [c[j] for c in cur if c[j] is not None]
                if xs:
                    ax[si, ki].plot(xs, ys, lw=1)
                if cur:
                    ax[si, ki].axvline(cur[0][0], ls=":", color="grey", lw=0.7)
                ax[si, ki].set_title(f"{st} run {rn}: {k}", fontsize=8)
                ax[si, ki].set_xlabel("iteration (cumulative)", fontsize=7)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


# The order of GPU minutes (issue 22 §4) and when a stage is done, declared before any GPU row existed
# (docs/decisions.md "Campaign order"): the hand prior until closure >= 0.8 or a plateau, the body prior
# until >= 50 % of targets within 20 cm and <= 20 % falls, then HOI stage 1 and stage 2 to their
# iteration targets or a plateau (below), then the evaluation of `full`.
CAMPAIGN_ORDER = ("hand", "body", "hoi1", "hoi2")
HAND_CLOSURE_TARGET = 0.8
BODY_WITHIN_20CM_TARGET, BODY_FALL_RATE_MAX = 0.5, 0.2
HOI_APPROACH_TARGET = 0.5
# a plateau: at least PLATEAU_MIN_ITERATIONS trained, and the best skill of the rows that ended in the last
# PLATEAU_WINDOW iterations is no more than PLATEAU_MIN_GAIN above the best of the rows before them.
# HOI stage 1 and stage 2 (declared 2026-12-25, before any HOI row): done when finished (their share of
# hoi.max_iterations), on the same plateau rule of approach success on goal_test, or, stage 2 only, when
# approach success reaches HOI_APPROACH_TARGET (then the evaluation of `full`)
PLATEAU_MIN_ITERATIONS, PLATEAU_WINDOW, PLATEAU_MIN_GAIN = 2000, 1000, 0.02
STAGE_OVERRIDES = {"hand": "hand_prior.max_iterations=40000", "body": "body_prior.max_iterations=40000",
                   "hoi1": "hoi.max_iterations=190000", "hoi2": "hoi.max_iterations=190000"}


def plateau(rows: list, key: str) -> Optional[str]:
    """Why ``rows`` (one stage's measured rows, in ledger order) show a plateau of ``key``, else None."""
    pts = [(int(r["iterations_cumulative"]), float(r["skill"][key])) for r in rows
           if isinstance((r.get("skill") or {}).get(key), (int, float))]
    if not pts or pts[-1][0] < PLATEAU_MIN_ITERATIONS:
        return None
    end = pts[-1][0]
    recent = [v for it, v in pts if it > end - PLATEAU_WINDOW]
    before = [v for it, v in pts if it <= end - PLATEAU_WINDOW]
    if not before or max(recent) > max(before) + PLATEAU_MIN_GAIN:
        return None
    return (f"plateau: best {key} {max(recent):.3f} over the last {PLATEAU_WINDOW} iterations (to {end}) is within "
            f"{PLATEAU_MIN_GAIN} of the best before ({max(before):.3f})")


def plan(store: Path, results: Optional[Path] = None) -> dict:
    """Which stage the next GPU call trains and why (``campaign next``): the first stage of
    ``CAMPAIGN_ORDER`` whose target is not met, the ledger's latest measured skill for each stage. With
    ``results`` (where the call's data lies, e.g. ``results/gpu``), a stage whose stored checkpoint was
    trained on other data is due as its next run, and its command gets ``--new-run`` (``train`` would stop
    without it)."""
    store = Path(store)
    rows = read_ledger(store)["rows"]
    status = []
    for st in CAMPAIGN_ORDER:
        mine = [r for r in rows if r["stage"] == st]
        run = run_of(mine[-1]) if mine else 1
        mine = [r for r in mine if run_of(r) == run]     # the latest run: an earlier run's rows trained other data
        meas = [r for r in mine if r.get("skill_status", "measured") == "measured" and r.get("skill")]
        s = meas[-1]["skill"] if meas else {}
        cum = int(mine[-1]["iterations_cumulative"]) if mine else 0
        done, why = False, "no row yet" if not mine else "no measured skill yet" if not meas else ""
        if st == "hand" and meas:
            c = s.get("hand_closure_rate")
            done = c is not None and c >= HAND_CLOSURE_TARGET
            p = None if done else plateau(meas, "hand_closure_rate")
            done = done or p is not None
            ceiling = s.get("hand_closure_rate_reference_pose")
            why = (f"closure {_fmt(c)} (target {HAND_CLOSURE_TARGET}"
                   + (f"; the probe's reference-pose ceiling {_fmt(ceiling)}" if ceiling is not None else "") + ")"
                   + (f"; {p}" if p else ""))
        elif st == "body" and meas:
            w, f = s.get("body_within_20cm"), s.get("body_fall_rate")
            done = w is not None and f is not None and w >= BODY_WITHIN_20CM_TARGET and f <= BODY_FALL_RATE_MAX
            why = (f"within 20 cm {_fmt(w)} (target {BODY_WITHIN_20CM_TARGET}), fall rate {_fmt(f)} "
                   f"(at most {BODY_FALL_RATE_MAX})")
        elif st in HOI_STAGES and mine:
            finished = bool(mine[-1].get("finished"))
            a = s.get("hoi_approach_success")
            reached = st == "hoi2" and a is not None and a >= HOI_APPROACH_TARGET
            p = None if finished or reached else plateau(meas, "hoi_approach_success")
            done = finished or reached or p is not None
            why = (f"{'finished' if finished else 'not finished'} at {cum} iterations; approach "
                   f"{_fmt(a)} (target {HOI_APPROACH_TARGET} after stage 2)" + (f"; {p}" if p else ""))
        status.append({"stage": st, "run": run, "done": done, "why": why, "iterations": cum, "calls": len(mine)})
    nxt = next((x for x in status if not x["done"]), None)
    new_run = False
    if nxt is not None and results is not None and (Path(results) / "preprocessed" / "train.npz").is_file():
        meta = store / store_name(nxt["stage"]) / "meta.json"
        if meta.is_file():
            old_data, cur = stored_data_id(json.loads(meta.read_text())), data_id(Path(results))
            if not same_data(old_data, cur):
                new_run = True
                nxt["why"] += (f"; the data in {results} is {_data_str(cur)}, run {nxt['run']} was trained on "
                               f"{_data_str(old_data)}: the next call starts run {nxt['run'] + 1} (--new-run)")
    steps = []
    if nxt is not None:
        i = CAMPAIGN_ORDER.index(nxt["stage"])
        for prev in CAMPAIGN_ORDER[:i]:   # a finished prior goes into the store frozen before the HOI stages
            if prev in PRIOR_STAGES and (store / prev / "meta.json").is_file() and json.loads((store / prev / "meta.json").read_text())["mode"] != "frozen":
                steps.append(f"python -m fullbody_grasp.pipeline.campaign freeze --name {prev}")
        steps.append(f"bash scripts/gpu_campaign.sh {nxt['stage']} <budget-s>{' --new-run' if new_run else ''} "
                     f"--set {STAGE_OVERRIDES[nxt['stage']]}")
    else:
        steps.append("snakemake results/gpu/eval/full/goal_test/metrics.json --config profile=gpu (the evaluation of "
                     f"full; approach success target {HOI_APPROACH_TARGET} on goal_test)")
    return {"status": status, "next": nxt["stage"] if nxt else "evaluate", "steps": steps}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m fullbody_grasp.pipeline.campaign",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="resume a stage from the store, train for --budget-s, evaluate, export")
    t.add_argument("--stage", required=True, choices=[*PRIOR_STAGES, *HOI_STAGES])
    t.add_argument("--profile", default="gpu")
    t.add_argument("--variant", default="full")
    t.add_argument("--budget-s", type=float, required=True, help="wall-clock seconds of the training stage")
    t.add_argument("--store", default=str(STORE))
    t.add_argument("--out", required=True, help="where the compact checkpoint (ckpt/<stage>/) and row.json go")
    t.add_argument("--no-eval", action="store_true", help="skip the skill evaluation (the row's skill stays empty)")
    t.add_argument("--store-in-place", action="store_true",
                   help="also write the checkpoint and ledger row into --store (a user's own GPU)")
    t.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    t.add_argument("--report-dir", default=None, help=REPORT_DIR_HELP)
    t.add_argument("--new-run", action="store_true",
                   help="the data differs from the store checkpoint's: train the stage from scratch as its next run")
    r = sub.add_parser("record", help="store a GPU call's checkpoint and ledger row (at home)")
    r.add_argument("--from", dest="src", required=True, help="the call's returned folder (ckpt/, row_<stage>.json)")
    r.add_argument("--name", default=None, help="which stage's row (store name, e.g. hand), if it holds several")
    r.add_argument("--store", default=str(STORE))
    r.add_argument("--report-dir", default=None, help=REPORT_DIR_HELP)
    r.add_argument("--device-s", type=float, default=None, help="device seconds of the call (the lease's)")
    r.add_argument("--cold-start-s", type=float, default=None)
    r.add_argument("--cold-start-how", default=None, help="how the cold start was measured")
    r.add_argument("--machine", default=None, help="which lent machine (a new one per period)")
    r.add_argument("--note", default=None)
    a = sub.add_parser("attempt", help="log a device call that trained nothing (refused, failed start, staging)")
    a.add_argument("--what", required=True, help="what happened, e.g. 'no machine could be started'")
    a.add_argument("--device-s", type=float, default=None, help="device seconds it cost (the lease's)")
    a.add_argument("--store", default=str(STORE))
    a.add_argument("--report-dir", default=None, help=REPORT_DIR_HELP)
    f = sub.add_parser("freeze", help="keep only actor + discriminator of a finished prior in the store")
    f.add_argument("--name", required=True, help="store name, e.g. hand")
    f.add_argument("--store", default=str(STORE))
    k = sub.add_parser("pack-kernels", help="pack the kernel binaries a cache gained since a marker file (tar.xz)")
    k.add_argument("--cache", required=True, help="the warp kernel cache ($WARP_CACHE_PATH)")
    k.add_argument("--since", required=True, help="a file whose modification time marks the call's start")
    k.add_argument("--out", required=True, help="the archive to write, e.g. $OUT/warpcache.tar.xz")
    n = sub.add_parser("next", help="which stage the next GPU call trains (issue 22's order and targets) and how")
    n.add_argument("--store", default=str(STORE))
    n.add_argument("--json", action="store_true", help="print the plan as JSON")
    n.add_argument("--results", default=str(REPO_ROOT / "results" / "gpu"),
                   help="the data the next call carries (a stage trained on other data starts its next run)")
    p = sub.add_parser("report", help="render reports/gpu/campaign/report.md from the ledger")
    p.add_argument("--store", default=str(STORE))
    p.add_argument("--report-dir", default=None, help=REPORT_DIR_HELP)
    args = ap.parse_args(argv)
    if hasattr(args, "report_dir"):
        args.report_dir = str(report_dir_for(Path(args.store), args.report_dir))
    if args.cmd == "train":
        train(args)
    elif args.cmd == "record":
        row = record_row(Path(args.src), Path(args.store), Path(args.report_dir),
                         {"device_s": args.device_s, "cold_start_s": args.cold_start_s,
                          "cold_start_how": args.cold_start_how, "machine": args.machine, "note": args.note},
                         args.name)
        print(f"recorded {row['store_name']} iterations {row['iteration_start']}..{row['iteration_end']} -> "
              f"{Path(args.store) / 'ledger.json'}, {Path(args.report_dir) / 'report.md'}")
    elif args.cmd == "attempt":
        led = read_ledger(Path(args.store))
        led.setdefault("attempts", []).append(
            {"date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "what": args.what,
             "device_s": args.device_s})
        Path(args.store).mkdir(parents=True, exist_ok=True)
        (Path(args.store) / "ledger.json").write_text(json.dumps(led, indent=1) + "\n")
        print(render_report(Path(args.store), Path(args.report_dir)))
    elif args.cmd == "pack-kernels":
        c = pack_new_kernels(Path(args.cache), Path(args.since), Path(args.out))
        print(f"{args.out}: {c['files']} kernel files, {c['bytes']} bytes")
    elif args.cmd == "next":
        pl = plan(Path(args.store), Path(args.results))
        if args.json:
            print(json.dumps(pl, indent=1))
        else:
            for x in pl["status"]:
                print(f"{x['stage']:5s} {'done' if x['done'] else 'open'}: run {x['run']}, {x['calls']} call(s), "
                      f"{x['iterations']} iterations; {x['why']}")
            print(f"next: {pl['next']}")
            for st in pl["steps"]:
                print(f"  {st}")
    elif args.cmd == "freeze":
        m = freeze(Path(args.store), args.name)
        print(f"{Path(args.store) / args.name}: frozen at iteration {m['iteration']} ({sum(m['files'].values())} bytes)")
    else:
        print(render_report(Path(args.store), Path(args.report_dir)))


if __name__ == "__main__":
    sys.exit(main())
