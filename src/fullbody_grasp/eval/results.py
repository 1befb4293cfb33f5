"""Where metric files live and what they hold (documented in docs/evaluation.md).

Layout under ``results/<profile>/eval/``:

    <variant>/<split>/metrics.json             our policy, ablation variant none|decoupling|no_tguid|full
    ground_truth/<split>/metrics.json          the test clips themselves
    baselines/<name>/<split>/metrics.json      GOAL (goal_test) and IMoS (s10_test) outputs

A metrics document (``SCHEMA``)::

    {"schema": "fullbody_grasp.metrics/1", "method": "ours"|"ground_truth"|"goal"|"imos",
     "variant": "full"|null, "split": "goal_test"|"s10_test", "profile": "smoke",
     "data_source": "synthetic"|"grab", "provided": true,
     "units": {"success": "rate", "gd": "mm", "gd_sim": "mm", "fs": "%", "iv": "cm^3", "id": "mm",
               "ttr": "ratio", "cr": "ratio"},
     "phases": {"approaching": {metric: value|null, ..., "n_sequences": n, "n_touched": m},
                "manipulation": {...}},
     "phases_unsmoothed": {...} (ours: the same without Gaussian smoothing, Tab. 4; else absent),
     "per_object": {"apple": {"success": .., "ttr": .., "n_sequences": n}, ...} (optional, Tab. 5),
     "computed_by": {"stage": "evaluate", "scored_by": ..., "metrics": {metric: {"rule", "function", "config"}}}}

``computed_by`` (``eval.computed_by``): what made each number, for ``fbg trace``.

A baseline whose output files were not supplied gets ``"provided": false`` and a ``"reason"``;
its phases are absent, and the tables print "not provided".
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

from .computed_by import computed_by, stage_of
from .phases import PHASES
from .score import METRIC_KEYS, UNITS

SCHEMA = "fullbody_grasp.metrics/1"


def ours_path(eval_root: Path, variant: str, split: str) -> Path:
    return Path(eval_root) / variant / split / "metrics.json"


def ground_truth_path(eval_root: Path, split: str) -> Path:
    return Path(eval_root) / "ground_truth" / split / "metrics.json"


def baseline_path(eval_root: Path, name: str, split: str) -> Path:
    return Path(eval_root) / "baselines" / name / split / "metrics.json"


def metrics_doc(method: str, split: str, profile: str, data_source: str, phases: dict,
                variant: Optional[str] = None, phases_unsmoothed: Optional[dict] = None,
                per_object: Optional[dict] = None, **extra) -> dict:
    """Assemble a metrics document (see module docstring); validates it before returning."""
    doc = {"schema": SCHEMA, "method": method, "variant": variant, "split": split, "profile": profile,
           "data_source": data_source, "provided": True, "units": {k: u for k, (u, _) in UNITS.items()},
           "phases": phases}
    if phases_unsmoothed is not None:
        doc["phases_unsmoothed"] = phases_unsmoothed
    if per_object is not None:
        doc["per_object"] = per_object
    doc.update(extra)
    doc["computed_by"] = computed_by(method)
    validate(doc, f"<metrics of {method}/{split}>")
    return doc


def not_provided_doc(method: str, split: str, profile: str, reason: str) -> dict:
    """The metrics document of a baseline whose outputs were not supplied: no numbers at all."""
    return {"schema": SCHEMA, "method": method, "variant": None, "split": split, "profile": profile,
            "data_source": None, "provided": False, "reason": reason,
            "computed_by": {"stage": stage_of(method), "metrics": {}}}


def validate(doc: dict, source: str) -> dict:
    """Check a metrics document's structure; raise ValueError naming ``source`` and the key."""
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ValueError(f"{source}: not a metrics file (expected \"schema\": \"{SCHEMA}\"); "
                         f"regenerate it with the evaluate stage")
    for key in ("method", "split", "profile", "provided"):
        if key not in doc:
            raise ValueError(f"{source}: missing key '{key}'")
    if not doc["provided"]:
        return doc
    for group in ("phases", "phases_unsmoothed"):
        if group not in doc:
            if group == "phases":
                raise ValueError(f"{source}: missing key 'phases'")
            continue
        for phase, vals in doc[group].items():
            if phase not in PHASES:
                raise ValueError(f"{source}: {group}.{phase}: unknown phase, expected one of {PHASES}")
            if vals is None:
                continue
            for k, v in vals.items():
                if k not in METRIC_KEYS and k not in ("n_sequences", "n_touched"):
                    raise ValueError(f"{source}: {group}.{phase}.{k}: unknown metric, expected {METRIC_KEYS}")
                if v is not None and not isinstance(v, (int, float)):
                    raise ValueError(f"{source}: {group}.{phase}.{k} = {v!r} is not a number or null")
    return doc


def load(path: Path) -> Optional[dict]:
    """Read and validate a metrics file; None when it does not exist."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON ({e}); delete it and rerun its evaluate stage") from e
    return validate(doc, str(path))
