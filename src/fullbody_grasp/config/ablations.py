"""Ablation variants as config deltas (``configs/ablations/<name>.yaml``), and Tab. 3's layout from them.

An ablation file may set any key on the whitelist ``ABLATION_KEYS`` (dotted keys; ``*`` matches one
key segment), nothing else: the method keys an ablation of the paper's kind switches. A reward
ablation is one file, e.g. ``configs/ablations/no_reg.yaml``::

    # r_T without the regularisation term
    variant: {decoupling: true, two_stage: true, target_guidance: true}
    hoi: {reward: {terms: {r_reg: {weight: 0.0}}}}

Tab. 3's switch columns are every whitelisted key that some ablation file sets (``ablation_table``);
a row's check mark says the key's resolved value is on (true / non-zero) for that variant.
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

# dotted key pattern -> Tab. 3 column label (None: the segment the pattern's '*' matched, else the last one)
ABLATION_KEYS: dict = {
    "variant.decoupling": "decoupling",          # Tab. 3: separate hand and body priors
    "variant.two_stage": "two-stage",            # Tab. 3: stage 1 with the object pinned
    "variant.target_guidance": "t-guid.",        # Tab. 3: target guidance
    "hoi.reward.terms.*.weight": None,           # r_T's per-term weights (0 drops a term); label: the term
    "hoi.reward.w_task": "w_T",                  # r_HO = w_T r_T + w_S r_S
    "hoi.reward.w_style": "w_S",
}


def allowed(dotted: str) -> bool:
    """Whether an ablation file may set the leaf key ``dotted``."""
    return any(fnmatch.fnmatchcase(dotted, p) and dotted.count(".") == p.count(".") for p in ABLATION_KEYS)


def allowed_section(dotted: str) -> bool:
    """Whether some whitelisted key lies under the section ``dotted``."""
    parts = dotted.split(".")
    return any(fnmatch.fnmatchcase(".".join(p.split(".")[: len(parts)]), dotted)
               for p in ABLATION_KEYS if p.count(".") >= len(parts))


def label(dotted: str) -> str:
    """Tab. 3's column label of a whitelisted key."""
    for p, lab in ABLATION_KEYS.items():
        if fnmatch.fnmatchcase(dotted, p) and dotted.count(".") == p.count("."):
            if lab:
                return lab
            star = [s for s, q in zip(dotted.split("."), p.split(".")) if q == "*"]
            return star[0] if star else dotted.rsplit(".", 1)[-1]
    raise KeyError(f"{dotted} is not on config.ablations.ABLATION_KEYS")


def flatten(data: Any, prefix: str = "") -> dict:
    """{dotted key: value} of a nested mapping's leaves."""
    if not isinstance(data, dict):
        return {prefix.rstrip("."): data}
    out: dict = {}
    for k, v in data.items():
        out.update(flatten(v, f"{prefix}{k}."))
    return out


def resolved(cfg: Any, dotted: str) -> Any:
    """The value of ``dotted`` in a loaded ``Config``."""
    obj = cfg
    for part in dotted.split("."):
        obj = obj[part] if isinstance(obj, dict) else getattr(obj, part)   # a term table is a dict
    return obj


@dataclass
class Ablations:
    """Tab. 3's layout: rows (variants, in table order), switch columns (dotted keys), check marks."""
    variants: list
    columns: list
    flags: dict = field(default_factory=dict)     # variant -> [bool per column]
    main: str = "full"                            # base.yaml's variant: "Ours" of Tabs. 1, 4, 5

    def labels(self) -> list:
        return [label(c) for c in self.columns]

    def flag(self, variant: str, column: str) -> bool:
        return self.flags[variant][self.columns.index(column)]


def ablation_table(profile: str = "smoke", config_dir: Optional[Path] = None) -> Ablations:
    """Every ablation file -> Tab. 3's rows and switch columns. Columns: the ``variant`` switches,
    then every other whitelisted key some file sets (sorted). Rows: fewer switches on first (the
    ablation adds the method's parts one by one), then by the switches, then by name."""
    from . import loader   # lazy: loader imports this module (its whitelist) at its top

    cdir = Path(config_dir) if config_dir else loader.CONFIG_DIR
    names = sorted(p.stem for p in (cdir / "ablations").glob("*.yaml"))
    cfgs = {v: loader.load_config(profile, v, config_dir=cdir) for v in names}
    base = loader.load_config(profile, None, config_dir=cdir)
    set_keys: set = set()
    for v in names:
        set_keys |= set(flatten(loader._read_yaml(cdir / "ablations" / f"{v}.yaml")))
    fixed = [k for k in ABLATION_KEYS if k.startswith("variant.") and "*" not in k]
    columns = fixed + sorted(k for k in set_keys if k not in fixed)
    flags = {v: [bool(resolved(c, k)) for k in columns] for v, c in cfgs.items()}
    order = sorted(names, key=lambda v: (sum(flags[v]), tuple(flags[v]), v))
    return Ablations(variants=order, columns=columns, flags={v: flags[v] for v in order}, main=base.variant.name)
