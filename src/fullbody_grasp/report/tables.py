"""The paper's tables regenerated from our metrics files (layout: ``eval.results``).

| file | paper | rows <- metrics file (phase) |
|---|---|---|
| tab_evaluation.tex | Tab. 1 | GT, GOAL, Ours on goal_test (approaching); GT, IMoS, Ours on s10_test and Ours on goal_test (manipulation) |
| tab_ablation.tex | Tab. 3 | variants none / decoupling / no_tguid / full on goal_test (manipulation): success, TTR |
| tab_no_smoothing.tex | Tab. 4 (supp.) | full, unsmoothed vs smoothed, the three blocks of Tab. 1 |
| tab_trajectory_per_object.tex | Tab. 5 (supp.) | full on goal_test, per object: success, TTR |
| tab_related.txt / .tex | Tab. 2 | the paper's method comparison (a literature table: printed, not computed) |
| tab_gt_diagnostics.tex | (none) | ground truth per test split: how the success holds ended, "ground truth, replayed" (issue 23) |

Each also exists as ``*_vs_paper.tex`` with the paper's printed numbers (``configs/paper_reported.yaml``)
in columns labelled "paper" beside ours. Bold follows the paper: best among the methods per block
for Success/TTR (higher) and GD/FS/IV/ID (lower); ground-truth rows are references, never bold
nor compared (``Row.ranked``); CR is never bold (the paper bolds none: it does not rank grasps);
Tab. 5 has no bold (the paper has none).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import yaml

from ..config.ablations import Ablations
from ..eval import results
from .budget import caption_text, paper_budget, read_budgets
from .latex import Column, Row, Section, document, escape, fmt, render

# Tab. 3's rows and switch columns come from configs/ablations/*.yaml (``config.ablations.ablation_table``) and the
# test splits from the stage registry: the stages pass both in (``load_metrics_set``); "Ours" in Tabs. 1, 4, 5 is
# ``ablations.main`` (base.yaml's variant, the full method).
PAPER_SWITCHES = ("decoupling", "two_stage", "target_guidance")   # the paper's Tab. 3 columns (paper_reported.yaml)


def variant_flags(ab: Ablations, v: str) -> list:
    """Tab. 3's check marks of variant ``v``: its switches (configs/ablations/<v>.yaml), one per column."""
    return list(ab.flags[v])


def paper_ablation_row(ab: Ablations, paper: dict, v: str) -> Optional[dict]:
    """The paper's Tab. 3 row with the same switches as variant ``v``: the paper's columns equal, every other
    column as in the main variant (None: the paper has no such row)."""
    short = {c: c.split(".", 1)[1] for c in ab.columns if c.startswith("variant.")}
    for c in ab.columns:
        if short.get(c) not in PAPER_SWITCHES and ab.flag(v, c) != ab.flag(ab.main, c):
            return None
    want = [(short[c], ab.flag(v, c)) for c in ab.columns if short.get(c) in PAPER_SWITCHES]
    rows = [r for r in paper["tab_ablation"] if all(bool(r[k]) == f for k, f in want)]
    return rows[0] if rows else None


ABLATION_SPLIT = "goal_test"     # Tab. 3's full row (0.79 / 0.85) is Tab. 1's GOAL-test manipulation row
PER_OBJECT_SPLIT = "goal_test"   # Tab. 5: "our method on the GOAL test set"
TABLES = ["tab_evaluation", "tab_ablation", "tab_no_smoothing", "tab_trajectory_per_object"]


@dataclass
class MetricsSet:
    """Every metrics document a table may use (None where the file is absent), with the variants (``ablations``)
    and test splits they were read for."""
    profile: str
    eval_root: Path
    ablations: Ablations
    splits: list
    ours: dict = field(default_factory=dict)           # (variant, split) -> doc
    ground_truth: dict = field(default_factory=dict)   # split -> doc
    baselines: dict = field(default_factory=dict)      # (name, split) -> doc
    budgets: list = field(default_factory=list)        # budget.StageBudget of every training stage found
    paper_budget: Optional[object] = None              # budget.PaperBudget (configs/profiles/paper.yaml)

    def budget_text(self, variants: list) -> str:
        """The caption sentence: the training budget behind the rows of ``variants`` (budget.caption_text)."""

        return caption_text(self.budgets, variants, self.paper_budget)

    @property
    def variants(self) -> list:
        return list(self.ablations.variants)

    @property
    def main(self) -> str:
        return self.ablations.main

    def found(self) -> list[dict]:
        return [d for d in [*self.ours.values(), *self.ground_truth.values(), *self.baselines.values()] if d]


