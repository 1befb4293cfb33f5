"""The training stages' shared logic (``stages/train_*_prior.py``, ``stages/train_hoi_stage*.py``):
resume after a kill, the final folder, summaries, the training-curve figure.

Resume: training runs in a hidden work folder beside its final one (checkpoints ``model_<it>.pt``,
``config.yaml``, tensorboard events), which survives a kill; a restart with the same resolved
config (and, for HOI stage 2, the same stage-1 policy) continues from its last checkpoint; anything
else starts over (``prepare_work``). On success the work folder becomes the final one
(``finish_work``), like ``stage.atomic_dir``.

Priors (``run_prior_training``): ``results/<p>/priors/.<kind>.work/`` -> ``results/<p>/priors/<kind>/``
plus ``env.json`` (the interfaces the hand-object policy needs to drive the frozen prior; its
dimensions make a stale checkpoint fail clearly), ``summary.json`` (final ASE statistics,
env-steps/s) and ``provenance.json``; the figure goes to ``reports/<p>/figures/train_<kind>_prior.png``.

HOI (``run_hoi_training``): ``results/<p>/hoi/<v>/.stage<k>.work/`` -> ``results/<p>/hoi/<v>/stage<k>/``
(only the last ``model_<it>.pt`` kept) plus ``policy.pt`` (its actor and critic), ``env.json``
(``rl.hoi_training.load_hoi_policy``), ``summary.json`` and ``provenance.json``; the figure goes to
``reports/<p>/figures/train_hoi_stage<k>_<v>.png``. Stage 1: object pinned (variant.two_stage) or
free, ``stage_iterations(1)`` iterations from scratch; stage 2: object free, from stage 1's ``policy.pt``.

Curve tags: an env declares its ``extras["log"]`` keys once (``LOG_KEYS``); ``curve_tag`` maps a
key to the tensorboard tag rsl-rl 5.5.1's logger writes for it (``rsl_rl/utils/logger.py``: a key
containing '/' is written verbatim, e.g. ``/body/r_xi``; any other as ``Episode/<key>``).
"""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Iterable, Optional

from ..compose.hierarchical_hoi import build_hoi_env, data_source, pick_object_dir, prior_env_json
from ..rl.train import latest_checkpoint, train_ase
from ..log import get_logger
from ..tasks.envs.base import check_device
from .stage import parse_stage_args, provenance, reports_dir, results_dir, write_json
from ..config import to_dict
from ..tasks.envs import ENV_CLASSES, build_prior_env
from ..rl.hoi_training import policy_env_json, stage_iterations, train_hoi

# algorithm statistics of the ASE runner (rl.ase) shown beside the env's own curves
PRIOR_ALGO_TAGS = ["Loss/style_reward", "Loss/encoder_reward", "Loss/disc_acc_demo", "Loss/disc_acc_policy",
                   "Loss/grad_penalty", "Loss/disc_loss", "Loss/enc_loss", "Loss/diversity",
                   "Train/mean_reward", "Train/mean_episode_length", "Loss/value"]
HOI_CURVE_TAGS = ["HOI/r_T", "HOI/wrist_object_dist", "HOI/r_S", "HOI/r_HO", "HOI/r_x", "HOI/r_theta", "HOI/r_c_mask", "HOI/r_c_force",
                  "HOI/r_c_tab", "HOI/r_xi", "HOI/r_reg", "HOI/contact_ratio", "HOI/held_raised", "HOI/eta",
                  "HOI/targets_reached", "Loss/target_guidance", "Train/mean_episode_length"]
HOI_FINAL_TAGS = HOI_CURVE_TAGS + ["HOI/r_S_body", "HOI/r_S_hand", "HOI/hand_object_contact", "HOI/fell",
                                   "HOI/dropped", "HOI/terminated", "Train/mean_reward", "Loss/value"]


def curve_tag(key: str) -> str:
    """The tensorboard tag rsl-rl 5.5.1 writes for an ``extras["log"]`` key."""
    return key if "/" in key else "Episode/" + key


def curve_tags(log_keys: Iterable[str]) -> list[str]:
    return [curve_tag(k) for k in log_keys]


def prior_curve_tags(env_cls) -> list[str]:
    """Curves of a prior's training figure and summary: the ASE statistics, then the env's ``LOG_KEYS``."""
    keys = getattr(env_cls, "LOG_KEYS", None)
    if keys is None:
        raise TypeError(f"{env_cls.__name__} declares no LOG_KEYS (the exact keys of its extras['log'])")
    return PRIOR_ALGO_TAGS + [t for t in curve_tags(keys) if t not in PRIOR_ALGO_TAGS]


