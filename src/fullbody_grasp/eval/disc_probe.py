"""What tells a prior's rollouts from its references, feature by feature (issue 22's campaign diagnostics).

    python -m fullbody_grasp.eval.disc_probe --store models/gpu/hand --results results/smoke \\
        --out reports/gpu/campaign/disc_probe_hand

The campaign's discriminator separates the hand prior's rollouts from its references almost perfectly
(policy-D accuracy 1.0 from the first iterations on), so its style reward says little. This probe runs
the stored prior (its mean action, random latents) in the prior's own env on the training references,
collects the discriminator's input pairs (phi^D(s), phi^D(s')) of the rollout and as many reference
pairs, and ranks the input dimensions by the standardised mean difference
d = (mean_rollout - mean_reference) / sqrt((var_rollout + var_reference) / 2). A dimension whose
references never vary (std 0) while the rollout does is one the discriminator can always use.
It then rolls the same prior out once more with training's exploration noise on every action
(Gaussian, the actor's constant std ``<stage>_prior.ppo.init_std``; ``--action-std``) and reports the
discriminator's output and accuracy on both rollouts: what training's policy-D accuracy measures is the
noisy one, what the prior does when it is used (its mean action) is the other.
Writes ``<out>.json`` (everything) and ``<out>.md`` (the table), each naming the checkpoint, its
iteration, the data and the device.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from ..rl.style import style_reward
from .priors import rollout_disc_pairs

REFERENCE_STILL_STD = 1e-3   # a reference dimension with a smaller std counts as one the references never move


def _rotation_names(body: list, joints, prefix: str = "") -> list[str]:
    js = [body[i] for i in joints.tolist()]
    return [f"{prefix}th[{j}].{c}" for j in js for c in range(6)] + [f"{prefix}thdot[{j}].{c}" for j in js for c in range(6)]


def feature_names(env) -> list[str]:
    """Names of the discriminator pair's dimensions (s then s') of a hand, body or full-body prior env
    (``tasks.envs.observations``: hand phi_h^D = rotations, rates, wrist-relative fingertips; body
    phi_b^D = parent-relative rotations, rates, root-relative key joints, root height, root velocity;
    the full-body prior appends the hand's, as ``hand_*``)."""
    body = env.scene.body_names
    if hasattr(env, "bspec"):
        b = env.bspec
        per = _rotation_names(body, b.joints) + [f"key[{body[k]}].{c}" for k in b.keys.tolist() for c in "xyz"] + \
            ["h_root"] + [f"v_root.{c}" for c in "xyz"]
        if getattr(env, "hspec", None) is not None:
            h = env.hspec
            per += _rotation_names(body, h.joints, "hand_") + [f"tip[{body[k]}].{c}" for k in h.tips.tolist() for c in "xyz"]
    else:
        h = env.spec
        per = _rotation_names(body, h.joints) + [f"tip[{body[k]}].{c}" for k in h.tips.tolist() for c in "xyz"]
    names = [f"s {n}" for n in per] + [f"s' {n}" for n in per]
    if len(names) != env.disc_obs_dim:
        raise ValueError(f"{type(env).__name__}: {len(names)} feature names for a {env.disc_obs_dim}-dimensional "
                         "discriminator input; update eval.disc_probe.feature_names with the env's features")
    return names


def group_of(name: str) -> str:
    """``s' th[right_thumb1].0`` -> ``th``."""
    return name.split(" ", 1)[1].split("[", 1)[0].split(".", 1)[0]


def separation(rollout: torch.Tensor, reference: torch.Tensor, names: list[str], top: int = 25) -> dict:
    """Per-dimension statistics of rollout vs reference pairs (N, D): the ``top`` dimensions by |d|,
    per feature group the median |d| and the median std ratio (rollout / reference), and the reference
    dimensions that never move (std < ``REFERENCE_STILL_STD``) while the rollout's do."""
    mp, mr = rollout.mean(0), reference.mean(0)
    sp, sr = rollout.std(0), reference.std(0)
    d = (mp - mr) / torch.sqrt(0.5 * (sp ** 2 + sr ** 2) + 1e-12)
    order = torch.argsort(d.abs(), descending=True).tolist()
    row = lambda i: {"feature": names[i], "d": float(d[i]), "mean_rollout": float(mp[i]),  # noqa: E731
                     "mean_reference": float(mr[i]), "std_rollout": float(sp[i]), "std_reference": float(sr[i])}
    groups = {}
    for g in dict.fromkeys(group_of(n) for n in names):
        idx = torch.tensor([i for i, n in enumerate(names) if group_of(n) == g])
        groups[g] = {"dims": int(idx.numel()), "median_abs_d": float(d[idx].abs().median()),
                     "median_std_ratio": float(((sp[idx] + 1e-9) / (sr[idx] + 1e-9)).median())}
    still = [names[i] for i in range(len(names))
             if float(sr[i]) < REFERENCE_STILL_STD and float(sp[i]) >= REFERENCE_STILL_STD]
    return {"top": [row(i) for i in order[:top]], "groups": groups, "reference_still_rollout_moves": still,
            "dims": len(names)}


def _scores(disc, pairs: torch.Tensor, style_eps: float) -> dict:
    """D = sigmoid(logit) averaged, the share of pairs D calls reference (logit > 0), and the style
    reward averaged (``rl.style.style_reward``, before ASE's scale)."""
    logit = disc.net.disc_logits(pairs)
    return {"disc_mean": float(torch.sigmoid(logit).mean()), "called_reference": float((logit > 0).double().mean()),
            "style_reward": float(style_reward(logit, style_eps).mean())}


@torch.no_grad()
def probe(env, prior, disc, steps: int, seed: int, top: int = 25, action_std: float = 0.0,
          style_eps: float = 1e-4) -> dict:
    """The discriminator's mean output on rollout and reference pairs, and ``separation`` of the two;
    with ``action_std`` > 0 also under ``noisy``: the same prior rolled out again (fresh reference-state
    starts, the same latent draws) with Gaussian action noise of that std, as training rolls out."""
    names = feature_names(env)
    pol = rollout_disc_pairs(env, prior, steps, seed)
    ref = env.sample_demo_pairs(pol.shape[0])
    s_pol, s_ref = _scores(disc, pol, style_eps), _scores(disc, ref, style_eps)
    out = {"disc_rollout_mean": s_pol["disc_mean"], "disc_reference_mean": s_ref["disc_mean"], "pairs": int(pol.shape[0]),
           "scores": {"reference": s_ref, "rollout_mean_action": s_pol}, "action_std": float(action_std),
           **separation(pol.cpu(), ref.cpu(), names, top)}
    if action_std > 0:
        env.reset_worlds()
        noisy = rollout_disc_pairs(env, prior, steps, seed, action_std=action_std)
        sep = separation(noisy.cpu(), ref.cpu(), names, top)
        out["scores"]["rollout_with_noise"] = _scores(disc, noisy, style_eps)
        out["noisy"] = {"groups": sep["groups"], "top": sep["top"][:10]}
    return out


def markdown(rec: dict) -> str:
    lines = [f"# What separates the {rec['kind']} prior's rollouts from its references",
             "",
             f"Checkpoint `{rec['store']}` (iteration {rec['iteration']}, {rec['cumulative_env_steps']} env-steps); "
             f"references: the `{rec['split']}` split of `{rec['results']}`; the checkpoint was trained on: {rec['trained_on']}; "
             f"probe run: {rec['profile']} profile, {rec['num_envs']} worlds x {rec['steps']} steps on {rec['device']}, seed {rec['seed']}; "
             f"written by `python -m fullbody_grasp.eval.disc_probe`.",
             "",
             f"D(reference) {rec['disc_reference_mean']:.3f}, D(rollout) {rec['disc_rollout_mean']:.3f} over "
             f"{rec['pairs']} pairs each. d = (mean_rollout - mean_reference) / pooled std.",
             ""]
    sc = rec.get("scores") or {}
    if "rollout_with_noise" in sc:
        lab = {"reference": "reference pairs",
               "rollout_mean_action": "rollout, the prior's mean action (as it is used)",
               "rollout_with_noise": f"rollout, mean action + N(0, {rec['action_std']:g}^2) per action (as training rolls out)"}
        lines += ["What training's discriminator accuracy sees: the same prior, the same latent draws, with and without "
                  "training's exploration noise (the actor's constant std).", "",
                  "| pairs | D (mean) | share D calls reference (logit > 0) | style reward -log(1 - D) (mean, unscaled) |",
                  "|---|---|---|---|"]
        lines += [f"| {lab[k]} | {v['disc_mean']:.3f} | {v['called_reference']:.3f} | {v['style_reward']:.3f} |"
                  for k, v in sc.items() if k in lab]
        lines += [""]
    ng = (rec.get("noisy") or {}).get("groups", {})
    lines += ["| feature group | dims | median abs(d) | median std ratio (rollout / reference) |"
              + (" with noise: median abs(d) | with noise: median std ratio |" if ng else ""),
              "|---|---|---|---|" + ("---|---|" if ng else "")]
    lines += [f"| {g} | {v['dims']} | {v['median_abs_d']:.2f} | {v['median_std_ratio']:.2f} |"
              + (f" {ng[g]['median_abs_d']:.2f} | {ng[g]['median_std_ratio']:.2f} |" if g in ng else "")
              for g, v in rec["groups"].items()]
    lines += ["", f"Reference dimensions that never move (std < {REFERENCE_STILL_STD}) while the rollout's do: "
              f"{len(rec['reference_still_rollout_moves'])} of {rec['dims']}"
              + (f" (e.g. {', '.join(rec['reference_still_rollout_moves'][:6])})." if rec['reference_still_rollout_moves'] else "."),
              "", "| feature | d | mean rollout | mean reference | std rollout | std reference |", "|---|---|---|---|---|---|"]
    lines += [f"| `{r['feature']}` | {r['d']:+.2f} | {r['mean_rollout']:+.4f} | {r['mean_reference']:+.4f} | "
              f"{r['std_rollout']:.4f} | {r['std_reference']:.4f} |" for r in rec["top"]]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m fullbody_grasp.eval.disc_probe", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--store", required=True, help="a compact checkpoint folder (rl.compact), e.g. models/gpu/hand")
    ap.add_argument("--results", required=True, help="the results folder holding humanoid/, objects/, preprocessed/")
    ap.add_argument("--profile", default="gpu", help="config profile for the env (default gpu)")
    ap.add_argument("--split", default="train", help="reference clips (default train: what the discriminator saw)")
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--action-std", default="train",
                    help="std of the Gaussian action noise of the second rollout: 'train' (default) = the actor's "
                         "constant std in the config (<stage>_prior.ppo.init_std), a number, or 0 for no second rollout")
    ap.add_argument("--out", required=True, help="output path without suffix (.json and .md are written)")
    args = ap.parse_args(argv)
    import tempfile

    from ..compose.hierarchical_hoi import load_frozen_prior  # lazy: pulls rsl_rl only when called
    from ..config import load_config
    from ..rl.compact import import_frozen, read_meta
    from ..tasks.envs import build_prior_env

    store, res = Path(args.store), Path(args.results)
    meta = read_meta(store)
    kind = (meta.get("env") or {}).get("kind") or meta.get("stage")
    if kind not in ("hand", "body"):
        raise SystemExit(f"{store}/meta.json: a {kind!r} checkpoint; the probe runs hand and body priors")
    for sub in ("humanoid", "objects", "preprocessed"):
        if not (res / sub).is_dir():
            raise SystemExit(f"{res}/{sub} missing: build the data stages first "
                             f"(snakemake {res}/humanoid {res}/objects --cores 2)")
    cfg = load_config(args.profile, overrides=[f"run.device={args.device}"])
    section = getattr(cfg, f"{kind}_prior")
    try:
        action_std = float(section.ppo.init_std) if args.action_std == "train" else float(args.action_std)
    except ValueError:
        raise SystemExit(f"--action-std {args.action_std!r}: give 'train', a number (e.g. 0.055) or 0") from None
    if action_std < 0:
        raise SystemExit(f"--action-std {action_std}: a standard deviation is >= 0 (0 = no noisy rollout)")
    objs = sorted(p for p in (res / "objects").iterdir() if (p / "info.json").is_file())
    if not objs:
        raise SystemExit(f"{res}/objects holds no object with info.json: run the prepare_objects stage")
    with tempfile.TemporaryDirectory() as tmp:
        import_frozen(store, Path(tmp) / kind)
        _, prior, disc = load_frozen_prior(Path(tmp) / kind, section, torch.device(args.device))
    env = build_prior_env(kind, cfg, res / "humanoid", objs[0], res / "preprocessed", args.device, args.num_envs,
                          split=args.split)
    rec = {"kind": kind, "store": str(store), "iteration": int(meta["iteration"]),
           "cumulative_env_steps": (meta.get("cumulative") or {}).get("env_steps"), "results": str(res),
           "split": args.split, "trained_on": meta.get("data_note") or "(the checkpoint names no data)",
           "profile": args.profile, "num_envs": args.num_envs, "steps": args.steps, "seed": args.seed,
           "device": args.device, **probe(env, prior, disc, args.steps, args.seed, args.top, action_std,
                                             float(section.style_eps))}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps(rec, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(rec))
    print(markdown(rec))


if __name__ == "__main__":
    main()
