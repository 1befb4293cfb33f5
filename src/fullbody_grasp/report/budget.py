"""The training budget behind a report's numbers: iterations, env-steps and device of every training
stage, read from the stages' own ``summary.json`` (and the resolved config in ``provenance.json``
beside it), compared with the paper's budget (the ``paper`` profile: 40k prior / 190k HOI iterations,
Sec. 5.1).

Every report and table caption states it (issue 27): a success of 0.00 against the paper's 0.79
means something else after 4 iterations than after 190,000.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..files import read_json
from ..config import load_config

PRIORS = ("body", "hand", "fullbody")
HOI_STAGES = (1, 2)
FAR_BELOW = 0.1       # a budget under 10 % of the paper's iterations is "far below" it


@dataclass
class StageBudget:
    stage: str                    # "body prior", "HOI stage 1"
    kind: str                     # "prior" | "hoi"
    variant: Optional[str]        # HOI: the ablation variant
    iterations: Optional[int]
    num_envs: Optional[int]
    steps_per_env: Optional[int]
    device: Optional[str]
    wall_s: Optional[float]
    summary: Path

    @property
    def env_steps(self) -> Optional[int]:
        if None in (self.iterations, self.num_envs, self.steps_per_env):
            return None
        return int(self.iterations) * int(self.num_envs) * int(self.steps_per_env)


def _int(v) -> Optional[int]:
    return None if v is None else int(v)


def _one(summary: Path, stage: str, kind: str, variant: Optional[str], section: str) -> StageBudget:
    s = read_json(summary, "a training summary")
    prov = summary.with_name("provenance.json")
    cfg = read_json(prov, "a provenance file").get("config", {}) if prov.is_file() else {}
    steps = ((cfg.get(section) or {}).get("ppo") or {}).get("num_steps_per_env")
    return StageBudget(stage, kind, variant, _int(s.get("iterations")), _int(s.get("num_envs")), _int(steps),
                       s.get("device"), s.get("wall_s"), summary)


def read_budgets(results_root: Path) -> list[StageBudget]:
    """Every finished training stage under ``results/<p>`` (priors, then HOI per variant and stage)."""
    root = Path(results_root)
    out = []
    for k in PRIORS:
        f = root / "priors" / k / "summary.json"
        if f.is_file():
            out.append(_one(f, f"{k} prior", "prior", None, f"{k}_prior"))
    for vdir in sorted(p for p in (root / "hoi").glob("*") if p.is_dir() and not p.name.startswith(".")):
        for n in HOI_STAGES:
            f = vdir / f"stage{n}" / "summary.json"
            if f.is_file():
                out.append(_one(f, f"HOI stage {n}", "hoi", vdir.name, "hoi"))
    return out


@dataclass
class PaperBudget:
    prior_iterations: int
    prior_envs: int
    hoi_iterations: int           # both HOI stages together
    hoi_envs: int
    steps_per_env: int


def paper_budget() -> PaperBudget:
    """The paper's scale, from configs/profiles/paper.yaml (the values of Sec. 5.1)."""

    c = load_config("paper", None)
    return PaperBudget(c.body_prior.max_iterations, c.body_prior.num_envs, c.hoi.max_iterations, c.hoi.num_envs,
                       c.hoi.ppo.num_steps_per_env)


def _n(v) -> str:
    if v is None:
        return "?"
    v = float(v)
    for div, suf in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(v) >= div:
            return f"{v / div:.3g}{suf}"
    return f"{v:.0f}"


def _devices(bs: list[StageBudget]) -> str:
    return "/".join(sorted({str(b.device) for b in bs if b.device})) or "unknown device"


def _hoi_of(budgets: list[StageBudget], variant: str) -> list[StageBudget]:
    return [b for b in budgets if b.kind == "hoi" and b.variant == variant]


def hoi_iterations(budgets: list[StageBudget], variant: str) -> Optional[int]:
    its = [b.iterations for b in _hoi_of(budgets, variant)]
    return None if not its or None in its else sum(its)


def stage_line(b: StageBudget) -> str:
    """'4 it. x 8 envs x 32 steps = 1.02k env-steps, cpu' (no wall time: it differs between two runs of the same
    code, and the committed report must be reproduced byte for byte; it stays in each summary.json)."""
    return (f"{b.iterations if b.iterations is not None else '?'} it. x {b.num_envs or '?'} envs x "
            f"{b.steps_per_env or '?'} steps = {_n(b.env_steps)} env-steps, {b.device or 'unknown device'}")


