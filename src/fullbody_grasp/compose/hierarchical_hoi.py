"""The hierarchical HOI env, composed above ``tasks`` and ``rl``: ``HOIHierarchicalEnv`` (the
``tasks`` ``HOIEnv`` driven by the frozen priors of ``rl.hierarchical``, reward r_HO) and its
builder (the pipeline's wiring): frozen priors, the humanoid, the train objects' folders and clips,
the scene (a different object per block of worlds), the references, ``HOIEnv`` and its
``HOIHierarchicalEnv``; the prior ``env.json`` contract (``prior_env_json`` / ``check_prior_dims``)."""
from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Optional

import torch
import yaml

from ..config import load_config
from ..data.preprocess_io import load_clips
from ..humanoid.mapping import PoseMapping
from ..bodymodel.model import create_body_model
from ..rl.hierarchical import FrozenDiscriminator, FrozenPrior, HierarchicalVecEnv
from ..rl.perf import BatchedDiscriminators
from ..rl.train import latest_checkpoint
from ..sim import Scene
from ..sim.builder import find_mjcf
from ..tasks import hoi_terms as H
from ..tasks.envs.hoi_env import HOIEnv
from ..tasks.envs.hoi_refs import references_from_clips
from ..tasks.envs.kinematics import ChainFK, fingertip_offsets
from ..tasks.start_state import tpose_start_state


def _prior_dir(results: Path, kind: str) -> Path:
    d = Path(results) / "priors" / kind
    if not (d / "env.json").is_file():
        raise FileNotFoundError(f"{d}/env.json missing: train the {kind} prior first "
                                f"(snakemake {d}); the HOI policy drives it frozen")
    return d


def load_frozen_prior(prior_dir: Path, cfg_section, device):
    """(env.json dict, FrozenPrior, FrozenDiscriminator) of a trained prior folder; network sizes
    from its own ``config.yaml`` (the config it was trained with), else ``cfg_section``."""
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
    if isinstance(variant, str):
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
    c = copy.copy(cfg)
    c.variant = variant
    return c


# ---------------------------------------------------------------------------------------------
class HOIHierarchicalEnv(HierarchicalVecEnv):
    """``HierarchicalVecEnv`` over a ``HOIEnv`` whose reward is r_HO = w_T r_T + w_S r_S, with r_S
    from the frozen priors' discriminators on the (s, s') pairs the base env passes in
    ``extras["hoi"]`` (``hand``/``disc_hand`` None for the full-body prior: r_S = its one term).
    Logs ``HOI/r_S``, ``HOI/r_S_body``, ``HOI/r_S_hand`` and ``HOI/r_HO`` besides the r_T terms."""

    LOG_KEYS = HOIEnv.LOG_KEYS + ("HOI/r_S", "HOI/r_S_body", "HOI/r_S_hand", "HOI/r_HO")

    def __init__(self, base: "HOIEnv", body, hand, disc_body, disc_hand, w_task: float, w_style: float,
                 eps: float):
        super().__init__(base, body, hand, body_takes_targets=True)
        self.LOG_KEYS = base.LOG_KEYS + type(self).LOG_KEYS[len(HOIEnv.LOG_KEYS):]   # with the base's table
        self.disc_body, self.disc_hand = disc_body, disc_hand
        self.w_task, self.w_style, self.eps = float(w_task), float(w_style), float(eps)

    def step(self, actions):
        obs, r_T, dones, extras = super().step(actions)
        pairs = extras.pop("hoi")
        if getattr(self, "batched_discs", None) is not None:     # hoi.batched_frozen_nets (rl.perf)
            s_b, s_h = self.batched_discs.styles(pairs["disc_body"], pairs["disc_hand"], self.eps)
        else:
            s_b = self.disc_body.style(pairs["disc_body"], self.eps)
            s_h = self.disc_hand.style(pairs["disc_hand"], self.eps) if self.disc_hand is not None else torch.zeros_like(s_b)
        r_S = s_b + s_h
        reward = H.r_HO(r_T, r_S, self.w_task, self.w_style)
        extras["log"].update({"HOI/r_S": r_S.mean(), "HOI/r_S_body": s_b.mean(), "HOI/r_S_hand": s_h.mean(),
                              "HOI/r_HO": reward.mean()})
        return obs, reward, dones, extras

    def batch_frozen_nets(self) -> None:
        """Both priors and both discriminators in one stacked call each (hoi.batched_frozen_nets)."""
        super().batch_frozen_nets()
        self.batched_discs = BatchedDiscriminators(self.disc_body, self.disc_hand)

    def reset(self, mask=None, **kw):
        """``HOIEnv.reset`` on the base env (same arguments); returns (and keeps) the observations."""
        self._obs = self.base.reset(mask, **kw)
        return self._obs


# --- results folders and the prior env.json contract (moved from pipeline.training) ---------------
def data_source(folder: Path) -> str:
    p = Path(folder) / "provenance.json"
    return json.loads(p.read_text()).get("data_source", "unknown") if p.is_file() else "unknown"


def pick_object_dir(objects: Path) -> Path:
    """Any prepared object (the priors park and pin it); the first in name order."""
    cands = sorted(p.parent for p in Path(objects).glob("*/info.json"))
    if not cands:
        raise FileNotFoundError(f"{objects}: no prepared object (*/info.json); run the prepare_objects stage "
                                "first (snakemake results/<profile>/objects)")
    return cands[0]


def prior_env_json(kind: str, env, latent_dim: int) -> dict:
    """``env.json`` of a prior: the dimensions and names the hand-object policy (``hoi_env.load_frozen_prior``)
    checks against the live env, so a checkpoint trained on other features fails clearly."""
    info = {"kind": kind, "num_obs": int(env.obs_buf.shape[-1]), "num_actions": env.num_actions,
            "disc_obs_dim": env.disc_obs_dim, "enc_cond_dim": env.enc_cond_dim, "latent_dim": latent_dim,
            "dof_names": [env.scene.dof_names[i] for i in getattr(env, "act_idx", range(env.num_actions))],
            "body_names": env.scene.body_names, "hand_only": env.scene.hand_only,
            "reference_segments": len(env.motion.names), "reference_frames": env.motion.num_frames}
    hs = getattr(env, "spec", None) or getattr(env, "hspec", None)
    if hs is not None:   # theta_h / x_h joints (the wrist first, paper: 16 x 6)
        info["hand_joints"] = [env.scene.body_names[i] for i in hs.joints.tolist()]
    if hasattr(env, "target_source"):
        info["target_source"] = env.target_source
    return info


def check_prior_dims(kind: str, info: dict, env, where) -> None:
    """Fail clearly when a trained prior's ``env.json`` (``info``) does not match the features the
    live ``env`` computes (e.g. a hand prior trained before theta_h included the wrist)."""
    for what, got, want in (("observation", int(env.obs_buf.shape[-1]), info.get("num_obs")),
                            ("discriminator input", int(env.disc_obs_dim), info.get("disc_obs_dim"))):
        if got != want:
            extra = ""
            if kind == "hand":
                extra = (f" (hand joints now: {len(getattr(env, 'spec').joints)} incl. the wrist; "
                         f"env.json: {len(info.get('hand_joints', [])) or 'not recorded, i.e. 15 fingers only'})")
            raise ValueError(f"{kind} prior {what}: the env computes {got} features, {where}/env.json says {want}"
                             f"{extra}; the checkpoint is stale: retrain the {kind} prior "
                             f"(snakemake -R train_{kind}_prior)")
