"""Shared body of the two hand-object policy stages (train_hoi_stage1, train_hoi_stage2), one
concrete stage per ablation variant (``--variant``): build the HOI env over the frozen priors
(``tasks.envs.hoi_env.build_hoi_env``), train HOIPPO (``rl.hoi.train_hoi``), resume after a kill,
write the outputs and the curves.

Stage 1: object pinned (variant.two_stage) or free (one-stage variants), ``stage_iterations(1)``
iterations from scratch. Stage 2: object free, initialised from stage 1's ``policy.pt``.

Resume: training runs in ``results/<p>/hoi/<v>/.stage<k>.work/`` (checkpoints, config.yaml,
tensorboard events), which survives a kill; a restart with the same resolved config continues from
its last checkpoint (another config, or for stage 2 another stage-1 policy, starts over). On success the folder becomes
``results/<p>/hoi/<v>/stage<k>/`` (only the last ``model_<it>.pt`` kept) plus ``policy.pt`` (its
actor and critic), ``env.json``
(``rl.hoi.load_hoi_policy``), ``summary.json`` (env-steps/s, final reward terms, grasp/contact
statistics) and ``provenance.json``; the figure goes to
``reports/<p>/figures/train_hoi_stage<k>_<v>.png``.
"""
import json
import shutil
import time
from pathlib import Path

CURVE_TAGS = ["HOI/r_T", "HOI/r_S", "HOI/r_HO", "HOI/r_x", "HOI/r_theta", "HOI/r_c_mask", "HOI/r_c_force",
              "HOI/r_c_tab", "HOI/r_xi", "HOI/r_reg", "HOI/contact_ratio", "HOI/held_raised", "HOI/eta",
              "HOI/targets_reached", "Loss/target_guidance", "Train/mean_episode_length"]
FINAL_TAGS = CURVE_TAGS + ["HOI/r_S_body", "HOI/r_S_hand", "HOI/hand_object_contact", "HOI/fell",
                           "HOI/dropped", "HOI/terminated", "Train/mean_reward", "Loss/value"]


def _source(folder: Path) -> str:
    p = folder / "provenance.json"
    return json.loads(p.read_text()).get("data_source", "unknown") if p.is_file() else "unknown"


