"""The paper's tables as Markdown for ``reports/<p>/report.md``: the same rows and numbers as the
LaTeX ``*_vs_paper`` tables (``report.tables``; same row builders, same decimals, same bold). Every
metric is a pair of columns, "<metric> ours" and "<metric> paper" (the paper's printed number, GRAB
data): a number from the paper appears only in a column labelled "paper", never in a cell of ours.
"--" where a metric does not apply or was not computed; a row whose metrics file is absent or has no
outputs is labelled "[not provided]". Bold: the best of ours per block, as in the LaTeX tables
(``latex.render``: groups of two or more rows, compared on the printed values; CR and Tab. 5 never).
Every caption names the profile and the data source of the files and which columns are the paper's."""
from __future__ import annotations

from typing import Optional

from . import tables as T
from .latex import MISSING, NOT_PROVIDED, Row, _best, bold_eligible, fmt

_HEAD = {"success": "Success ↑", "gd": "GD [mm] ↓", "fs": "FS [%] ↓", "iv": "IV [cm³] ↓", "id": "ID [mm] ↓",
         "ttr": "TTR ↑", "cr": "CR"}
OURS_LABEL, PAPER_LABEL = "ours", "paper"


def _num(values: Optional[dict], col) -> Optional[str]:
    """The number as the LaTeX column prints it (its own formatter, e.g. GD 'smplx/sim*', else fmt)."""
    if values is None:
        return None
    return col.cell(values, col.decimals) if col.cell is not None else fmt(values.get(col.key), col.decimals)


def _cells(ours: Optional[dict], paper: Optional[dict], cols: list, provided: bool, best: dict) -> list:
    """Per column two cells, [ours, paper]; ours is '--' when not applicable/computed or when the row
    is not provided (the row label then says so), bold when it equals the block's best printed value."""
    out = []
    for c in cols:
        o = _num(ours, c) if provided else None
        if o is not None:
            v, b = ours.get(c.key), best.get(c.key)
            if b is not None and v is not None and bold_eligible(ours) and float(fmt(v, c.decimals)) == b:
                o = f"**{o}**"
        p = _num(paper, c) if paper is not None else None
        out += [o if o is not None else MISSING, p if p is not None else MISSING]
    return out


def _block_best(cols: list, block: list) -> dict:
    """Best printed value of ours per column over a block of (values | None) rows, as the LaTeX bolds."""
    rows = [Row([], v) for v in block]
    return {c.key: _best(c, rows) for c in cols}


def _header(lead: list, cols: list) -> list:
    return lead + [f"{_HEAD[c.key]} {w}" for c in cols for w in (OURS_LABEL, PAPER_LABEL)]


def _label(text: str, provided: bool, why: str = NOT_PROVIDED) -> str:
    """The row label, with why its cells of ours are empty: "[not provided]" only for a baseline without
    files; a row of ours that was not computed says "[not measured: ...]"."""
    return text if provided else f"{text} [{why}]"


BASELINE_ROWS = ("GOAL", "IMoS")


def _why(name: str, doc) -> str:
    """Why a row has no numbers of ours (see ``_label``)."""
    if name.split(" (")[0] in BASELINE_ROWS:
        return NOT_PROVIDED
    if doc is None:
        return "not measured: its evaluate stage has not run"
    return f"not measured: {doc.get('reason') or 'no outputs'}"


def _table(header: list, rows: list) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _caption(title: str, ms: T.MetricsSet, docs: list, paper_table: str, note: str = "", bold: bool = True,
             variants: Optional[list] = None) -> str:
    src = T._sources(docs)
    paper = (f'Columns "… {PAPER_LABEL}": the numbers printed in Braun et al., 3DV 2024, {paper_table}, on GRAB'
             + ("; not comparable with ours, computed on synthetic data" if "synthetic" in src else "")
             + f'. Columns "… {OURS_LABEL}": this pipeline\'s' + ("; bold: the best of ours per block. " if bold else ". "))
    return (f"**{title}** Profile `{ms.profile}`; data: {src}; metrics: `results/{ms.profile}/eval`. "
            + ms.budget_text(variants or [ms.main]) + paper + note
            + f" {MISSING}: not applicable or not computed (a zero prints as 0).").strip() + "\n\n"


def _provided(doc) -> bool:
    return bool(doc) and bool(doc.get("provided"))