def load_metrics_set(eval_root: Path, profile: str, baselines: list, ablations: Ablations, splits: list) -> MetricsSet:
    """Read results/<profile>/eval/** (``baselines``: [[name, phase, split], ...] = cfg.eval.baselines;
    ``ablations``: ``config.ablations.ablation_table()``; ``splits``: the test splits, ``pipeline.registry.TEST_SPLITS``)."""
    ms = MetricsSet(profile=profile, eval_root=Path(eval_root), ablations=ablations, splits=list(splits))
    for v in ms.variants:
        for s in ms.splits:
            ms.ours[(v, s)] = results.load(results.ours_path(eval_root, v, s))
    for s in ms.splits:
        ms.ground_truth[s] = results.load(results.ground_truth_path(eval_root, s))
    for name, _phase, split in baselines:
        ms.baselines[(name, split)] = results.load(results.baseline_path(eval_root, name, split))

    ms.budgets = read_budgets(Path(eval_root).parent)     # results/<p>/{priors,hoi}/**/summary.json
    ms.paper_budget = paper_budget()
    return ms


def load_paper_reported(path: Path) -> dict:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: the paper's numbers are missing; restore configs/paper_reported.yaml "
                                f"from git or set eval.paper_reported")
    data = yaml.safe_load(path.read_text())
    for key in ("tab_evaluation", "tab_ablation", "tab_no_smoothing", "tab_trajectory_per_object", "tab_related"):
        if key not in (data or {}):
            raise ValueError(f"{path}: missing table '{key}'")
    return data


def _values(doc: Optional[dict], phase: str, group: str = "phases") -> Optional[dict]:
    """Metric values of one phase; None = not provided; {} = provided but phase not scored."""
    if doc is None or not doc.get("provided", False):
        return None
    return dict((doc.get(group) or {}).get(phase) or {})


def _sources(docs: list) -> str:
    found = sorted({str(d.get("data_source")) for d in docs if d and d.get("provided")})
    return ", ".join(found) if found else "none (no metrics files found)"


def _caption(title: str, ms: MetricsSet, docs: list, paper_table: str, with_paper: bool, note: str = "",
             variants: Optional[list] = None) -> str:
    text = (f"\\textbf{{{title}}} Profile: {escape(ms.profile)}; data: {escape(_sources(docs))}; "
            f"metrics: results/{escape(ms.profile)}/eval. ")
    text += escape(ms.budget_text(variants or [ms.main]).replace("`", ""))
    text += ("--: not applicable or not computed (a zero prints as 0); not provided: no baseline outputs (files) "
             "for that method; not measured: our stage that computes the row has not run; not in split: the object "
             "has no clip in our test split. ")
    if with_paper:
        text += f"Columns ``paper'': the numbers printed in Braun et al., 3DV 2024, {paper_table} (GRAB data). "
    return text + note


def _gd_cell(values: dict, decimals: int) -> Optional[str]:
    gd = fmt(values.get("gd"), decimals)
    if gd is None:
        return None
    sim = fmt(values.get("gd_sim"), decimals)
    return f"{gd}/{sim}*" if sim is not None else gd


EVAL_COLUMNS = [
    Column("success", r"Success ($\uparrow$)", 2, "higher"),
    Column("gd", r"GD [mm] ($\downarrow$)", 1, "lower", _gd_cell),
    Column("fs", r"FS [\%] ($\downarrow$)", 1, "lower"),
    Column("iv", r"IV [cm$^3$] ($\downarrow$)", 2, "lower"),
    Column("id", r"ID [mm] ($\downarrow$)", 1, "lower"),
    Column("ttr", r"TTR ($\uparrow$)", 2, "higher"),
    Column("cr", "CR", 3, None),
]
NOSMOOTH_COLUMNS = [c for c in EVAL_COLUMNS if c.key in ("gd", "fs", "iv", "id", "cr")]
NOSMOOTH_COLUMNS = [Column("gd", c.header, c.decimals, c.better) if c.key == "gd" else c for c in NOSMOOTH_COLUMNS]
SUCCESS_TTR = [Column("success", r"Success $\uparrow$", 2, "higher"), Column("ttr", r"TTR $\uparrow$", 2, "higher")]