def _read(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def _file_id(path: Path) -> str:
    """Content hash of a checkpoint (a stage-2 run resumes only on the same stage-1 policy)."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _write_policy(checkpoint: Path, out: Path) -> None:
    """policy.pt: the actor and critic of ``checkpoint`` (what stage 2 starts from and
    ``load_hoi_policy`` reads), without the optimiser state."""
    import torch

    ck = torch.load(checkpoint, map_location="cpu", weights_only=False)
    torch.save({"actor_state_dict": ck["actor_state_dict"], "critic_state_dict": ck["critic_state_dict"],
                "iter": ck["iter"], "infos": {"source": checkpoint.name}}, out)


def run_hoi_stage(name: str, stage: int, argv=None) -> None:
    import torch
    import yaml

    from fullbody_grasp.config import to_dict
    from fullbody_grasp.log import get_logger
    from fullbody_grasp.pipeline.stage import parse_stage_args, provenance, reports_dir, results_dir, write_json
    from fullbody_grasp.report.figures import plot_training_curves, read_scalars
    from fullbody_grasp.rl.hoi import policy_env_json, stage_iterations, train_hoi
    from fullbody_grasp.rl.train import latest_checkpoint
    from fullbody_grasp.tasks.envs.base import check_device
    from fullbody_grasp.tasks.envs.hoi_env import build_hoi_env

    log = get_logger(name)
    args, cfg = parse_stage_args(name, argv, variants=True)
    device = check_device(cfg.run.device)
    if device == "cpu":
        torch.set_num_threads(1)
    torch.manual_seed(cfg.run.seed)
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
    if (work / "config.yaml").is_file() and yaml.safe_load((work / "config.yaml").read_text()) != resolved:
        log.warning("%s holds a run with another config: starting over", work)
        shutil.rmtree(work)
    init_id = _file_id(init) if init is not None else None
    if work.is_dir() and _read(work / "init.json").get("id") != init_id:
        log.warning("%s was started from another stage-1 policy: starting over", work)
        shutil.rmtree(work)
    if latest_checkpoint(work) is not None:
        log.info("resuming the interrupted run in %s", work)
    work.mkdir(parents=True, exist_ok=True)
    write_json(work / "init.json", {"init_checkpoint": str(init) if init is not None else None, "id": init_id})

    env = build_hoi_env(cfg, v, res, device, h.num_envs, stage)
    total = stage_iterations(h, stage)
    ckpt = latest_checkpoint(work)
    start = 0 if ckpt is None else torch.load(ckpt, map_location="cpu", weights_only=False)["iter"] + 1
    log.info("HOI stage %d, variant %s: object '%s' (%d clips), %s object, %d worlds, %d iterations",
             stage, v.name, env.meta["object"], len(env.meta["clips"]), "pinned" if env.meta["pinned"] else "free",
             h.num_envs, total)
    t0 = time.time()
    runner = train_hoi(env, h, work, total, device, resolved, init_checkpoint=init)
    wall = time.time() - t0
    iters = max(total - start, 0)
    steps = iters * h.num_envs * h.ppo.num_steps_per_env
    last_ck = latest_checkpoint(work)
    if last_ck is None:   # total < save interval and nothing saved: save the final weights
        runner.save(str(work / f"model_{total - 1}.pt"))
        last_ck = latest_checkpoint(work)
    elif int(torch.load(last_ck, map_location="cpu", weights_only=False)["iter"]) < total - 1:
        runner.save(str(work / f"model_{total - 1}.pt"))
        last_ck = latest_checkpoint(work)
    _write_policy(last_ck, work / "policy.pt")
    for f in work.glob("model_*.pt"):   # keep the last checkpoint only (policy.pt: its actor + critic)
        if f != last_ck:
            f.unlink()
    scal = read_scalars(work)

    def last(tag):
        return float(scal[tag][1][-1]) if tag in scal and len(scal[tag][1]) else None

    def first(tag):
        return float(scal[tag][1][0]) if tag in scal and len(scal[tag][1]) else None

    src = _source(res / "preprocessed")
    write_json(work / "env.json", policy_env_json(env, h, v, stage, last_ck.name, res))
    write_json(work / "summary.json", {
        "stage": stage, "variant": v.name, "object": env.meta["object"], "clips": len(env.meta["clips"]),
        "pinned": env.meta["pinned"], "iterations": total, "iterations_this_run": iters, "resumed_from": start,
        "initialised_from": str(init) if init is not None else None,
        "num_envs": h.num_envs, "device": device, "wall_s": wall,
        "env_steps_per_s": steps / wall if wall > 0 and iters else None,
        "first": {t: first(t) for t in FINAL_TAGS if first(t) is not None},
        "final": {t: last(t) for t in FINAL_TAGS if last(t) is not None},
        "final_grasp": {"contact_ratio": last("HOI/contact_ratio"), "hand_object_contact": last("HOI/hand_object_contact"),
                        "held_raised": last("HOI/held_raised"), "dropped": last("HOI/dropped")},
        "nan_resets": env.base.scene.nan_count, "overflow_worlds": env.base.scene.check_overflow(),
        "checkpoint": last_ck.name, "data_source": src})
    write_json(work / "provenance.json", provenance(cfg, name, src, variant=v.name, hoi_stage=stage))
    fig = reports_dir(cfg) / "figures" / f"train_hoi_stage{stage}_{v.name}.png"
    plot_training_curves(scal, fig, tags=[t for t in CURVE_TAGS if t in scal],
                         title=f"HOI stage {stage}, {v.name} ({cfg.profile}, {src} data)")
    if final.exists():
        shutil.rmtree(final)
    work.rename(final)
    del runner
    log.info("HOI stage %d (%s): %d iterations in %.1f s (%.0f env-steps/s) -> %s, %s", stage, v.name, iters, wall,
             steps / wall if wall > 0 else 0.0, final, fig)
