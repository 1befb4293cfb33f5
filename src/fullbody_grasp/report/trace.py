"""``fbg trace TABLE ROW COLUMN``: where one cell of Tab. 1 or Tab. 3 comes from, in four lines.

    metrics  the metrics file and JSON key of the number (and its value)
    rule     the rule that made it (``computed_by`` of that metrics file, ``eval.computed_by``)
    stage    the stage that wrote the file and the function that computed the number
    config   the config keys it read

Rows: Tab. 1 (``tab_evaluation``) by their key in paper_reported.yaml (``approaching/ours``,
``manipulation_s10/imos``, ...; ``report.tables.EVAL_ROWS``); Tab. 3 (``tab_ablation``) by variant name.
Columns: the metric keys (success, gd, fs, iv, id, ttr, cr); Tab. 3 also its switch columns (the dotted key,
its last segment or its label, e.g. ``decoupling``, ``hoi.reward.terms.r_reg.weight``).
"""
from __future__ import annotations

import json
from pathlib import Path

import yaml

from ..config.ablations import Ablations, flatten
from ..eval import results
from . import tables as T

TRACEABLE = ("tab_evaluation", "tab_ablation")


class TraceError(ValueError):
    """A cell that does not exist or a metrics file that cannot answer; the message says what to do."""


def rows(table: str, ablations: Ablations) -> list:
    if table == "tab_evaluation":
        return [r[0] for r in T.EVAL_ROWS]
    if table == "tab_ablation":
        return list(ablations.variants)
    raise TraceError(f"table '{table}': fbg trace answers for {', '.join(TRACEABLE)}")


def columns(table: str, ablations: Ablations) -> list:
    if table == "tab_evaluation":
        return [c.key for c in T.EVAL_COLUMNS]
    return [c.key for c in T.SUCCESS_TTR] + list(ablations.columns)


def cells(table: str, ablations: Ablations) -> list:
    """Every (row, column) of ``table``."""
    return [(r, c) for r in rows(table, ablations) for c in columns(table, ablations)]


def _switch(ablations: Ablations, column: str):
    for c in ablations.columns:
        if column in (c, c.rsplit(".", 1)[-1], ablations.labels()[ablations.columns.index(c)]):
            return c
    return None


def _locate(table: str, row: str, column: str, eval_root: Path, ablations: Ablations):
    """(metrics path, phase, method label) of a metric cell."""
    if table == "tab_evaluation":
        spec = {r[0]: r for r in T.EVAL_ROWS}.get(row)
        if spec is None:
            raise TraceError(f"tab_evaluation has no row '{row}'; rows: {', '.join(rows(table, ablations))}")
        _rid, _sec, _g, _label, method, split, phase = spec
        if method == "ours":
            return results.ours_path(eval_root, ablations.main, split), phase, f"variant {ablations.main}, split {split}"
        if method == "ground_truth":
            return results.ground_truth_path(eval_root, split), phase, f"split {split}"
        return results.baseline_path(eval_root, method, split), phase, f"baseline {method}, split {split}"
    if row not in ablations.variants:
        raise TraceError(f"tab_ablation has no row '{row}'; rows: {', '.join(ablations.variants)}")
    return (results.ours_path(eval_root, row, T.ABLATION_SPLIT), "manipulation",
            f"variant {row}, split {T.ABLATION_SPLIT}")


def trace(table: str, row: str, column: str, eval_root: Path, ablations: Ablations, repo_root: Path,
          config_dir: Path) -> list[str]:
    """The four lines of one cell (see the module docstring)."""
    rel = (lambda p: Path(p).relative_to(repo_root).as_posix() if Path(p).is_relative_to(repo_root) else str(p))
    rows(table, ablations)   # names the tables it answers for
    if table == "tab_ablation":
        key = _switch(ablations, column)
        if key is not None:
            if row not in ablations.variants:
                raise TraceError(f"tab_ablation has no row '{row}'; rows: {', '.join(ablations.variants)}")
            f = config_dir / "ablations" / f"{row}.yaml"
            own = flatten(yaml.safe_load(f.read_text()) or {})
            where = f"{rel(f)} sets {key} = {own[key]!r}" if key in own else f"{rel(f)} leaves {key} at configs/base.yaml's value"
            mark = "check" if ablations.flag(row, key) else "cross"
            return [f"metrics: none (a switch column): {where} -> {mark}",
                    "rule:    check mark when the variant's resolved value is on (true or non-zero), cross when off",
                    "stage:   make_tables -> fullbody_grasp.config.ablations.ablation_table",
                    f"config:  {key} (configs/ablations/{row}.yaml over configs/base.yaml)"]
    if column not in columns(table, ablations):
        raise TraceError(f"{table} has no column '{column}'; columns: {', '.join(columns(table, ablations))}")
    path, phase, who = _locate(table, row, column, eval_root, ablations)
    if not path.is_file():
        raise TraceError(f"{rel(path)} missing: run its evaluate stage first (snakemake {rel(path)})")
    doc = json.loads(path.read_text())
    cb = doc.get("computed_by")
    if not cb:
        raise TraceError(f"{rel(path)} records no computed_by (written before it existed): rerun its stage "
                         f"(snakemake -R {rel(path)})")
    if not doc.get("provided", False):
        return [f"metrics: {rel(path)}: not provided ({doc.get('reason', 'no outputs')})",
                "rule:    a baseline without output files has no numbers; the table prints 'not provided'",
                f"stage:   {cb['stage']} ({who}) -> no function ran",
                "config:  eval.baselines_dir, eval.baselines"]
    m = cb["metrics"][column]
    value = ((doc.get("phases") or {}).get(phase) or {}).get(column)
    key = f"phases.{phase}.{column}"
    extra = ""
    if column == "gd" and "gd_sim" in cb["metrics"]:
        extra = f" / phases.{phase}.gd_sim = {((doc.get('phases') or {}).get(phase) or {}).get('gd_sim')!r} (after the slash)"
    return [f"metrics: {rel(path)} : {key} = {value!r}{extra}",
            f"rule:    {m['rule']}",
            f"stage:   {cb['stage']} ({who}) -> {m['function']} (each sequence scored by {cb.get('scored_by', '?')})",
            f"config:  {', '.join(m['config'])} (configs/base.yaml, profile {doc.get('profile')})"]