def caption_text(budgets: list[StageBudget], variants: list[str], paper: Optional[PaperBudget] = None) -> str:
    """One sentence for a table caption: the budget of the priors and of the HOI policies of ``variants``."""
    if not budgets:
        return "Training budget: unknown (no training summaries found; the training stages have not run). "
    pri = [b for b in budgets if b.kind == "prior"]
    parts = []
    if pri:
        its = sorted({b.iterations for b in pri if b.iterations is not None})
        parts.append(f"priors {'/'.join(map(str, its)) or '?'} it. ({', '.join(b.stage.split()[0] for b in pri)}; "
                     f"{_n(sum(b.env_steps or 0 for b in pri))} env-steps in all)")
    for v in variants:
        hs = _hoi_of(budgets, v)
        if hs:
            parts.append(f"HOI `{v}` {' + '.join(str(b.iterations) for b in hs)} it. (stage "
                         f"{' + '.join(b.stage[-1] for b in hs)}; {_n(sum(b.env_steps or 0 for b in hs))} env-steps)")
        else:
            parts.append(f"HOI `{v}`: not trained")
    text = f"Training budget: {'; '.join(parts)}; device {_devices(budgets)}"
    if paper is not None:
        text += f"; the paper: {_n(paper.prior_iterations)} prior / {_n(paper.hoi_iterations)} HOI iterations"
    return text + ". "


def far_below(budgets: list[StageBudget], paper: PaperBudget, variant: str) -> bool:
    pri = [b.iterations for b in budgets if b.kind == "prior" and b.iterations is not None]
    hoi = hoi_iterations(budgets, variant)
    return (not pri or max(pri) < FAR_BELOW * paper.prior_iterations
            or hoi is None or hoi < FAR_BELOW * paper.hoi_iterations)


def first_paragraph(budgets: list[StageBudget], paper: PaperBudget, variant: str, profile: str) -> str:
    """What the report's first paragraph says about the budget (a warning when it is far below the paper's)."""
    if not budgets:
        return (f"**Training budget: unknown.** No training summaries under `results/{profile}` (the training "
                "stages have not run), so no number below comes from a trained policy.")
    pri = [b for b in budgets if b.kind == "prior"]
    pri_its = max((b.iterations for b in pri if b.iterations is not None), default=None)
    hoi = hoi_iterations(budgets, variant)
    hs = _hoi_of(budgets, variant)
    pri_txt = (f"the priors {pri_its} iterations each ({_n(max((b.env_steps or 0 for b in pri), default=0))} "
               "env-steps)" if pri_its is not None else "no prior")
    hoi_txt = (f"the HOI policy (`{variant}`) {hoi} iterations over its two stages "
               f"({_n(sum(b.env_steps or 0 for b in hs))} env-steps)" if hoi is not None
               else f"no HOI policy (`{variant}`) yet")
    what = f"{pri_txt} and {hoi_txt}, on {_devices(budgets)}"
    paper_txt = (f"the paper's {paper.prior_iterations:,} prior and {paper.hoi_iterations:,} HOI iterations "
                 f"({_n(paper.prior_iterations * paper.prior_envs * paper.steps_per_env)} and "
                 f"{_n(paper.hoi_iterations * paper.hoi_envs * paper.steps_per_env)} env-steps; Sec. 5.1)")
    if far_below(budgets, paper, variant):
        pct = [f"{100 * a / b:.2g} %" for a, b in ((pri_its, paper.prior_iterations), (hoi, paper.hoi_iterations))
               if a is not None]
        return (f"**Training budget far below the paper's.** This profile trained {what}, against {paper_txt}: "
                f"{' and '.join(pct) or 'a fraction'} of it. At this budget the policies have not learned the task, "
                "so the policy rows below (success, TTR, GD, ...) show that the pipeline runs end to end and how an "
                "untrained policy scores; they say nothing about how well the method works. Per stage: "
                "see *Training budget* below.")
    return f"**Training budget.** This profile trained {what}, against {paper_txt}."


def section(budgets: list[StageBudget], paper: PaperBudget, repo_root: Optional[Path] = None) -> str:
    """A Markdown table: one row per training stage."""
    if not budgets:
        return "No training summaries found (the training stages have not run).\n"
    # no wall-time column: it differs between two runs of the same code (the committed report is reproduced
    # byte for byte, issue 23); each stage's summary.json keeps its wall_s
    head = "| stage | variant | iterations | worlds | steps/iteration | env-steps | device | summary |"
    rows = [head, "|---|---|---|---|---|---|---|---|"]
    for b in budgets:
        path = b.summary
        if repo_root is not None:
            try:
                path = b.summary.resolve().relative_to(Path(repo_root).resolve())
            except ValueError:
                pass
        rows.append(f"| {b.stage} | {b.variant or '--'} | {b.iterations if b.iterations is not None else 'not recorded'}"
                    f" | {b.num_envs or 'not recorded'} | {b.steps_per_env or 'not recorded'} | "
                    f"{_n(b.env_steps) if b.env_steps is not None else 'not recorded'} | {b.device or 'not recorded'} | "
                    f"`{path}` |")
    rows.append(f"| the paper (Sec. 5.1): each prior | | {paper.prior_iterations:,} | {paper.prior_envs:,} | "
                f"{paper.steps_per_env} | {_n(paper.prior_iterations * paper.prior_envs * paper.steps_per_env)} | "
                "GPU | |")
    rows.append(f"| the paper (Sec. 5.1): HOI, both stages | | {paper.hoi_iterations:,} | {paper.hoi_envs:,} | "
                f"{paper.steps_per_env} | {_n(paper.hoi_iterations * paper.hoi_envs * paper.steps_per_env)} | "
                "GPU | |")
    return "\n".join(rows) + "\n"
