"""The paper's tables as Markdown for ``reports/<p>/report.md``: the same rows and numbers as the
LaTeX tables (``report.tables``; same row builders, same decimals), each cell "ours (paper)" with
the paper's printed number in parentheses, "--" where a metric does not apply or was not
computed; a row whose metrics file is absent or has no outputs is labelled "[not provided]". Bold is left
to the LaTeX tables; here every caption names the profile and the data source of the files."""
from __future__ import annotations

from typing import Optional

from . import tables as T
from .latex import MISSING, NOT_PROVIDED, fmt

_HEAD = {"success": "Success ↑", "gd": "GD [mm] ↓", "fs": "FS [%] ↓", "iv": "IV [cm³] ↓", "id": "ID [mm] ↓",
         "ttr": "TTR ↑", "cr": "CR"}


def _num(values: Optional[dict], col) -> Optional[str]:
    """The number as the LaTeX column prints it (its own formatter, e.g. GD 'smplx/sim*', else fmt)."""
    if values is None:
        return None
    return col.cell(values, col.decimals) if col.cell is not None else fmt(values.get(col.key), col.decimals)


def _cell(ours: Optional[dict], paper: Optional[dict], col, provided: bool) -> str:
    """'ours (paper)'; ours is '--' when not applicable/computed or when the row is not provided
    (the row label then says so)."""
    o = _num(ours, col) if provided else None
    text = o if o is not None else MISSING
    p = _num(paper, col) if paper is not None else None
    return f"{text} ({p})" if p is not None else text


def _label(text: str, provided: bool) -> str:
    return text if provided else f"{text} [{NOT_PROVIDED}]"


def _table(header: list, rows: list) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _caption(title: str, ms: T.MetricsSet, docs: list, note: str = "") -> str:
    return (f"**{title}** Profile `{ms.profile}`; data: {T._sources(docs)}; metrics: `results/{ms.profile}/eval`. "
            "In parentheses: the paper's number (GRAB). " + note).strip() + "\n\n"


def _provided(doc) -> bool:
    return bool(doc) and bool(doc.get("provided"))


def md_evaluation(ms: T.MetricsSet, paper: dict) -> str:
    cols = T.EVAL_COLUMNS
    rows, docs = [], []
    for sec, _g, name, doc, values, pv in T.evaluation_rows(ms, paper):
        docs.append(doc)
        rows.append([_label(f"{sec}: {name}", _provided(doc))] + [_cell(values, pv, c, _provided(doc)) for c in cols])
    note = ("Ours = variant full. *GD in SMPL-X space / in the simulator. Success of kinematic rows (ground "
            "truth, baselines): the phase's last frame held with PD for 0.5 s in the simulator without a table.")
    return _caption("Tab. 1, evaluation.", ms, docs, note) + _table(["Method"] + [_HEAD[c.key] for c in cols], rows)


def md_ablation(ms: T.MetricsSet, paper: dict) -> str:
    rows, docs = [], []
    for v, p in zip(T.VARIANTS, paper["tab_ablation"]):
        doc = ms.ours.get((v, T.ABLATION_SPLIT))
        docs.append(doc)
        flags = ["✓" if p[k] else "✗" for k in ("decoupling", "two_stage", "target_guidance")]
        vals = T._values(doc, "manipulation")
        rows.append([_label(f"`{v}`", _provided(doc))] + flags + [_cell(vals, p, c, _provided(doc)) for c in T.SUCCESS_TTR])
    return (_caption("Tab. 3, ablations.", ms, docs, f"{T.ABLATION_SPLIT}, manipulation phase.")
            + _table(["Variant", "decoupling", "two-stage", "t-guid.", "Success ↑", "TTR ↑"], rows))


def md_no_smoothing(ms: T.MetricsSet, paper: dict) -> str:
    P = paper["tab_no_smoothing"]
    our_g, our_s = ms.ours.get((T.OURS, "goal_test")), ms.ours.get((T.OURS, "s10_test"))
    rows = []
    for label, doc, phase, key in (("Approaching", our_g, "approaching", "approaching"),
                                   ("Manipulation (S10 test set)", our_s, "manipulation", "manipulation_s10"),
                                   ("Manipulation (GOAL test set)", our_g, "manipulation", "manipulation_goal")):
        for suffix, group, pk in ((" w/o smoothing", "phases_unsmoothed", "ours_without_smoothing"), ("", "phases", "ours")):
            vals = T._values(doc, phase, group)
            rows.append([_label(f"{label}: Ours{suffix}", _provided(doc))] + [_cell(vals, P[key][pk], c, _provided(doc))
                                                      for c in T.NOSMOOTH_COLUMNS])
    return (_caption("Tab. 4 (supp.), without smoothing.", ms, [our_g, our_s])
            + _table(["Method"] + [_HEAD[c.key] for c in T.NOSMOOTH_COLUMNS], rows))


def md_per_object(ms: T.MetricsSet, paper: dict) -> str:
    P = paper["tab_trajectory_per_object"]
    doc = ms.ours.get((T.OURS, T.PER_OBJECT_SPLIT))
    ours = (doc or {}).get("per_object", {}) if _provided(doc) else {}
    rows = [[_label(o, _provided(doc) and o in ours)] + [_cell(ours.get(o), P.get(o), c, _provided(doc) and o in ours) for c in T.SUCCESS_TTR]
            for o in sorted(set(P) | set(ours))]
    return (_caption("Tab. 5 (supp.), per object.", ms, [doc], f"Ours: variant full, {T.PER_OBJECT_SPLIT}.")
            + _table(["Object", "Success ↑", "TTR ↑"], rows))


def md_related(paper: dict) -> str:
    rows = [[m] + ["✓" if f else "✗" for f in flags] for m, flags in paper["tab_related"].items()]
    return ("**Tab. 2, method comparison**, as printed in the paper (a literature table, not computed).\n\n"
            + _table(["Method"] + T._RELATED_COLS, rows))


def all_tables(ms: T.MetricsSet, paper: dict) -> list[tuple[str, str]]:
    return [("Tab. 1: evaluation", md_evaluation(ms, paper)), ("Tab. 2: method comparison", md_related(paper)),
            ("Tab. 3: ablations", md_ablation(ms, paper)), ("Tab. 4: without smoothing", md_no_smoothing(ms, paper)),
            ("Tab. 5: per object", md_per_object(ms, paper))]
