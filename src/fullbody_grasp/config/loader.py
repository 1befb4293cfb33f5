"""Load base + scale profile + ablation variant into the typed ``Config``.

``configs/base.yaml`` is the one source of every value: the typed ``Config`` is built from it
(``build``), and it must set every field the schema declares, no more (a missing or unknown key
fails naming the file, the dotted key and the fix). Merging on top of it is strict: an unknown key, a value of the wrong type, a profile that touches a
non-scale key, or a variant that touches a key off ``ablations.ABLATION_KEYS`` fails *before any work*, with
the file, the dotted key and the fix in the message.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import os
import sys
import typing
from pathlib import Path
from typing import Any, Optional, Union

import yaml

from . import ablations
from .schema import Config

_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)   # libyaml when built: same YAML, ~10x faster
ROOT_ENV = "FBG_ROOT"


def find_root(start: Optional[Path] = None) -> Optional[Path]:
    """The checkout the user stands in: ``$FBG_ROOT`` if set, else the first of ``start`` (default: the
    working directory) and its parents holding ``pyproject.toml`` and ``configs/``; None outside any.
    Never the installed package's location: a copied checkout using another checkout's venv (an
    editable install points at the original) writes into the copy it is run from."""
    env = os.environ.get(ROOT_ENV)
    if env:
        return Path(env).expanduser().resolve()
    here = Path(start or Path.cwd()).resolve()
    for d in [here, *here.parents]:
        if (d / "pyproject.toml").is_file() and (d / "configs").is_dir():
            return d
    return None


def no_checkout_message(start: Optional[Path] = None) -> str:
    return (f"no fullbody-grasp checkout at or above {Path(start or Path.cwd()).resolve()} (a folder holding "
            f"pyproject.toml and configs/): cd into your checkout, or set {ROOT_ENV}=/path/to/checkout")


# outside a checkout (e.g. `fbg --help` from $HOME) the working directory stands in, so that imports and
# --help work; load_config then fails with no_checkout_message()
REPO_ROOT = find_root() or Path.cwd().resolve()
CONFIG_DIR = REPO_ROOT / "configs"


_WHITELIST = "the method keys of config.ablations.ABLATION_KEYS (" + ", ".join(ablations.ABLATION_KEYS) + ")"


class ConfigError(ValueError):
    """A configuration file is wrong; the message names the file, the key and the fix."""


def _one_line_config_errors(tp, value, tb, _default=sys.excepthook):
    """An uncaught ConfigError (e.g. a broken configs/ablations/*.yaml met while a stage imports the
    registry) prints as its one message; FBG_DEBUG=1 keeps the traceback."""
    if issubclass(tp, ConfigError) and not os.environ.get("FBG_DEBUG"):
        print(f"config error: {value}", file=sys.stderr)
        return
    _default(tp, value, tb)


if sys.excepthook is sys.__excepthook__:     # leave another tool's hook (IPython, pytest) alone
    sys.excepthook = _one_line_config_errors


def _type_ok(value: Any, tp: Any) -> bool:
    origin = typing.get_origin(tp)
    if tp is Any:
        return True
    if origin is Union:
        return any(_type_ok(value, a) for a in typing.get_args(tp))
    if tp is type(None):
        return value is None
    if tp is bool:
        return isinstance(value, bool)
    if tp is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if tp is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if tp is str:
        return isinstance(value, str)
    if tp is list or origin is list:
        return isinstance(value, list)
    if tp is dict or origin is dict:
        return isinstance(value, dict)
    return isinstance(value, tp)


def _merge(obj: Any, data: dict, source: str, prefix: str, allowed: str) -> None:
    """Merge ``data`` into dataclass ``obj`` in place. ``allowed``: 'all', 'scale' or 'variant'."""
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: '{prefix or '<top>'}' must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(type(obj))
    fields = {f.name: f for f in dataclasses.fields(obj)}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in fields:
            _renamed(dotted, value, source)
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f" Did you mean '{prefix}{close[0]}'?" if close else ""
            raise ConfigError(
                f"{source}: unknown config key '{dotted}'.{hint} "
                f"Valid keys here: {', '.join(sorted(fields))}. Fix or remove it.")
        f = fields[key]
        current = getattr(obj, key)
        if isinstance(current, dict) and isinstance(value, dict) and f.metadata.get("help", "").startswith("term ->"):
            _merge_terms(current, value, source, dotted, allowed)    # a term table: block by block
            continue
        if dataclasses.is_dataclass(current):
            if allowed == "variant" and not ablations.allowed_section(dotted):
                raise ConfigError(f"{source}: an ablation variant may only set {_WHITELIST}, not '{dotted}'.")
            _merge(current, value, source, dotted + ".", allowed)
            continue
        if allowed == "scale" and not f.metadata.get("scale", False):
            raise ConfigError(
                f"{source}: '{dotted}' is a constant of the method, not a scale setting; profiles "
                f"change only scale keys. Put it in configs/base.yaml if it really must change.")
        if allowed == "variant" and not ablations.allowed(dotted):
            raise ConfigError(f"{source}: an ablation variant may only set {_WHITELIST}, not '{dotted}'.")
        tp = hints[key]
        if not _type_ok(value, tp):
            raise ConfigError(
                f"{source}: '{dotted}' = {value!r} has type {type(value).__name__}, expected {tp}. "
                f"Fix the value in {source}.")
        if tp is float and isinstance(value, int):
            value = float(value)
        setattr(obj, key, value)


# keys of earlier configs -> their place now (issue 26: each reward term's own block under <section>.terms)
RENAMED = {
    "hoi.reward.beta_x": "hoi.reward.terms.r_x.beta_x", "hoi.reward.r_x_w_all": "hoi.reward.terms.r_x.w_all",
    "hoi.reward.r_x_alpha_all": "hoi.reward.terms.r_x.alpha_all",
    "hoi.reward.r_x_alpha_wrist": "hoi.reward.terms.r_x.alpha_wrist",
    "hoi.reward.beta_theta": "hoi.reward.terms.r_theta.beta_theta",
    "hoi.reward.r_theta_alpha": "hoi.reward.terms.r_theta.alpha",
    "hoi.reward.c_mask_alpha": "hoi.reward.terms.r_c_mask.alpha", "hoi.reward.beta_c": "hoi.reward.terms.r_c_force.beta_c",
    "hoi.reward.force_alpha": "hoi.reward.terms.r_c_force.alpha",
    **{f"hoi.reward.{k}": f"hoi.reward.terms.r_xi.{k}" for k in ("beta_b", "beta_h", "alpha_b", "alpha_h", "alpha_s")},
    "hoi.reward.hand_fd_order": "hoi.reward.terms.r_reg.order",
    **{f"body_prior_reward.{k}": f"body_prior_reward.terms.r_xi.{k}" for k in ("beta_b", "beta_h", "alpha_b", "alpha_h")},
    "body_prior_reward.v_wrist_ref": "body_prior_reward.terms.r_reg.v_ref",
    "body_prior_reward.r_reg_cap": "body_prior_reward.terms.r_reg.cap",
}


def _renamed(dotted: str, value: Any, source: str) -> None:
    """Fail naming the new key when ``dotted`` is a key of an earlier config (``RENAMED``, and
    ``hoi.reward.weights.<term>`` -> ``hoi.reward.terms.<term>.weight``)."""
    if dotted in RENAMED:
        raise ConfigError(f"{source}: '{dotted}' was renamed to '{RENAMED[dotted]}' (each reward term has its own "
                          "block, tasks/terms.py); move the value there.")
    if dotted == "hoi.reward.weights" or dotted.startswith("hoi.reward.weights."):
        terms = list(value) if isinstance(value, dict) else [dotted.rsplit(".", 1)[-1]]
        new = ", ".join(f"'hoi.reward.terms.{t}.weight'" for t in terms) or "'hoi.reward.terms.<term>.weight'"
        raise ConfigError(f"{source}: '{dotted}' was renamed: a term's weight is {new} (each reward term has its "
                          "own block, tasks/terms.py); move the value there.")


def _merge_terms(current: dict, data: dict, source: str, dotted: str, allowed: str) -> None:
    """Merge into a term table (``<section>.terms``) block by block, key by key: a new block adds a term
    (its function must be registered: ``tasks.terms.RewardTable`` checks), a key sets one constant."""
    if allowed == "scale":
        raise ConfigError(f"{source}: '{dotted}' holds constants of the method, not scale settings; profiles change "
                          "only scale keys.")
    for name, block in data.items():
        where = f"{dotted}.{name}"
        if not isinstance(block, dict):
            raise ConfigError(f"{source}: '{where}' must be a block {{weight: ..., <constants>}}, got {block!r}")
        for k in block:
            if allowed == "variant" and not ablations.allowed(f"{where}.{k}"):
                raise ConfigError(f"{source}: an ablation variant may only set {_WHITELIST}, not '{where}.{k}'.")
        current[name] = {**current.get(name, {}), **copy.deepcopy(block)}


def _help(f) -> str:
    h = f.metadata.get("help", "")
    return f" ({h})" if h else ""


def build(cls: type, data: Any, source: str, prefix: str = "") -> Any:
    """An instance of dataclass ``cls`` from ``data`` (base.yaml's mapping), every field required."""
    where = prefix.rstrip(".") or "<top>"
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: '{where}' must be a mapping of the fields of {cls.__name__}, got "
                          f"{type(data).__name__}. Fix it in {source}.")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = [k for k in data if k not in fields]
    for k in unknown:
        _renamed(f"{prefix}{k}", data[k], source)
    if unknown:
        key = str(unknown[0])
        close = difflib.get_close_matches(key, list(fields), n=1)
        hint = f" Did you mean '{prefix}{close[0]}'?" if close else ""
        raise ConfigError(
            f"{source}: unknown config key '{prefix}{key}'.{hint} The schema "
            f"(src/fullbody_grasp/config/schema.py, {cls.__name__}) declares: {', '.join(sorted(fields))}. Fix or "
            f"remove it, or declare the field there (`{key}: <type> = const(\"help\")`).")
    missing = [n for n in fields if n not in data]
    if missing:
        f = fields[missing[0]]
        raise ConfigError(
            f"{source}: missing config key '{prefix}{f.name}'{_help(f)}"
            + (f" and {len(missing) - 1} more ({', '.join(prefix + m for m in missing[1:])})" if len(missing) > 1 else "")
            + f". base.yaml holds the value of every field of the schema ({cls.__name__}): add "
            f"`{f.name}: <value>  # <its source>` under '{where}' in {source}.")
    kwargs = {}
    for name, f in fields.items():
        tp, value = hints[name], data[name]
        if dataclasses.is_dataclass(tp):
            kwargs[name] = build(tp, value, source, f"{prefix}{name}.")
            continue
        if not _type_ok(value, tp):
            raise ConfigError(
                f"{source}: '{prefix}{name}' = {value!r} has type {type(value).__name__}, expected {tp}. "
                f"Fix the value in {source}.")
        kwargs[name] = float(value) if tp is float and isinstance(value, int) else copy.deepcopy(value)
    return cls(**kwargs)


def _read_yaml(path: Path) -> dict:
    if not path.is_file():
        raise ConfigError(f"{path}: config file not found. Available: "
                          f"{', '.join(sorted(p.stem for p in path.parent.glob('*.yaml'))) or 'none'}")
    try:
        data = yaml.load(path.read_text(), Loader=_YAML_LOADER) or {}
    except yaml.YAMLError as e:
        raise ConfigError(yaml_error_message(path, e)) from e
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path}: cannot be read ({e}). Restore it (git checkout -- {path.name}).") from e
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return data


def yaml_error_message(path: Path, e: Exception) -> str:
    """One line naming the file, the line and column of a YAML syntax error, and what is wrong there."""
    mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
    where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
    what = " ".join(str(x) for x in (getattr(e, "context", None), getattr(e, "problem", None)) if x) or str(e)
    try:
        shown = Path(path).resolve().relative_to(REPO_ROOT)
    except ValueError:
        shown = path
    return f"{where}: not valid YAML ({' '.join(what.split())}). Fix the syntax there (or `git checkout -- {shown}`)."


def _parse_override(text: str) -> tuple[list[str], Any]:
    if "=" not in text:
        raise ConfigError(f"override '{text}': expected key.path=value")
    key, raw = text.split("=", 1)
    return key.strip().split("."), yaml.safe_load(raw)


def available(kind: str) -> list[str]:
    """The names of configs/<kind>/*.yaml (listing reads no file, so a broken one does not stop --help)."""
    return sorted(p.stem for p in (CONFIG_DIR / kind).glob("*.yaml"))


def load_config(profile: str = "smoke", variant: Optional[str] = "full",
                overrides: Optional[list[str]] = None, config_dir: Optional[Path] = None) -> Config:
    """base.yaml <- profiles/<profile>.yaml <- ablations/<variant>.yaml <- key=value overrides."""
    cdir = Path(config_dir) if config_dir else CONFIG_DIR
    if config_dir is None and not cdir.is_dir():
        raise ConfigError(no_checkout_message())
    base = cdir / "base.yaml"
    cfg = build(Config, _read_yaml(base), str(base))
    prof = cdir / "profiles" / f"{profile}.yaml"
    _merge(cfg, _read_yaml(prof), str(prof), "", "scale")
    cfg.profile = profile
    if variant is not None:
        var = cdir / "ablations" / f"{variant}.yaml"
        _merge(cfg, _read_yaml(var), str(var), "", "variant")
        cfg.variant.name = variant
    for text in overrides or []:
        keys, value = _parse_override(text)
        nested: dict = {}
        cur = nested
        for k in keys[:-1]:
            cur = cur.setdefault(k, {})
        cur[keys[-1]] = value
        _merge(cfg, nested, f"command-line override '{text}'", "", "all")
    return cfg


def replace(section: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` that also reaches a section's ``ppo`` subsection: ``replace(cfg.hoi, num_envs=8,
    learning_rate=1e-3)`` sets hoi.num_envs and hoi.ppo.learning_rate (tests and benchmarks shrink runs so)."""
    names = {f.name for f in dataclasses.fields(section)}
    own = {k: v for k, v in changes.items() if k in names}
    rest = {k: v for k, v in changes.items() if k not in names}
    if rest:
        ppo = getattr(section, "ppo", None)
        ppo_names = {f.name for f in dataclasses.fields(ppo)} if ppo is not None else set()
        bad = sorted(set(rest) - ppo_names)
        if bad:
            raise TypeError(f"{type(section).__name__} has no field {', '.join(bad)} (nor its ppo section)")
        own["ppo"] = dataclasses.replace(own.get("ppo", ppo), **rest)
    return dataclasses.replace(section, **own)


def to_dict(cfg: Any) -> dict:
    return dataclasses.asdict(cfg)


def dump_config(cfg: Config, path: Path) -> None:
    """Write the resolved config (stored next to every stage output)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