# Tab. 1's rows: (row id = its key in paper_reported.yaml's tab_evaluation, section, group, label, method, split,
# phase); method "ours" = ms.main's rollouts, "ground_truth" = the test clips, else a baseline's name
EVAL_ROWS = [("approaching/ground_truth", "Approaching", 0, "Ground-truth", "ground_truth", "goal_test", "approaching"),
             ("approaching/goal", "Approaching", 0, "GOAL", "goal", "goal_test", "approaching"),
             ("approaching/ours", "Approaching", 0, "Ours", "ours", "goal_test", "approaching"),
             ("manipulation_s10/ground_truth", "Manipulation", 0, "Ground-truth (S10 test set)", "ground_truth",
              "s10_test", "manipulation"),
             ("manipulation_s10/imos", "Manipulation", 0, "IMoS (S10 test set)", "imos", "s10_test", "manipulation"),
             ("manipulation_s10/ours", "Manipulation", 0, "Ours (S10 test set)", "ours", "s10_test", "manipulation"),
             ("manipulation_goal/ours", "Manipulation", 1, "Ours (GOAL test set)", "ours", "goal_test", "manipulation")]


def row_doc(ms: MetricsSet, method: str, split: str) -> Optional[dict]:
    """The metrics document of ``method`` ("ours": ``ms.main``, "ground_truth", a baseline) on ``split``."""
    if method == "ours":
        return ms.ours.get((ms.main, split))
    if method == "ground_truth":
        return ms.ground_truth.get(split)
    return ms.baselines.get((method, split))


def evaluation_rows(ms: MetricsSet, paper: dict) -> list:
    """Tab. 1's rows: [(section, group, label, our doc, our values | None, paper values)]."""
    P = paper["tab_evaluation"]
    out = []
    for rid, sec, g, name, method, split, phase in EVAL_ROWS:
        block, who = rid.split("/")
        doc = row_doc(ms, method, split)
        out.append((sec, g, name, doc, _values(doc, phase), P[block][who]))
    return out


def tab_evaluation(ms: MetricsSet, paper: dict, with_paper: bool = False) -> str:
    """Tab. 1: phases x methods x Success/GD/FS/IV/ID/TTR/CR."""
    sections: dict = {}
    docs = []
    for sec, g, name, doc, values, pv in evaluation_rows(ms, paper):
        docs.append(doc)
        provided = doc is not None and doc.get("provided", False)
        # beside the paper's columns the row stays, so its label says when ours is missing
        missing = "not provided" if name.split(" (")[0] in ("GOAL", "IMoS") else "not measured"
        label = name if provided or not with_paper else f"{name} [{missing}]"
        groups = sections.setdefault(sec, [])
        while len(groups) <= g:
            groups.append([])
        groups[g].append(Row([label], values, pv, missing, ranked=not name.startswith("Ground-truth")))
    note = (f"Ours: variant {escape(ms.main)}. * GD in SMPL-X space / measured in the simulator. Approaching rows: GOAL test "
            "set. Ground-truth rows: every test clip of the split (Ours: the first eval.max\\_test\\_clips), "
            "test clips never selected by a simulator test; GD, FS, IV, ID, CR on the clips as recorded (neutral "
            "body, before the per-frame ground alignment). Success of kinematic rows (ground truth, GOAL, IMoS): "
            "approaching: the grasp frame the phase ends with (first contact), manipulation: the last frame, "
            "initialised in the simulator without a table, PD holding the input pose (fingers included, no extra "
            "closure), root free; success = the contact sensor reports hand contact and no object-floor contact "
            "for 0.5 s. Success of Ours: object touching the hand and neither table nor floor (contact sensor) "
            "for 0.5 s consecutive in the rollout. Bold: best among methods per block; ground-truth rows are "
            "references, never bold.")
    cap = _caption("Evaluation (Tab. 1).", ms, docs, "Tab. 1", with_paper, note)
    return render(EVAL_COLUMNS, ["Method"], [Section(t, gs) for t, gs in sections.items()], cap,
                  "tab:motion_synthesis" + ("_vs_paper" if with_paper else ""), with_paper, star=True)


_CHECK, _CROSS = r"$\checkmark$", r"$\times$"


def tab_ablation(ms: MetricsSet, paper: dict, with_paper: bool = False) -> str:
    """Tab. 3: the four variants' success and TTR (GOAL test set, manipulation)."""
    rows, docs = [], []
    ab = ms.ablations
    for v in ms.variants:
        doc = ms.ours.get((v, ABLATION_SPLIT))
        docs.append(doc)
        rows.append(Row([_CHECK if f else _CROSS for f in variant_flags(ab, v)], _values(doc, "manipulation"),
                        paper_ablation_row(ab, paper, v), "not measured"))
    note = (f"Rows: variants {escape(', '.join(ms.variants))} (configs/ablations/), {escape(ABLATION_SPLIT)} split, "
            "manipulation phase.")
    cap = _caption("Ablations (Tab. 3).", ms, docs, "Tab. 3", with_paper, note, variants=ms.variants)
    return render(SUCCESS_TTR, [f"\\textit{{{escape(lab)}}}" for lab in ab.labels()],
                  [Section(None, [rows])], cap, "tab:ablation" + ("_vs_paper" if with_paper else ""), with_paper,
                  lead_align="c")