def md_evaluation(ms: T.MetricsSet, paper: dict) -> str:
    cols = T.EVAL_COLUMNS
    spec = T.evaluation_rows(ms, paper)
    blocks: dict = {}
    ref = lambda name: name.startswith("Ground-truth")   # noqa: E731  reference rows: never bold nor compared
    for sec, g, name, doc, values, _pv in spec:
        if not ref(name):
            blocks.setdefault((sec, g), []).append(values if _provided(doc) else None)
    best = {k: _block_best(cols, b) for k, b in blocks.items()}
    rows = [[_label(f"{sec}: {name}", _provided(doc), _why(name, doc))] + _cells(values, pv, cols, _provided(doc),
                                                                {} if ref(name) else best[(sec, g)])
            for sec, g, name, doc, values, pv in spec]
    note = (f"Ours = variant {ms.main}. *GD in SMPL-X space / in the simulator. Ground-truth rows (references, never "
            "bold): every test clip, none selected by a simulator test; GD/FS/IV/ID/CR on the clips as recorded "
            "(before the per-frame ground alignment). Success of kinematic rows (ground truth, baselines): the grasp "
            "frame the approaching phase ends with / the last frame, initialised in the simulator without a table, "
            "PD holding the input pose (fingers included), object not dropped (contact sensor: hand contact, no "
            "floor contact) for 0.5 s. Success of ours: object touching the hand and neither table nor floor for "
            "0.5 s (contact sensor). Diagnostics of the ground truth (how the holds ended, the clip replayed in the "
            "simulator): paper_tables/<p>/tab_gt_diagnostics.tex.")
    return (_caption("Tab. 1, evaluation.", ms, [d for _s, _g, _n, d, _v, _p in spec], "Tab. 1", note)
            + _table(_header(["Method"], cols), rows))


def md_ablation(ms: T.MetricsSet, paper: dict) -> str:
    ab = ms.ablations
    docs = [ms.ours.get((v, T.ABLATION_SPLIT)) for v in ms.variants]
    vals = [T._values(d, "manipulation") for d in docs]
    best = _block_best(T.SUCCESS_TTR, vals)
    rows = []
    for v, doc, val in zip(ms.variants, docs, vals):
        p = T.paper_ablation_row(ab, paper, v)
        flags = ["✓" if f else "✗" for f in T.variant_flags(ab, v)]
        rows.append([_label(f"`{v}`", _provided(doc), _why(v, doc))] + flags + _cells(val, p, T.SUCCESS_TTR, _provided(doc), best))
    return (_caption("Tab. 3, ablations.", ms, docs, "Tab. 3", f"{T.ABLATION_SPLIT}, manipulation phase.",
                     variants=ms.variants)
            + _table(_header(["Variant"] + ab.labels(), T.SUCCESS_TTR), rows))


def md_no_smoothing(ms: T.MetricsSet, paper: dict) -> str:
    P = paper["tab_no_smoothing"]
    cols = T.NOSMOOTH_COLUMNS
    our_g, our_s = ms.ours.get((ms.main, "goal_test")), ms.ours.get((ms.main, "s10_test"))
    rows = []
    for label, doc, phase, key in (("Approaching", our_g, "approaching", "approaching"),
                                   ("Manipulation (S10 test set)", our_s, "manipulation", "manipulation_s10"),
                                   ("Manipulation (GOAL test set)", our_g, "manipulation", "manipulation_goal")):
        pair = [(suffix, T._values(doc, phase, group), P[key][pk])                 # a block: w/o, with smoothing
                for suffix, group, pk in ((" w/o smoothing", "phases_unsmoothed", "ours_without_smoothing"),
                                          ("", "phases", "ours"))]
        best = _block_best(cols, [v for _s, v, _p in pair])
        rows += [[_label(f"{label}: Ours{suffix}", _provided(doc), _why("Ours", doc))]
                 + _cells(vals, pv, cols, _provided(doc), best)
                 for suffix, vals, pv in pair]
    note = "Success and TTR are measured in the simulator and do not depend on the smoothing."
    return (_caption("Tab. 4 (supp.), without smoothing.", ms, [our_g, our_s], "supp. Tab. 4", note)
            + _table(_header(["Method"], cols), rows))


