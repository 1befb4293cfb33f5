"""The builder of the HOI env (the pipeline's wiring): frozen priors, the humanoid, the train
objects' folders and clips, the scene (a different object per block of worlds), the references,
``HOIEnv`` and its ``HOIHierarchicalEnv``."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import torch


def _prior_dir(results: Path, kind: str) -> Path:
    d = Path(results) / "priors" / kind
    if not (d / "env.json").is_file():
        raise FileNotFoundError(f"{d}/env.json missing: train the {kind} prior first "
                                f"(snakemake {d}); the HOI policy drives it frozen")
    return d


def load_frozen_prior(prior_dir: Path, cfg_section, device):
    """(env.json dict, FrozenPrior, FrozenDiscriminator) of a trained prior folder; network sizes
    from its own ``config.yaml`` (the config it was trained with), else ``cfg_section``."""
    import yaml

    from ...rl.hierarchical import FrozenDiscriminator, FrozenPrior
    from ...rl.train import latest_checkpoint

    prior_dir = Path(prior_dir)
    info = json.loads((prior_dir / "env.json").read_text())
    ck = latest_checkpoint(prior_dir)
    if ck is None:
        raise FileNotFoundError(f"{prior_dir}: no model_<it>.pt checkpoint; retrain the {info.get('kind')} prior")
    ppo = cfg_section.ppo
    p = {"actor_hidden": ppo.actor_hidden_dims, "activation": ppo.activation, "obs_normalization": ppo.obs_normalization,
         **{f: getattr(cfg_section, f) for f in ("disc_hidden", "disc_normalize_input", "latent_dim")}}
    cy = prior_dir / "config.yaml"
    if cy.is_file():   # the prior's own trained config wins (a prior trained before the ppo section: flat keys)
        trained = yaml.safe_load(cy.read_text()) or {}
        sec = trained.get(f"{info['kind']}_prior") or trained.get("prior") or {}
        tp = sec.get("ppo") or {}
        flat = {"actor_hidden": tp.get("actor_hidden_dims", sec.get("actor_hidden")),
                "activation": tp.get("activation", sec.get("activation")),
                "obs_normalization": tp.get("obs_normalization", sec.get("obs_normalization")),
                **{k: sec.get(k) for k in ("disc_hidden", "disc_normalize_input", "latent_dim")}}
        p.update({k: v for k, v in flat.items() if v is not None})
    prior = FrozenPrior.from_checkpoint(ck, info["num_obs"], info["latent_dim"], info["num_actions"],
                                        p["actor_hidden"], p["activation"], p["obs_normalization"], map_location="cpu")
    disc = FrozenDiscriminator.from_checkpoint(ck, info["disc_obs_dim"], p["disc_hidden"], info["latent_dim"],
                                               info.get("enc_cond_dim", 0), p["disc_normalize_input"], "cpu")
    return info, prior.to(device), disc.to(device)


def train_objects(clips, wanted="") -> dict:
    """{object: number of clips} of the objects a run trains on, in scene order (sorted by name):
    every object of ``clips`` (the paper trains on all train objects), or only ``wanted`` (a name
    or a list of names; '' = all)."""
    counts: dict = {}
    for c in clips:
        counts[c.object_name] = counts.get(c.object_name, 0) + 1
    if not counts:
        raise ValueError("no train clips (rerun the preprocess stage)")
    want = [wanted] if isinstance(wanted, str) and wanted else list(wanted or [])
    missing = [w for w in want if w not in counts]
    if missing:
        raise ValueError(f"objects {missing} have no clip here (hoi.train_object / object_name); "
                         f"objects: {sorted(counts)}")
    return {o: counts[o] for o in sorted(want or counts)}


def build_hoi_env(cfg, variant, results_dir, device, num_envs: int, stage: int, *, split: str = "train",
                  object_name: Optional[str] = None, objects: Optional[list] = None, max_clips: Optional[int] = None,
                  seed: Optional[int] = None):
    """The HOI env of ``stage`` (1 or 2) for ``variant`` (a ``VariantConfig`` or a name; its flags
    decide the priors and the object): frozen priors from ``results_dir/priors/{body,hand}`` (or
    ``fullbody`` without decoupling), the humanoid, the object folders and the preprocessed clips of
    ``split`` for every object of the split (or ``object_name`` / ``objects`` / ``cfg.hoi.train_object``),
    one object per block of worlds (``sim.builder.object_blocks``). ``max_clips`` (default
    ``hoi.max_clips``, 0 = all) caps the clips per object. Stage 1 pins the object when
    ``variant.two_stage`` (else it is free in both stages).
    Returns the ``HierarchicalVecEnv`` (reward r_HO; ``.base`` is the ``HOIEnv``); ``env.meta["objects"]``
    = {object: clips used}."""
    from ...data.preprocess_io import load_clips
    from ...humanoid.mapping import PoseMapping
    from ...sim import Scene
    from ...sim.builder import find_mjcf
    from .hoi_env import HOIEnv, HOIHierarchicalEnv
    from .hoi_refs import references_from_clips
    from .kinematics import ChainFK

    if isinstance(variant, str):
        from ...config import load_config
        variant = load_config(cfg.profile, variant).variant
    res = Path(results_dir)
    hum, pre, objs = res / "humanoid", res / "preprocessed", res / "objects"
    for d, st in ((hum, "build_humanoid"), (pre, "preprocess"), (objs, "prepare_objects")):
        if not d.is_dir():
            raise FileNotFoundError(f"{d} missing; run the {st} stage first (snakemake {d})")
    dev = torch.device(device)
    if variant.decoupling:
        bi, body, db = load_frozen_prior(_prior_dir(res, "body"), cfg.body_prior, dev)
        hi, hand, dh = load_frozen_prior(_prior_dir(res, "hand"), cfg.hand_prior, dev)
        dof_order = list(bi["dof_names"]) + list(hi["dof_names"])
    else:
        bi, body, db = load_frozen_prior(_prior_dir(res, "fullbody"), cfg.fullbody_prior, dev)
        hand = dh = None
        dof_order = list(bi["dof_names"])
    clips = load_clips(pre, split)
    wanted = [object_name] if object_name else (objects or cfg.hoi.train_object)
    names = list(train_objects(clips, wanted))
    n = cfg.hoi.max_clips if max_clips is None else max_clips
    chosen = []
    for o in names:
        oc = [c for c in clips if c.object_name == o]
        chosen += oc[:n] if n else oc
    for o in names:
        if not (objs / o / "info.json").is_file():
            raise FileNotFoundError(f"{objs / o}/info.json missing: run the prepare_objects stage")
    scene = Scene(cfg, hum, [objs / o for o in names], num_envs, str(device))
    missing = [d for d in scene.dof_names if d not in dof_order]
    if missing or len(dof_order) != scene.num_actions:
        raise ValueError(f"the priors' dof_names do not match the humanoid's DoF (missing {missing[:4]}); "
                         "retrain the priors on this humanoid")
    cols = torch.tensor([scene.dof_names.index(d) for d in dof_order])
    mjcf = find_mjcf(hum)
    fk = ChainFK(mjcf, scene.dof_names, scene.body_names)
    mapping = PoseMapping.from_summary(hum)
    tj = objs / "table.json"
    top = json.loads(tj.read_text()).get("top_center_local", [0.0, 0.0, 0.0]) if tj.is_file() else [0.0, 0.0, 0.0]
    wrist = cfg.sim.hand_root_body
    hand_names = [wrist] + [nm for nm in scene.hand_body_names if nm != wrist]
    seed = cfg.run.seed if seed is None else seed
    from ...bodymodel.model import create_body_model
    from ..start_state import tpose_start_state
    from .kinematics import fingertip_offsets

    bm = res / "body_model"
    if not bm.is_dir():
        raise FileNotFoundError(f"{bm} missing: run the prepare_body_model stage (the T-pose starts need the body model)")
    model = create_body_model(bm, batch_size=1)
    ground = float(cfg.eval.ground_z_m)
    tips = list(cfg.prior_env.hand_tip_bodies)
    refs = references_from_clips(chosen, mapping, fk, scene.dof_names, hand_names, top, cfg.sim.policy_hz, dev, seed,
                                 object_names=names,
                                 start_state=lambda c: tpose_start_state(c, model, mapping, top, ground),
                                 tip_bodies=tips, tip_offsets=fingertip_offsets(mjcf, tips))
    pinned = object_pinned(variant, stage)
    c2 = _with_variant(cfg, variant)
    base = HOIEnv(c2, scene, refs, fk.parent_name, cols, pinned=pinned, decoupled=bool(variant.decoupling), seed=seed)
    dims = [("body prior obs", base.obs_prior_body.shape[-1] + 6, bi["num_obs"]),
            ("body disc", base.disc_b_dim, bi["disc_obs_dim"])]
    if variant.decoupling:   # hand prior: phi_h over the 16 hand joints incl. the wrist (issue 13)
        dims += [("hand prior obs", base.obs_prior_hand.shape[-1], hi["num_obs"]),
                 ("hand disc", base.disc_h_dim, hi["disc_obs_dim"])]
    for what, got, want in dims:
        if got != want:
            raise ValueError(f"{what}: the HOI env gives {got} features, the trained prior expects {want}; "
                             "retrain the priors with this humanoid/config")
    r = cfg.hoi.reward
    env = HOIHierarchicalEnv(base, body, hand, db, dh, r.w_task, r.w_style, r.style_eps)
    if cfg.hoi.batched_frozen_nets and hand is not None:   # issue-25 lever (rl.perf), off by default
        env.batch_frozen_nets()
    used = objects_with_clips(refs)
    env.meta = {"object": names[0] if len(names) == 1 else None, "objects": used, "clips": refs.names,
                "worlds_per_object": {o: int((scene.object_index == k).sum()) for k, o in enumerate(names)},
                "pinned": pinned, "decoupled": bool(variant.decoupling), "dof_order": dof_order,
                "latent_b": env.latent_b, "latent_h": env.latent_h,
                "num_obs": int(base.obs_policy.shape[-1]), "num_actions": env.num_actions}
    return env


def objects_with_clips(refs) -> dict:
    """{object: clips} the references hold (what a run's summary lists)."""
    co = refs.clip_object.tolist()
    return {o: co.count(k) for k, o in enumerate(refs.object_names)}


def object_pinned(variant, stage: int) -> bool:
    """The object is fixed to the table in stage 1 of the two-stage variants only (Sec. 4.2; the
    one-stage variants train with a free object throughout, docs/decisions.md)."""
    if int(stage) not in (1, 2):
        raise ValueError(f"HOI stage must be 1 or 2, got {stage}")
    return bool(variant.two_stage) and int(stage) == 1


def _with_variant(cfg, variant):
    import copy

    c = copy.copy(cfg)
    c.variant = variant
    return c