def tab_no_smoothing(ms: MetricsSet, paper: dict, with_paper: bool = False) -> str:
    """Tab. 4 (supp.): our method with and without Gaussian smoothing."""
    P = paper["tab_no_smoothing"]
    our_g, our_s = ms.ours.get((ms.main, "goal_test")), ms.ours.get((ms.main, "s10_test"))

    def pair(name, doc, phase, key):
        return [Row([f"Ours w/o smoothing{name}"], _values(doc, phase, "phases_unsmoothed"), P[key]["ours_without_smoothing"],
                    "not measured"),
                Row([f"Ours{name}"], _values(doc, phase), P[key]["ours"], "not measured")]
    sections = [Section("Approaching", [pair("", our_g, "approaching", "approaching")]),
                Section("Manipulation", [pair(" (S10 test set)", our_s, "manipulation", "manipulation_s10"),
                                         pair(" (GOAL test set)", our_g, "manipulation", "manipulation_goal")])]
    note = "Success and TTR are measured in the simulator and do not depend on the smoothing."
    cap = _caption("Evaluation without smoothing (Tab. 4, supp.).", ms, [our_g, our_s], "supp. Tab. 4", with_paper, note)
    return render(NOSMOOTH_COLUMNS, ["Method"], sections, cap,
                  "tab:no_smoothing" + ("_vs_paper" if with_paper else ""), with_paper, star=True)


def tab_trajectory_per_object(ms: MetricsSet, paper: dict, with_paper: bool = False) -> str:
    """Tab. 5 (supp.): success and TTR per GOAL test object."""
    P = paper["tab_trajectory_per_object"]
    doc = ms.ours.get((ms.main, PER_OBJECT_SPLIT))
    ours = (doc or {}).get("per_object", {}) if doc and doc.get("provided") else None
    objects = sorted(set(P) | set(ours or {}))
    rows = [[Row([escape(o) if ours is None or o in ours else f"{escape(o)} [not in split]"],
                 None if ours is None else dict(ours.get(o) or {}), P.get(o), "not measured")] for o in objects]
    cols = [Column(c.key, c.header, c.decimals, None) for c in SUCCESS_TTR]   # the paper bolds nothing here
    cap = _caption("Success and trajectory targets reached per object (Tab. 5, supp.).", ms, [doc],
                   "supp. Tab. 5", with_paper, f"Ours: variant {escape(ms.main)}, {escape(PER_OBJECT_SPLIT)} split.")
    return render(cols, ["Object"], [Section(None, rows)], cap,
                  "tab:trajectory_per_object" + ("_vs_paper" if with_paper else ""), with_paper)


_RELATED_COLS = ["Full Body", "Physics", "Whole Interaction", "Dexterous Grasping"]


def tab_related_text(paper: dict) -> str:
    """Tab. 2 as plain text: the paper's method comparison (a literature table, not computed)."""
    rows = paper["tab_related"]
    w = max(len(m) for m in rows) + 2
    out = ["Tab. 2 (method comparison), as printed in Braun et al., 3DV 2024 (not computed by this project)", "",
           "Method".ljust(w) + " | " + " | ".join(_RELATED_COLS)]
    out.append("-" * len(out[-1]))
    for m, flags in rows.items():
        cells = " | ".join(("yes" if f else "no").center(len(c)) for c, f in zip(_RELATED_COLS, flags))
        out.append((m.ljust(w) + " | " + cells).rstrip())
    return "\n".join(out) + "\n"


def tab_related_tex(paper: dict) -> str:
    lines = ["% generated by fullbody_grasp.report.tables; needs booktabs, amssymb", r"\begin{table}[t]", r"\centering",
             r"\begin{tabular}{@{}lcccc@{}}", r"\toprule", "Method & " + " & ".join(_RELATED_COLS) + r" \\ \midrule"]
    for m, flags in paper["tab_related"].items():
        lines.append(escape(m) + " & " + " & ".join(_CHECK if f else _CROSS for f in flags) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}",
              r"\caption{\textbf{Method comparison (Tab. 2).} As printed in the paper; not computed.}",
              r"\label{tab:related_work}", r"\end{table}", ""]
    return "\n".join(lines)


