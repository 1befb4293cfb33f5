"""Shared body of the three prior-training stages (train_hand_prior, train_body_prior,
train_fullbody_prior): build the env from the pipeline's outputs, train ASE with rsl-rl, resume
after a kill, write the outputs and the training-curve figure.

Resume: training runs in ``results/<p>/priors/.<kind>.work/`` (checkpoints ``model_<it>.pt``,
``config.yaml``, tensorboard events), which survives a kill; a restart with the same resolved
config continues from its last checkpoint (a changed config starts over). On success the folder
becomes ``results/<p>/priors/<kind>/`` plus ``env.json`` (the interfaces the hand-object policy
needs to drive the frozen prior), ``summary.json`` (final ASE statistics, env-steps/s) and
``provenance.json``; the figure goes to ``reports/<p>/figures/train_<kind>_prior.png``.
"""
import json
import shutil
import time
from pathlib import Path

CURVE_TAGS = ["Loss/style_reward", "Loss/encoder_reward", "Loss/disc_acc_demo", "Loss/disc_acc_policy",
              "Loss/grad_penalty", "Loss/disc_loss", "Loss/enc_loss", "Loss/diversity",
              "Train/mean_reward", "Train/mean_episode_length", "Episode_Reward/body/r_xi", "Loss/value"]


def _source(folder: Path) -> str:
    p = folder / "provenance.json"
    return json.loads(p.read_text()).get("data_source", "unknown") if p.is_file() else "unknown"


def pick_object_dir(objects: Path) -> Path:
    """Any prepared object (the priors park and pin it); the first in name order."""
    cands = sorted(p.parent for p in Path(objects).glob("*/info.json"))
    if not cands:
        raise FileNotFoundError(f"{objects}: no prepared object (*/info.json); run the prepare_objects stage "
                                "first (snakemake results/<profile>/objects)")
    return cands[0]


def _scalar_lists(log_dir: Path) -> dict:
    from fullbody_grasp.report.figures import read_scalars

    try:
        return {k: (list(map(int, s)), list(map(float, v))) for k, (s, v) in read_scalars(log_dir).items()}
    except FileNotFoundError:
        return {}


def run_prior_stage(name: str, kind: str, argv=None) -> None:
    import torch
    import yaml

    from fullbody_grasp.config import to_dict
    from fullbody_grasp.log import get_logger
    from fullbody_grasp.pipeline.stage import parse_stage_args, provenance, reports_dir, results_dir, write_json
    from fullbody_grasp.report.figures import plot_training_curves, read_scalars
    from fullbody_grasp.rl.train import latest_checkpoint, train_ase
    from fullbody_grasp.tasks.envs import build_prior_env
    from fullbody_grasp.tasks.envs.base import check_device

    log = get_logger(name)
    args, cfg = parse_stage_args(name, argv)
    device = check_device(cfg.run.device)
    if device == "cpu":
        torch.set_num_threads(1)
    torch.manual_seed(cfg.run.seed)
    p = {"hand": cfg.hand_prior, "body": cfg.body_prior, "fullbody": cfg.fullbody_prior}[kind]
    res = results_dir(cfg)
    hum, pre = res / "humanoid", res / "preprocessed"
    for d, stage in ((hum, "build_humanoid"), (pre, "preprocess"), (res / "objects", "prepare_objects")):
        if not d.is_dir():
            raise FileNotFoundError(f"{d} missing; run the {stage} stage first (snakemake {d})")
    final = res / "priors" / kind
    work = res / "priors" / f".{kind}.work"
    resolved = to_dict(cfg)
    if (work / "config.yaml").is_file() and yaml.safe_load((work / "config.yaml").read_text()) != resolved:
        log.warning("%s holds a run with another config: starting over", work)
        shutil.rmtree(work)
    if latest_checkpoint(work) is not None:
        log.info("resuming the interrupted run in %s", work)

    env = build_prior_env(kind, cfg, hum, pick_object_dir(res / "objects"), pre, device, p.num_envs)
    t0 = time.time()
    ckpt = latest_checkpoint(work)
    start = 0 if ckpt is None else torch.load(ckpt, map_location="cpu", weights_only=False)["iter"] + 1
    runner = train_ase(env, p, work, device=device, resolved_config=resolved)
    wall = time.time() - t0
    iters = max(p.max_iterations - start, 0)
    steps = iters * p.num_envs * p.ppo.num_steps_per_env
    sc = _scalar_lists(work)

    def last(tag):
        return sc[tag][1][-1] if tag in sc and sc[tag][1] else None

    write_json(work / "env.json", {
        "kind": kind, "num_obs": int(env.obs_buf.shape[-1]), "num_actions": env.num_actions,
        "disc_obs_dim": env.disc_obs_dim, "enc_cond_dim": env.enc_cond_dim, "latent_dim": p.latent_dim,
        "dof_names": [env.scene.dof_names[i] for i in getattr(env, "act_idx", range(env.num_actions))],
        "body_names": env.scene.body_names, "hand_only": env.scene.hand_only,
        "reference_segments": len(env.motion.names), "reference_frames": env.motion.num_frames})
    write_json(work / "summary.json", {
        "iterations": p.max_iterations, "iterations_this_run": iters, "resumed_from": start,
        "num_envs": p.num_envs, "device": device, "wall_s": wall,
        "env_steps_per_s": steps / wall if wall > 0 and iters else None,
        "final": {t: last(t) for t in CURVE_TAGS if last(t) is not None},
        "nan_resets": env.scene.nan_count, "overflow_worlds": env.scene.check_overflow(),
        "checkpoint": latest_checkpoint(work).name if latest_checkpoint(work) else None})
    write_json(work / "provenance.json", provenance(cfg, name, _source(pre), prior=kind))
    fig = reports_dir(cfg) / "figures" / f"train_{kind}_prior.png"
    scal = read_scalars(work)
    plot_training_curves(scal, fig, tags=[t for t in CURVE_TAGS if t in scal],
                         title=f"{kind} prior ({cfg.profile}, {_source(pre)} data)")
    if final.exists():
        shutil.rmtree(final)
    work.rename(final)
    del runner
    log.info("%s prior: %d iterations in %.1f s (%.0f env-steps/s) -> %s, %s", kind, iters, wall,
             steps / wall if wall > 0 else 0.0, final, fig)