def md_per_object(ms: T.MetricsSet, paper: dict) -> str:
    P = paper["tab_trajectory_per_object"]
    doc = ms.ours.get((ms.main, T.PER_OBJECT_SPLIT))
    ours = (doc or {}).get("per_object", {}) if _provided(doc) else {}
    why_doc = _why("Ours", doc)

    def why(o):   # an object of the paper's table without a clip in our split is not a missing file
        return why_doc if not _provided(doc) else f"not in our {T.PER_OBJECT_SPLIT} split"
    rows = [[_label(o, _provided(doc) and o in ours, why(o))]
            + _cells(ours.get(o), P.get(o), T.SUCCESS_TTR, _provided(doc) and o in ours, {})   # the paper bolds none
            for o in sorted(set(P) | set(ours))]
    return (_caption("Tab. 5 (supp.), per object.", ms, [doc], "supp. Tab. 5",
                     f"Ours: variant {ms.main}, {T.PER_OBJECT_SPLIT}. No bold (the paper has none).", bold=False)
            + _table(_header(["Object"], T.SUCCESS_TTR), rows))


def md_related(paper: dict) -> str:
    rows = [[m] + ["✓" if f else "✗" for f in flags] for m, flags in paper["tab_related"].items()]
    return ("**Tab. 2, method comparison**, as printed in the paper (a literature table, not computed).\n\n"
            + _table(["Method"] + T._RELATED_COLS, rows))


def all_tables(ms: T.MetricsSet, paper: dict) -> list[tuple[str, str]]:
    return [("Tab. 1: evaluation", md_evaluation(ms, paper)), ("Tab. 2: method comparison", md_related(paper)),
            ("Tab. 3: ablations", md_ablation(ms, paper)), ("Tab. 4: without smoothing", md_no_smoothing(ms, paper)),
            ("Tab. 5: per object", md_per_object(ms, paper))]


def md_prior_skill(m: Optional[dict]) -> str:
    """The priors' own skill (stage evaluate_priors, ``reports/<p>/priors/metrics.json``) as two
    small tables; "not provided" when the stage has not run."""
    if not m:
        return "Not provided (the evaluate_priors stage has not run for this profile).\n"

    def f(v, nd=3):
        return "--" if v is None else (f"{v:.{nd}f}" if isinstance(v, float) else str(v))

    b = m["body"]
    within = [k for k in b["root_error"] if k.startswith("within_")]
    head = ["body prior, held-out random targets", "median (m)", "p90 (m)"] + [k.replace("_", " ") for k in within] + ["n"]
    rows = []
    why0 = (f"not measured (n = 0: no target was held to the end of its {f(b.get('target_hold_s'), 1)} s hold; "
            f"{b.get('falls', '?')} of {b.get('episodes', '?')} episodes fell)")
    for key, lab in (("root_error", "root error at the end of the hold"), ("root_distance_at_draw", "root distance when drawn"),
                     ("wrist_error", "wrist error at the end of the hold"), ("wrist_distance_at_draw", "wrist distance when drawn")):
        s = b[key]
        if not s.get("n"):
            rows.append([lab, why0] + [""] * (len(head) - 3) + ["0"])
            continue
        rows.append([lab, f(s["median_m"]), f(s["p90_m"])] + [f(s[k], 2) for k in within] + [f(s["n"])])
    out = [_table(head, rows),
           f"Fall rate: {f(b['fall_rate'], 3)} ({b['falls']} of {b['episodes']} episodes); each target held "
           f"{f(b['target_hold_s'], 1)} s.", ""]
    st, g = m["hand"]["style"], m["hand"]["grasp"]
    out += [_table(["hand prior", "ours"], [
        [f"discriminator D on held-out reference pairs ({m['hand']['heldout_split']})", f(st["disc_reference_mean"])],
        ["discriminator D on the prior's own rollouts", f(st["disc_rollout_mean"])],
        [f"grasp closure: latents ending with >= {g['min_contacts']} finger-object contacts (object `{g['object']}`)",
         f(g["closure_rate"], 2)],
        ["grasp closure of the open hand held still (placement alone)", f(g["closure_rate_open_hand"], 2)],
        *([["grasp closure of each reference's own grasp pose, PD-driven (what a prior reproducing the "
            "references' grasps would score)", f(g["closure_rate_reference_pose"], 2)]]
          if g.get("closure_rate_reference_pose") is not None else []),
        ["mean finger-object contacts at the end (prior / open hand)",
         f"{f(g['mean_finger_contacts'], 1)} / {f(g['mean_finger_contacts_open_hand'], 1)}"]])]
    out.append(f"Profile {m['profile']}, data {m['data_source']}; held-out seed {m['heldout_seed']}.")
    return "\n".join(out) + "\n"