def tab_gt_diagnostics(ms: MetricsSet) -> str:
    """The ground-truth rows' diagnostics (issue 23; not a paper table): per test split the number
    of clips, how the success holds ended, and the "ground truth, replayed" row (the whole clip
    followed in the simulator: object lift, object-to-wrist error against the clip)."""
    def mm(v):
        return "--" if v is None else f"{1000 * float(v):.1f}"

    lines = ["% generated by fullbody_grasp.report.tables; needs booktabs", r"\begin{table}[t]", r"\centering",
             r"\begin{tabular}{@{}lrrrrrrrrrrr@{}}", r"\toprule",
             r"Split & clips & \multicolumn{2}{c}{holds: floor / lost hand} & \multicolumn{2}{c}{held (appr. / manip.)} & "
             r"\multicolumn{2}{c}{held, squeezed* (appr. / manip.)} & "
             r"\multicolumn{2}{c}{replayed lift [mm] sim / clip} & \multicolumn{2}{c}{replayed obj.-wrist err. [mm] mean / end} \\ \midrule"]
    docs = []
    for split in ms.splits:
        doc = ms.ground_truth.get(split)
        docs.append(doc)
        if not doc or not doc.get("provided"):
            lines.append(f"{escape(split)} & \\multicolumn{{11}}{{c}}{{not computed}} \\\\")
            continue
        hold = doc.get("hold") or {}
        h = [hold.get(p) or {} for p in ("approaching", "manipulation")]
        rep = doc.get("replayed") or {}
        floor = sum(x.get("n_touched_floor_or_table", 0) for x in h)
        lost = sum(x.get("n_lost_hand_contact", 0) for x in h)
        held = " / ".join(f"{x.get('n_success', 0)}/{x.get('n_holds', 0)}" if x else "--" for x in h)
        sqd = doc.get("hold_squeezed") or {}
        sq = [f"{x['n_success']}/{x['n_holds']}" if x else "--" for x in (sqd.get(p) for p in ("approaching", "manipulation"))]
        cells = [escape(split), str(doc.get("n_clips", "--")), str(floor) if hold else "--", str(lost) if hold else "--",
                 held.split(" / ")[0], held.split(" / ")[1], *sq, mm(rep.get("object_lift_m")), mm(rep.get("clip_object_lift_m")),
                 mm(rep.get("object_wrist_error_m")), mm(rep.get("final_object_wrist_error_m"))]
        lines.append(" & ".join(cells) + r" \\")
    cap = _caption("Ground-truth diagnostics (not a paper table).", ms, docs, "", False,
                   "Holds: the success holds of Tab. 1's ground-truth rows (one per clip and phase), counted by how "
                   "they ended: the object touched the floor, the hand lost contact (contact sensor), and held/total. "
                   "* Squeezed: the same holds with the finger PD targets closed eval.hold\\_diagnostic\\_close\\_offset\\_rad "
                   "beyond the pose: NOT the paper's protocol, shown only to measure what a squeeze changes. "
                   "Replayed: the whole clip followed in the simulator (root kinematic along the clip, PD targets = the "
                   "clip's joint angles, object free on the table; the first eval.replay\\_max\\_clips clips of the split); lift = highest object origin above its start, "
                   "simulated vs in the clip; object-to-wrist error = $|(o-w)_{sim} - (o-w)_{clip}|$, mean from first "
                   "contact on and at the last frame.")
    lines += [r"\bottomrule", r"\end{tabular}", f"\\caption{{{cap}}}", r"\label{tab:gt_diagnostics}", r"\end{table}", ""]
    return "\n".join(lines)


BUILDERS = {"tab_evaluation": tab_evaluation, "tab_ablation": tab_ablation,
            "tab_no_smoothing": tab_no_smoothing, "tab_trajectory_per_object": tab_trajectory_per_object}


def write_tables(ms: MetricsSet, paper: dict, out_dir: Path) -> list[Path]:
    """Write every table (ours and vs-paper), Tab. 2, and ``tables.tex`` that inputs them all."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for name in TABLES:
        for suffix, wp in (("", False), ("_vs_paper", True)):
            p = out_dir / f"{name}{suffix}.tex"
            p.write_text(BUILDERS[name](ms, paper, with_paper=wp))
            written.append(p)
    (out_dir / "tab_gt_diagnostics.tex").write_text(tab_gt_diagnostics(ms))
    written.append(out_dir / "tab_gt_diagnostics.tex")
    (out_dir / "tab_related.txt").write_text(tab_related_text(paper))
    (out_dir / "tab_related.tex").write_text(tab_related_tex(paper))
    written += [out_dir / "tab_related.txt", out_dir / "tab_related.tex"]
    inputs = [p.stem for p in written if p.suffix == ".tex"]
    (out_dir / "tables.tex").write_text(document(inputs))
    written.append(out_dir / "tables.tex")
    return written