def _read(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def file_id(path: Path) -> str:
    """Content hash of a checkpoint (a stage-2 run resumes only on the same stage-1 policy)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def prepare_work(work: Path, resolved: dict, log, init_id: Optional[str] = None, check_init: bool = False) -> None:
    """Keep ``work`` for a resume only if it ran the same resolved config (and, with ``check_init``,
    started from the same initial checkpoint ``init_id``); else delete it."""
    import yaml

    if (work / "config.yaml").is_file() and yaml.safe_load((work / "config.yaml").read_text()) != resolved:
        log.warning("%s holds a run with another config: starting over", work)
        shutil.rmtree(work)
    if check_init and work.is_dir() and _read(work / "init.json").get("id") != init_id:
        log.warning("%s was started from another stage-1 policy: starting over", work)
        shutil.rmtree(work)
    if latest_checkpoint(work) is not None:
        log.info("resuming the interrupted run in %s", work)


def start_iteration(work: Path) -> int:
    """The iteration a (resumed) run starts at: the last checkpoint's + 1, or 0."""
    import torch

    ckpt = latest_checkpoint(work)
    return 0 if ckpt is None else torch.load(ckpt, map_location="cpu", weights_only=False)["iter"] + 1


def finish_work(work: Path, final: Path) -> None:
    """Replace ``final`` with the finished ``work`` folder."""
    if final.exists():
        shutil.rmtree(final)
    work.rename(final)


def add_budget_arg(p) -> None:
    p.add_argument("--budget-s", type=float, default=None, metavar="S",
                   help="wall-clock budget of this run in seconds (env build included): training stops at the "
                        "last iteration boundary that fits, saves model_<it>.pt in the work folder and exits 0; "
                        "the next run resumes there (see also python -m fullbody_grasp.pipeline.campaign)")


def _setup(name: str, argv, variants: bool = False):
    import torch

    log = get_logger(name)
    args, cfg = parse_stage_args(name, argv, variants=variants, add_args=add_budget_arg)
    device = check_device(cfg.run.device)
    if device == "cpu":
        torch.set_num_threads(1)
    torch.manual_seed(cfg.run.seed)
    return log, cfg, device, args.budget_s


def remaining(budget_s: Optional[float], t0: float) -> Optional[float]:
    """What is left of ``budget_s`` since ``t0`` (None: no budget)."""
    return None if budget_s is None else max(float(budget_s) - (time.time() - t0), 0.0)


def write_progress(work: Path, runner, start: int, total: int, steps_per_iter: int, t_train0: float,
                   t_stage0: float) -> dict:
    """``progress.json`` in the work folder of a run stopped by its budget (or finished): the
    iterations and timings of this run (``runner.iter_log``), for the campaign ledger."""
    rows = list(getattr(runner, "iter_log", []))
    done = int(runner.current_learning_iteration) + 1 if rows else start
    train_s = sum(r["collect_s"] + r["learn_s"] for r in rows)
    prog = {"start_iteration": start, "next_iteration": done, "total_iterations": total,
            "iterations_this_run": len(rows), "steps_per_iteration": steps_per_iter,
            "env_steps_this_run": len(rows) * steps_per_iter,
            "env_steps_per_s": len(rows) * steps_per_iter / train_s if train_s > 0 else None,
            "setup_s": (rows[0]["t_end"] - rows[0]["collect_s"] - rows[0]["learn_s"] - t_stage0) if rows else None,
            "first_iteration_s": (rows[0]["collect_s"] + rows[0]["learn_s"]) if rows else None,
            "train_s": train_s, "stage_wall_s": time.time() - t_stage0,
            "stopped_by_budget": bool(getattr(runner, "stopped_by_budget", False)),
            "iterations": rows, "t_stage_start": t_stage0, "t_train_start": t_train0}
    write_json(work / "progress.json", prog)
    return prog


def run_prior_training(name: str, kind: str, argv=None) -> None:
    """A prior-training stage (see the module docstring)."""
    from ..report.figures import plot_training_curves, read_scalars  # lazy: pulls matplotlib only when called

    t_stage0 = time.time()
    log, cfg, device, budget_s = _setup(name, argv)
    p = {"hand": cfg.hand_prior, "body": cfg.body_prior, "fullbody": cfg.fullbody_prior}[kind]
    res = results_dir(cfg)
    hum, pre = res / "humanoid", res / "preprocessed"
    for d, stage in ((hum, "build_humanoid"), (pre, "preprocess"), (res / "objects", "prepare_objects")):
        if not d.is_dir():
            raise FileNotFoundError(f"{d} missing; run the {stage} stage first (snakemake {d})")
    final = res / "priors" / kind
    work = res / "priors" / f".{kind}.work"
    resolved = to_dict(cfg)
    prepare_work(work, resolved, log)
    tags = prior_curve_tags(ENV_CLASSES[kind])

    env = build_prior_env(kind, cfg, hum, pick_object_dir(res / "objects"), pre, device, p.num_envs)
    t0 = time.time()
    start = start_iteration(work)
    runner = train_ase(env, p, work, device=device, resolved_config=resolved, budget_s=remaining(budget_s, t_stage0))
    wall = time.time() - t0
    write_json(work / "env.json", prior_env_json(kind, env, p.latent_dim))
    prog = write_progress(work, runner, start, p.max_iterations, p.num_envs * p.ppo.num_steps_per_env, t0, t_stage0)
    if runner.stopped_by_budget:
        log.info("%s prior: budget reached after iteration %d of %d (%d this run, %.0f env-steps/s); "
                 "run the stage again to resume from %s", kind, prog["next_iteration"] - 1, p.max_iterations,
                 prog["iterations_this_run"], prog["env_steps_per_s"] or 0.0, latest_checkpoint(work))
        return
    iters = max(p.max_iterations - start, 0)
    steps = iters * p.num_envs * p.ppo.num_steps_per_env
    try:
        sc = read_scalars(work)
    except FileNotFoundError:
        sc = {}

    def last(tag):
        return float(sc[tag][1][-1]) if tag in sc and len(sc[tag][1]) else None

    write_json(work / "summary.json", {
        "iterations": p.max_iterations, "iterations_this_run": iters, "resumed_from": start,
        "num_envs": p.num_envs, "device": device, "wall_s": wall,
        "env_steps_per_s": steps / wall if wall > 0 and iters else None,
        "final": {t: last(t) for t in tags if last(t) is not None},
        "missing_curves": [t for t in tags if t not in sc],
        "nan_resets": env.scene.nan_count, "overflow_worlds": env.scene.check_overflow(),
        "checkpoint": latest_checkpoint(work).name if latest_checkpoint(work) else None})
    write_json(work / "provenance.json", provenance(cfg, name, data_source(pre), prior=kind))
    fig = reports_dir(cfg) / "figures" / f"train_{kind}_prior.png"
    plot_training_curves(sc, fig, tags=[t for t in tags if t in sc],
                         title=f"{kind} prior ({cfg.profile}, {data_source(pre)} data)")
    finish_work(work, final)
    del runner
    log.info("%s prior: %d iterations in %.1f s (%.0f env-steps/s) -> %s, %s", kind, iters, wall,
             steps / wall if wall > 0 else 0.0, final, fig)


def write_policy(checkpoint: Path, out: Path) -> None:
    """policy.pt: the actor and critic of ``checkpoint`` (what stage 2 starts from and
    ``load_hoi_policy`` reads), without the optimiser state."""
    import torch

    ck = torch.load(checkpoint, map_location="cpu", weights_only=False)
    torch.save({"actor_state_dict": ck["actor_state_dict"], "critic_state_dict": ck["critic_state_dict"],
                "iter": ck["iter"], "infos": {"source": checkpoint.name}}, out)


def run_hoi_training(name: str, stage: int, argv=None) -> None:
    """A hand-object policy stage, one per ablation variant (see the module docstring)."""
    import torch

    from ..report.figures import plot_training_curves, read_scalars  # lazy: pulls matplotlib only when called

    t_stage0 = time.time()
    log, cfg, device, budget_s = _setup(name, argv, variants=True)
    v, h = cfg.variant, cfg.hoi
    res = results_dir(cfg)
    out_root = res / "hoi" / v.name
    final = out_root / f"stage{stage}"
    work = out_root / f".stage{stage}.work"
    init = None
    if stage == 2:
        s1 = out_root / "stage1"
        init = s1 / "policy.pt"
        if not init.is_file():
            raise FileNotFoundError(f"{init} missing; run train_hoi_stage1 --variant {v.name} first "
                                    f"(snakemake {s1})")
    resolved = to_dict(cfg)
    init_id = file_id(init) if init is not None else None
    prepare_work(work, resolved, log, init_id, check_init=True)
    work.mkdir(parents=True, exist_ok=True)
    write_json(work / "init.json", {"init_checkpoint": str(init) if init is not None else None, "id": init_id})

    env = build_hoi_env(cfg, v, res, device, h.num_envs, stage)
    total = stage_iterations(h, stage)
    start = start_iteration(work)
    log.info("HOI stage %d, variant %s: objects %s (clips), %s object, %d worlds, %d iterations",
             stage, v.name, env.meta["objects"], "pinned" if env.meta["pinned"] else "free", h.num_envs, total)
    t0 = time.time()
    runner = train_hoi(env, h, work, total, device, resolved, init_checkpoint=init,
                       budget_s=remaining(budget_s, t_stage0))
    wall = time.time() - t0
    write_json(work / "env.json", policy_env_json(env, h, v, stage, getattr(latest_checkpoint(work), "name", ""), res))
    prog = write_progress(work, runner, start, total, h.num_envs * h.ppo.num_steps_per_env, t0, t_stage0)
    if runner.stopped_by_budget:
        log.info("HOI stage %d (%s): budget reached after iteration %d of %d (%d this run); run the stage again "
                 "to resume from %s", stage, v.name, prog["next_iteration"] - 1, total, prog["iterations_this_run"],
                 latest_checkpoint(work))
        return
    iters = max(total - start, 0)
    steps = iters * h.num_envs * h.ppo.num_steps_per_env
    last_ck = latest_checkpoint(work)
    if last_ck is None:   # total < save interval and nothing saved: save the final weights
        runner.save(str(work / f"model_{total - 1}.pt"))
        last_ck = latest_checkpoint(work)
    elif int(torch.load(last_ck, map_location="cpu", weights_only=False)["iter"]) < total - 1:
        runner.save(str(work / f"model_{total - 1}.pt"))
        last_ck = latest_checkpoint(work)
    write_policy(last_ck, work / "policy.pt")
    for f in work.glob("model_*.pt"):   # keep the last checkpoint only (policy.pt: its actor + critic)
        if f != last_ck:
            f.unlink()
    scal = read_scalars(work)

    def last(tag):
        return float(scal[tag][1][-1]) if tag in scal and len(scal[tag][1]) else None

    def first(tag):
        return float(scal[tag][1][0]) if tag in scal and len(scal[tag][1]) else None

    src = data_source(res / "preprocessed")
    write_json(work / "env.json", policy_env_json(env, h, v, stage, last_ck.name, res))
    write_json(work / "summary.json", {
        "stage": stage, "variant": v.name, "objects": env.meta["objects"], "clips": len(env.meta["clips"]),
        "worlds_per_object": env.meta["worlds_per_object"],
        "pinned": env.meta["pinned"], "iterations": total, "iterations_this_run": iters, "resumed_from": start,
        "initialised_from": str(init) if init is not None else None,
        "num_envs": h.num_envs, "device": device, "wall_s": wall,
        "env_steps_per_s": steps / wall if wall > 0 and iters else None,
        "first": {t: first(t) for t in HOI_FINAL_TAGS if first(t) is not None},
        "final": {t: last(t) for t in HOI_FINAL_TAGS if last(t) is not None},
        "final_grasp": {"contact_ratio": last("HOI/contact_ratio"), "hand_object_contact": last("HOI/hand_object_contact"),
                        "held_raised": last("HOI/held_raised"), "dropped": last("HOI/dropped")},
        "nan_resets": env.base.scene.nan_count, "overflow_worlds": env.base.scene.check_overflow(),
        "checkpoint": last_ck.name, "data_source": src})
    write_json(work / "provenance.json", provenance(cfg, name, src, variant=v.name, hoi_stage=stage))
    fig = reports_dir(cfg) / "figures" / f"train_hoi_stage{stage}_{v.name}.png"
    declared = curve_tags(getattr(env, "LOG_KEYS", None) or getattr(getattr(env, "base", None), "LOG_KEYS", ()))
    plot_training_curves(scal, fig, tags=[t for t in HOI_CURVE_TAGS + declared if t in scal],
                         title=f"HOI stage {stage}, {v.name} ({cfg.profile}, {src} data)")
    finish_work(work, final)
    del runner
    log.info("HOI stage %d (%s): %d iterations in %.1f s (%.0f env-steps/s) -> %s, %s", stage, v.name, iters, wall,
             steps / wall if wall > 0 else 0.0, final, fig)
