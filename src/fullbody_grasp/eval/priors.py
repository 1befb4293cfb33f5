"""Skill of the frozen priors (stage ``evaluate_priors``, issue 13): the first rung of the ladder,
whether the priors can do what the hand-object policy will ask before any HOI training is spent.

Body prior (``body_skill``): rollouts of the frozen body prior (its actor's mean, one random latent
z ~ uniform on the hypersphere per world and episode) on *held-out* random targets (the training
distribution, ``prior_env.target_*``, drawn from another seed: ``run.seed + prior_eval.seed_offset``),
each target held ``prior_eval.target_hold_s``; the root and wrist errors are read at the end of
each hold (3D distances, as r_xi^b): median, 90th percentile, fractions within
``prior_eval.within_m``; beside them the same statistics of the distance when each target was
drawn (what a prior that stands still would score). Fall rate: episodes ended by a fall (or the
NaN guard) / episodes.

Hand prior (``hand_style`` and ``grasp_probe``), on the held-out split ``prior_eval.heldout_split``:
* style: the frozen discriminator's D = sigmoid(logit) on reference transition pairs of the held-out
  clips vs on pairs of the prior's own rollouts (reference-state starts from those clips, random z);
  a prior whose motion the discriminator cannot tell from the data scores alike on both;
* grasp-closure probe: the detached hand, open (all hinges 0), with the object pinned where a
  held-out hand-object reference puts it relative to the wrist (``references_from_clips``: the
  reference hand pose's wrist in the object frame), one random latent per world; the fraction of
  latents whose rollout of ``prior_eval.grasp_seconds`` ends with >= ``prior_eval.grasp_min_contacts``
  finger bodies touching the object, beside the same fraction for the open hand held still
  (zero residual action: what contact the placement alone gives).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from ..log import get_logger
from ..rl.ase_losses import sample_latents
from ..humanoid.mapping import PoseMapping
from ..sim.builder import build_template, find_mjcf
from ..tasks.rotations import quat_conj, quat_mul, quat_rotate
from ..data.preprocess_io import load_clips

log = get_logger("eval.priors")


def _stats(d: torch.Tensor, within: list) -> dict:
    d = d.double()
    if d.numel() == 0:
        return {"n": 0, "median_m": None, "p90_m": None, **{f"within_{int(round(w * 100))}cm": None for w in within}}
    return {"n": int(d.numel()), "median_m": float(d.median()), "p90_m": float(torch.quantile(d, 0.9)),
            **{f"within_{int(round(w * 100))}cm": float((d <= w).double().mean()) for w in within}}


def heldout_cfg(cfg):
    """The config the evaluation builds its envs with: the held-out seed and, for the body prior,
    targets held a fixed ``prior_eval.target_hold_s``."""
    pe, ev = cfg.prior_env, cfg.prior_eval
    return dataclasses.replace(
        cfg, run=dataclasses.replace(cfg.run, seed=int(cfg.run.seed) + int(ev.seed_offset)),
        prior_env=dataclasses.replace(pe, target_source="random", target_resample_min_s=ev.target_hold_s,
                                      target_resample_max_s=ev.target_hold_s))


@torch.no_grad()
def body_skill(env, prior, seconds: float, within: list, seed: int) -> tuple[dict, dict]:
    """(metrics, raw arrays for the figure) of the body prior on ``env`` (a ``BodyPriorEnv`` built
    with ``heldout_cfg``)."""
    W, dev = env.num_envs, env.device
    gen = torch.Generator(device=dev).manual_seed(int(seed))
    z = sample_latents(W, prior.latent_dim, dev, gen)
    hold = env.resample_steps[0]
    b, w = env.bspec.root, env.bspec.wrist
    root_err, wrist_err, root_d0, wrist_d0 = [], [], [], []
    falls = ends = 0
    for _ in range(max(1, int(round(seconds * env.cfg_full.sim.policy_hz)))):
        s = env.scene.state()
        tr, tw, timer = env.target_root.clone(), env.target_wrist.clone(), env.target_timer.clone()
        fresh = timer == hold - 1
        root_d0.append((s["body_pos"][fresh, b] - tr[fresh]).norm(dim=-1))
        wrist_d0.append((s["body_pos"][fresh, w] - tw[fresh]).norm(dim=-1))
        _, _, dones, ex = env.step(prior.decode(env.get_observations()["policy"], z))
        done = dones.bool()
        s = env.scene.state()
        end = (timer == 0) & ~done           # the hold's last step (reset worlds excluded)
        root_err.append((s["body_pos"][end, b] - tr[end]).norm(dim=-1))
        wrist_err.append((s["body_pos"][end, w] - tw[end]).norm(dim=-1))
        fell = done & ~ex["time_outs"]
        falls += int(fell.sum())
        ends += int(done.sum())
        if bool(done.any()):
            z = torch.where(done[:, None], sample_latents(W, prior.latent_dim, dev, gen), z)
    running = W                               # episodes still running at the end count as episodes
    cat = lambda xs: torch.cat(xs).cpu()  # noqa: E731
    re, we, r0, w0 = cat(root_err), cat(wrist_err), cat(root_d0), cat(wrist_d0)
    m = {"root_error": _stats(re, within), "wrist_error": _stats(we, within),
         "root_distance_at_draw": _stats(r0, within), "wrist_distance_at_draw": _stats(w0, within),
         "fall_rate": falls / max(ends + running, 1), "falls": falls, "episodes": ends + running,
         "target_hold_s": hold / env.cfg_full.sim.policy_hz, "nan_resets": int(env.scene.nan_count)}
    return m, {"root_error": re.numpy(), "wrist_error": we.numpy(), "root_d0": r0.numpy(), "wrist_d0": w0.numpy()}


@torch.no_grad()
def rollout_disc_pairs(env, prior, steps: int, seed: int, action_std: float = 0.0) -> torch.Tensor:
    """(steps * W, D) discriminator pairs of the prior's mean action under random latents (resampled
    where an episode ends), from the env's current (reference-state) starts. ``action_std`` > 0 adds
    Gaussian noise of that std to every action (what training rolls out: the actor's constant std),
    from its own generator, so the latents are the same draws either way."""
    W, dev = env.num_envs, env.device
    gen = torch.Generator(device=dev).manual_seed(int(seed))
    noise = torch.Generator(device=dev).manual_seed(int(seed) + 7919)
    z = sample_latents(W, prior.latent_dim, dev, gen)
    pairs = []
    for _ in range(int(steps)):
        a = prior.decode(env.get_observations()["policy"], z)
        if action_std > 0:
            a = a + float(action_std) * torch.randn(a.shape, generator=noise, device=dev, dtype=a.dtype)
        _, _, dones, ex = env.step(a)
        pairs.append(ex["ase"]["disc_obs"].clone())
        if bool(dones.any()):
            z = torch.where(dones.bool()[:, None], sample_latents(W, prior.latent_dim, dev, gen), z)
    return torch.cat(pairs)


@torch.no_grad()
def hand_style(env, prior, disc, steps: int, seed: int) -> tuple[dict, dict]:
    """Discriminator D on held-out reference pairs vs the prior's own rollout pairs."""
    pol = rollout_disc_pairs(env, prior, steps, seed)   # env: freshly built, worlds on held-out reference states
    ref = env.sample_demo_pairs(pol.shape[0])
    d_ref = torch.sigmoid(disc.net.disc_logits(ref)).cpu()
    d_pol = torch.sigmoid(disc.net.disc_logits(pol)).cpu()
    m = {"disc_reference_mean": float(d_ref.mean()), "disc_rollout_mean": float(d_pol.mean()),
         "disc_gap": float(d_ref.mean() - d_pol.mean()), "pairs": int(pol.shape[0]),
         "reference_segments": len(env.motion.names)}
    return m, {"d_ref": d_ref.numpy(), "d_pol": d_pol.numpy()}


def wrist_object_offsets(cfg, humanoid_dir: Path, object_dir: Path, clips, device,
                         hand_dof_names: list | None = None):
    """(N, 7) object poses in the simulator wrist frame (xyz + xyzw) of every hand-object reference
    of ``clips`` (one object), through the full humanoid's mapping and FK. With ``hand_dof_names``
    (the hand scene's ``dof_names``) also (N, len(hand_dof_names)) the hinge angles of each
    reference's own (refined) grasp pose in that order: ``(offsets, poses)``."""
    from ..tasks.envs.hoi_refs import references_from_clips  # lazy: pulls rsl_rl only when called
    from ..tasks.envs.kinematics import ChainFK
    from ..tasks.envs.motion_lib import hinge_columns

    hum = Path(humanoid_dir)
    # the full humanoid's names from its template world (no finalized model, no solver: no warp kernel runs,
    # so a GPU machine compiles no CPU modules for it)
    _, info = build_template(cfg, hum, object_dir, hand_only=False)
    dof_names, body_names = list(info.act_dof_names), list(info.body_names)
    fk = ChainFK(find_mjcf(hum), dof_names, body_names)
    wrist = cfg.sim.hand_root_body
    hand_names = [body_names[info.humanoid_bodies.index(b)] for b in info.hand_bodies]
    hand = [wrist] + [n for n in hand_names if n != wrist]
    mapping = PoseMapping.from_summary(hum)
    refs = references_from_clips(clips, mapping, fk, dof_names, hand, [0.0, 0.0, 0.0],
                                 cfg.sim.policy_hz, "cpu", cfg.run.seed)
    if hand_dof_names is not None:
        missing = [n for n in hand_dof_names if n not in dof_names]
        if missing:
            raise ValueError(f"hand DoF {missing[:3]} are not DoF of the humanoid in {hum}: rebuild the humanoid "
                             "(snakemake results/<profile>/humanoid)")
        cols = hinge_columns(mapping, fk.hinge_names(dof_names))
        hand_cols = [dof_names.index(n) for n in hand_dof_names]
        by_name = {c.name: c for c in clips}
    out, poses = [], []
    for c in range(refs.num_clips):
        if hand_dof_names is not None:
            clip = by_name[refs.names[c]]
            f = np.asarray(clip.ref_frames, np.int64)
            q = mapping.smplx_to_qpos(clip.global_orient[f], clip.body_pose[f], clip.ref_right_hand_pose,
                                      clip.transl[f], quat_order="xyzw")[:, cols][:, hand_cols]
        for r in range(int(refs.n_refs[c])):
            xw, qw = refs.ref_x[c, r, 0], refs.ref_q[c, r, 0]       # wrist in the object frame
            q_ow = quat_conj(qw)                                    # object in the wrist frame
            out.append(torch.cat([-quat_rotate(q_ow, xw), q_ow]))
            if hand_dof_names is not None:
                poses.append(torch.as_tensor(np.asarray(q[r], np.float32)))
    off = torch.stack(out).to(device)
    return off if hand_dof_names is None else (off, torch.stack(poses).to(device))


class _ReferencePose:
    """The grasp probe's ceiling: PD targets at each world's reference grasp pose (its fingers; the
    wrist held where the probe starts it, since the object is placed in the wrist's frame)."""

    def __init__(self, scene, poses: torch.Tensor, latent_dim: int, wrist_body: str):
        self.scene, self.poses, self.latent_dim = scene, poses, latent_dim
        # DoF names are "<joint>_x_<joint>_y_<joint>_z:<k>" (humanoid.build): the wrist's start with its body's name
        self.wrist = torch.tensor([n.split(":")[0].startswith(f"{wrist_body}_") for n in scene.dof_names],
                                  device=poses.device)
        if not bool(self.wrist.any()):
            raise ValueError(f"grasp_probe: no DoF of the wrist body {wrist_body!r} among {scene.dof_names[:3]}...: "
                             "check sim.hand_root_body")

    def decode(self, phi, z):
        th = self.scene.state()["joint_q"]
        tgt = torch.where(self.wrist, torch.zeros_like(th), self.poses)
        return (tgt - th) / self.scene.k_s      # theta_hat = theta + k_s a = the target (sim.pd)


@torch.no_grad()
def grasp_probe(env, prior, offsets: torch.Tensor, seconds: float, min_contacts: int, threshold: float,
                seed: int, reference_poses: torch.Tensor | None = None) -> tuple[dict, dict]:
    """The grasp-closure probe on a hand-only ``HandPriorEnv`` whose scene holds the references' object.
    With ``reference_poses`` (one hinge vector per offset, the scene's DoF order) a third rollout drives
    every world's fingers to its reference's own grasp pose (``closure_rate_reference_pose``): what a
    prior that reproduces the references' grasps exactly would score under this probe."""
    sc, W, dev = env.scene, env.num_envs, env.device
    gen = torch.Generator(device=dev).manual_seed(int(seed))
    wrist = env.cfg_full.sim.hand_root_body
    fingers = torch.tensor([i for i, n in enumerate(sc.hand_body_names) if n != wrist], device=dev)
    steps = max(1, int(round(seconds * env.cfg_full.sim.policy_hz)))
    pick = torch.arange(W, device=dev) % offsets.shape[0]
    off = offsets[pick]
    modes = {"prior": prior, "open_hand": None}
    if reference_poses is not None:
        if reference_poses.shape != (offsets.shape[0], sc.num_actions):
            raise ValueError(f"grasp_probe: reference_poses {tuple(reference_poses.shape)}, expected "
                             f"({offsets.shape[0]}, {sc.num_actions}): one hand pose per offset")
        modes["reference_pose"] = _ReferencePose(sc, reference_poses.to(dev)[pick], prior.latent_dim, wrist)
    result = {}
    for mode, driver in modes.items():
        q0 = torch.zeros(W, sc.num_actions, device=dev)
        sc.reset(None, joint_q=q0, joint_qd=q0, table_pose=env.park_table_pose)
        s = sc.state()
        wp, wq = s["body_pos"][:, env.spec.wrist], s["body_quat"][:, env.spec.wrist]
        obj = torch.cat([wp + quat_rotate(wq, off[:, :3]), quat_mul(wq, off[:, 3:])], -1)
        sc.reset(None, joint_q=q0, joint_qd=q0, object_pose=obj, table_pose=env.park_table_pose)
        s = sc.state()
        pp, pq = s["body_pos"].clone(), s["body_quat"].clone()
        z = sample_latents(W, prior.latent_dim, dev, gen)
        for _ in range(steps):
            phi, _ = env.features(s["body_pos"], s["body_quat"], pp, pq)
            a = driver.decode(phi, z) if driver is not None else torch.zeros(W, sc.num_actions, device=dev)
            pp, pq = s["body_pos"].clone(), s["body_quat"].clone()
            sc.step(a)
            s = sc.state()
        n = (s["contact_hand_object"][:, fingers].norm(dim=-1) > threshold).sum(-1).cpu()
        result[mode] = n
    m = {"closure_rate": float((result["prior"] >= min_contacts).double().mean()),
         "closure_rate_open_hand": float((result["open_hand"] >= min_contacts).double().mean()),
         "mean_finger_contacts": float(result["prior"].double().mean()),
         "mean_finger_contacts_open_hand": float(result["open_hand"].double().mean()),
         "latents": W, "references": int(offsets.shape[0]), "min_contacts": int(min_contacts), "seconds": seconds}
    raw = {"contacts": result["prior"].numpy(), "contacts_open": result["open_hand"].numpy()}
    if "reference_pose" in result:
        m["closure_rate_reference_pose"] = float((result["reference_pose"] >= min_contacts).double().mean())
        m["mean_finger_contacts_reference_pose"] = float(result["reference_pose"].double().mean())
        raw["contacts_reference_pose"] = result["reference_pose"].numpy()
    env.reset_worlds()
    return m, raw


def plot_prior_skill(body_raw: dict, hand_raw: dict, out: Path, title: str, within: list) -> Path:
    """reports/<p>/figures/eval/priors.png: body target errors (CDF, with the distances at draw),
    hand discriminator scores (reference vs rollout), grasp-probe finger-contact counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
    for key, lab, ls in (("root_error", "root error", "-"), ("wrist_error", "wrist error", "-"),
                         ("root_d0", "root dist. at draw", ":"), ("wrist_d0", "wrist dist. at draw", ":")):
        v = np.sort(np.asarray(body_raw.get(key, []), float))
        if v.size:
            ax[0].plot(v, np.arange(1, v.size + 1) / v.size, ls, label=lab)
    for w in within:
        ax[0].axvline(w, color="grey", lw=0.6)
    ax[0].set(xlabel="distance to target (m)", ylabel="fraction of targets", title="body prior: held-out targets")
    ax[0].legend(fontsize=7)
    bins = np.linspace(0, 1, 21)
    ax[1].hist(hand_raw.get("d_ref", []), bins, alpha=0.6, label="held-out reference", density=True)
    ax[1].hist(hand_raw.get("d_pol", []), bins, alpha=0.6, label="prior rollouts", density=True)
    ax[1].set(xlabel="discriminator D", title="hand prior: style")
    ax[1].legend(fontsize=7)
    cb = np.arange(-0.5, 16.5, 1)
    ax[2].hist(hand_raw.get("contacts", []), cb, alpha=0.6, label="prior (random z)")
    ax[2].hist(hand_raw.get("contacts_open", []), cb, alpha=0.6, label="open hand held")
    if len(hand_raw.get("contacts_reference_pose", [])):
        ax[2].hist(hand_raw["contacts_reference_pose"], cb, histtype="step", color="k", label="reference grasp pose")
    ax[2].set(xlabel="finger bodies touching the object", ylabel="latents", title="hand prior: grasp probe")
    ax[2].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out


def _inputs(res: Path, prior_dirs: dict) -> tuple:
    hum, pre, objs = res / "humanoid", res / "preprocessed", res / "objects"
    need = [(hum, "build_humanoid"), (pre, "preprocess"), (objs, "prepare_objects")]
    need += [(d, f"train_{k}_prior") for k, d in prior_dirs.items()]
    for d, st in need:
        if not Path(d).is_dir():
            raise FileNotFoundError(f"{d} missing; run the {st} stage first (snakemake {d})")
    return hum, pre, objs


def evaluate_body(cfg, results_dir: Path, device: str, prior_dir: Path | None = None) -> tuple[dict, dict]:
    """(metrics, raw) of the body prior in ``prior_dir`` (default ``results/<p>/priors/body``; a
    training work folder also works: the campaign evaluates it between GPU calls)."""
    # lazy: pulls rsl_rl only when called
    from ..compose.hierarchical_hoi import check_prior_dims, load_frozen_prior, pick_object_dir
    from ..tasks.envs import build_prior_env

    res = Path(results_dir)
    prior_dir = Path(prior_dir) if prior_dir is not None else res / "priors" / "body"
    hum, pre, objs = _inputs(res, {"body": prior_dir})
    ev, c2 = cfg.prior_eval, heldout_cfg(cfg)
    bi, body, _ = load_frozen_prior(prior_dir, cfg.body_prior, torch.device(device))
    benv = build_prior_env("body", c2, hum, pick_object_dir(objs), pre, device, ev.num_envs)
    check_prior_dims("body", bi, benv, prior_dir)
    bm, braw = body_skill(benv, body, ev.body_seconds, list(ev.within_m), c2.run.seed)
    del benv
    return bm, braw


def evaluate_hand(cfg, results_dir: Path, device: str, prior_dir: Path | None = None) -> tuple[dict, dict]:
    """(metrics {"style", "grasp", "heldout_split"}, raw) of the hand prior in ``prior_dir``
    (default ``results/<p>/priors/hand``)."""
    # lazy: pulls rsl_rl only when called
    from ..compose.hierarchical_hoi import check_prior_dims, load_frozen_prior, train_objects
    from ..tasks.envs import build_prior_env

    res = Path(results_dir)
    prior_dir = Path(prior_dir) if prior_dir is not None else res / "priors" / "hand"
    hum, pre, objs = _inputs(res, {"hand": prior_dir})
    ev, c2 = cfg.prior_eval, heldout_cfg(cfg)
    seed, dev = c2.run.seed, torch.device(device)
    hi, hand, hdisc = load_frozen_prior(prior_dir, cfg.hand_prior, dev)
    clips = load_clips(pre, ev.heldout_split)
    if not clips:
        raise ValueError(f"{pre}/{ev.heldout_split}.npz holds no clips (prior_eval.heldout_split); rerun preprocess")
    obj = sorted(train_objects(clips).items(), key=lambda kv: (-kv[1], kv[0]))[0][0]   # most clips, then name
    hclips = [c for c in clips if c.object_name == obj]
    obj_dir = objs / obj
    if not (obj_dir / "info.json").is_file():
        raise FileNotFoundError(f"{obj_dir}/info.json missing: run the prepare_objects stage")
    henv = build_prior_env("hand", c2, hum, obj_dir, pre, device, ev.num_envs, split=ev.heldout_split)
    check_prior_dims("hand", hi, henv, prior_dir)
    sm, sraw = hand_style(henv, hand, hdisc, ev.style_steps, seed)
    offsets, poses = wrist_object_offsets(c2, hum, obj_dir, hclips, dev, hand_dof_names=list(henv.scene.dof_names))
    gm, graw = grasp_probe(henv, hand, offsets, ev.grasp_seconds, ev.grasp_min_contacts,
                           cfg.hoi.reward.contact_force_threshold, seed + 1, reference_poses=poses)
    gm["object"] = obj
    del henv
    return {"style": sm, "grasp": gm, "heldout_split": ev.heldout_split}, {**sraw, **graw}


def evaluate_priors(cfg, results_dir: Path, device: str) -> tuple[dict, dict, dict]:
    """(metrics, body raw, hand raw) of the trained body and hand priors under ``results_dir``."""
    from ..compose.hierarchical_hoi import data_source  # lazy: pulls rsl_rl only when called

    res = Path(results_dir)
    _inputs(res, {"body": res / "priors" / "body", "hand": res / "priors" / "hand"})
    bm, braw = evaluate_body(cfg, res, device)
    hm, hraw = evaluate_hand(cfg, res, device)
    metrics = {"profile": cfg.profile, "data_source": data_source(res / "preprocessed"),
               "heldout_seed": heldout_cfg(cfg).run.seed, "body": bm, "hand": hm}
    return metrics, braw, hraw
