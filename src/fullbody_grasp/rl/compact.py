"""Compact checkpoints (issue 22): what one GPU call returns and the repository keeps (``models/gpu/``).

A full rsl-rl checkpoint of a prior (``model_<it>.pt``: actor, critic, discriminator-encoder, their
two Adam optimisers, ``iter``) is ~93 MB in fp32; a GPU call returns at most 16 MiB per file. A
compact checkpoint is a folder:

* ``meta.json``: format version, ``mode``, the iteration, what was dropped, the stage's resolved
  config (``config``), its ``env.json`` (``env``) and whatever the caller adds (cumulative counters,
  data note);
* one ``.pt`` per network: ``actor.pt``, ``critic.pt`` (``mode="resume"`` only), ``disc.pt``.
  Floating-point tensors of at least ``HALF_MIN_NUMEL`` elements (the weight matrices and biases of
  the MLPs) are stored as float16; smaller ones (observation-normaliser means, variances, counts,
  the scalar std) keep their dtype.

``mode="resume"`` keeps the full resume state of the stage being trained except the optimiser
moments: importing it (``import_resume``) rebuilds a ``model_<it>.pt`` without
``optimizer_state_dict``; ``rl.train.run_training`` then loads networks, normalisers and the
iteration counter and starts Adam afresh (a warm restart; learning rates here are fixed, so
nothing else is lost; docs/decisions.md "Compact checkpoints"). ``mode="frozen"`` keeps only what the
hand-object policy uses of a finished prior (actor and discriminator-encoder; ``import_frozen``
writes a prior folder that ``compose.hierarchical_hoi.load_frozen_prior`` reads).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Optional

import torch

COMPACT_VERSION = 1
HALF_MIN_NUMEL = 4096
MAX_FILE_BYTES = 16 * 1024 * 1024
PARTS = {"resume": {"actor": "actor_state_dict", "critic": "critic_state_dict", "disc": "disc_state_dict"},
         "frozen": {"actor": "actor_state_dict", "disc": "disc_state_dict"}}
DROPPED = {"resume": ["optimizer_state_dict", "disc_optimizer_state_dict"],
           "frozen": ["critic_state_dict", "optimizer_state_dict", "disc_optimizer_state_dict"]}


def half_state(sd: dict) -> dict:
    return {k: (v.detach().to(torch.float16) if v.is_floating_point() and v.numel() >= HALF_MIN_NUMEL
                else v.detach().clone()) for k, v in sd.items()}


def full_state(sd: dict) -> dict:
    return {k: (v.to(torch.float32) if v.dtype == torch.float16 else v) for k, v in sd.items()}


def read_meta(folder: Path) -> dict:
    f = Path(folder) / "meta.json"
    if not f.is_file():
        raise FileNotFoundError(f"{f} missing: {folder} is not a compact checkpoint (export one with "
                                "rl.compact.export_compact)")
    meta = json.loads(f.read_text())
    if meta.get("version") != COMPACT_VERSION:
        raise ValueError(f"{f}: compact checkpoint version {meta.get('version')}, this code reads {COMPACT_VERSION}")
    return meta


def export_compact(ckpt: Path, out_dir: Path, mode: str, meta: Optional[dict] = None) -> dict:
    """Write the compact form of the full checkpoint ``ckpt`` into ``out_dir`` (replaced); returns its meta."""
    if mode not in PARTS:
        raise ValueError(f"mode {mode!r}: one of {sorted(PARTS)}")
    ck = torch.load(ckpt, map_location="cpu", weights_only=False)
    need = ["actor_state_dict"] + (["critic_state_dict"] if mode == "resume" else [])
    missing = [k for k in need if k not in ck]
    if missing:
        raise KeyError(f"{ckpt}: no {missing} (not a prior/policy checkpoint of rl.train?)")
    out_dir = Path(out_dir)
    tmp = out_dir.with_name(out_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    files = {}
    for name, key in PARTS[mode].items():
        if key not in ck:      # the hand-object policy has no discriminator
            continue
        f = tmp / f"{name}.pt"
        torch.save(half_state(ck[key]), f)
        files[f.name] = f.stat().st_size
        if files[f.name] > MAX_FILE_BYTES:
            raise ValueError(f"{f}: {files[f.name]} bytes, over the 16 MiB a GPU call returns per file")
    m = {"version": COMPACT_VERSION, "mode": mode, "iteration": int(ck["iter"]), "source": Path(ckpt).name,
         "float16": f"floating-point tensors of >= {HALF_MIN_NUMEL} elements", "dropped": DROPPED[mode],
         "files": files, **(meta or {})}
    (tmp / "meta.json").write_text(json.dumps(m, indent=1, default=str))
    if out_dir.exists():
        shutil.rmtree(out_dir)
    tmp.rename(out_dir)
    return m


def _rebuild(folder: Path, meta: dict) -> dict:
    ck = {key: full_state(torch.load(Path(folder) / f"{name}.pt", map_location="cpu", weights_only=True))
          for name, key in PARTS[meta["mode"]].items() if f"{name}.pt" in meta["files"]}
    ck["iter"] = int(meta["iteration"])
    ck["infos"] = {"compact": str(folder), "mode": meta["mode"]}
    return ck


def config_changes(trained: Optional[dict], now: Optional[dict]) -> list:
    """Dotted keys (two levels) whose values differ between two resolved configs."""
    if trained is None or now is None:
        return []
    out = []
    for sec in sorted(set(trained) | set(now)):
        a, b = trained.get(sec), now.get(sec)
        if isinstance(a, dict) and isinstance(b, dict):
            out += [f"{sec}.{k}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        elif a != b:
            out.append(sec)
    return out


def import_resume(folder: Path, work: Path, resolved_config: Optional[dict] = None) -> tuple[Path, list]:
    """Rebuild ``work/model_<it>.pt`` (and ``env.json``, ``config.yaml``) from a ``mode="resume"``
    compact checkpoint, so that the training stage resumes at ``it + 1``; ``work`` is replaced.
    ``resolved_config``: the config of the run that will resume (written as ``config.yaml``, so the
    stage keeps the work folder). Returns (model path, the config keys that differ from the ones
    the checkpoint was trained with): a campaign resumes across code changes, and the ledger says
    which; a change of network sizes fails when the stage loads the weights."""
    import yaml

    meta = read_meta(folder)
    if meta["mode"] != "resume":
        raise ValueError(f"{folder}: a {meta['mode']} checkpoint (a finished prior) cannot resume training")
    work = Path(work)
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    out = work / f"model_{int(meta['iteration'])}.pt"
    torch.save(_rebuild(folder, meta), out)
    if meta.get("env") is not None:
        (work / "env.json").write_text(json.dumps(meta["env"], indent=1))
    cfg = resolved_config if resolved_config is not None else meta.get("config")
    if cfg is not None:
        (work / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return out, config_changes(meta.get("config"), resolved_config)


def import_frozen(folder: Path, prior_dir: Path) -> Path:
    """Write a prior folder (``model_<it>.pt`` with actor + discriminator, ``env.json``,
    ``config.yaml``, ``summary.json``) from a compact checkpoint of either mode; ``prior_dir`` is
    replaced. Returns the model path."""
    import yaml

    meta = read_meta(folder)
    prior_dir = Path(prior_dir)
    if prior_dir.exists():
        shutil.rmtree(prior_dir)
    prior_dir.mkdir(parents=True)
    ck = _rebuild(folder, meta)
    ck.pop("critic_state_dict", None)
    out = prior_dir / f"model_{int(meta['iteration'])}.pt"
    torch.save(ck, out)
    if meta.get("env") is None:
        raise KeyError(f"{folder}/meta.json has no 'env' (the prior's env.json): re-export it")
    (prior_dir / "env.json").write_text(json.dumps(meta["env"], indent=1))
    (prior_dir / "config.yaml").write_text(yaml.safe_dump(meta.get("config") or {}, sort_keys=False))
    (prior_dir / "summary.json").write_text(json.dumps(
        {"imported_from": str(folder), "mode": meta["mode"], "iterations": int(meta["iteration"]) + 1,
         "cumulative": meta.get("cumulative"), "data_note": meta.get("data_note")}, indent=1))
    return out
