"""The stage registry: the one source of truth for the DAG.

The Snakefile builds its rules from ``concrete_stages(profile)``; ``dvc.yaml`` is generated from
``concrete_stages(DVC_PROFILE)`` by ``fbg dvc-gen``. A stage is declared once, with path templates
that may use ``{p}`` (profile), ``{v}`` (ablation variant) and ``{s}`` (test split); a stage with
variants/splits expands into one concrete stage per combination.

To add a stage: write ``stages/<name>.py`` (a thin command: read config, call the library, write
outputs), append a ``Stage`` to ``STAGES`` below, run ``fbg dvc-gen`` and commit ``dvc.yaml``.
``tests/pipeline/test_pipeline.py`` fails while ``dvc.yaml`` is stale.

To add an ablation variant: write ``configs/ablations/<name>.yaml`` (its ``variant`` switches and any
other key of ``config.ablations.ABLATION_KEYS``), run
``fbg dvc-gen``: the variants, their prior dependencies (``variant.decoupling``), the DAG, dvc.yaml,
the tables and the report all derive from the variant files (``tests/pipeline/test_pipeline_variants.py``).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field, replace
from typing import Optional

from ..config.ablations import ablation_table
from ..config.loader import load_config
from ..data.splits import SPLITS as DATA_SPLITS

# the profile whose stages dvc.yaml records (the default job; see README "DVC")
DVC_PROFILE = "smoke"


ABLATIONS = ablation_table(DVC_PROFILE)          # Tab. 3's rows and switch columns, from configs/ablations/*.yaml
VARIANT_SWITCHES = {v: load_config(DVC_PROFILE, v).variant for v in ABLATIONS.variants}   # name -> VariantConfig
VARIANTS = list(VARIANT_SWITCHES)
# the method itself: base.yaml's variant (Tab. 1/4/5 rows "Ours", the report's videos)
_BASE = load_config(DVC_PROFILE, None)
MAIN_VARIANT = _BASE.variant.name
if MAIN_VARIANT not in VARIANT_SWITCHES:
    raise RuntimeError(f"configs/base.yaml: variant.name = {MAIN_VARIANT!r} has no configs/ablations/{MAIN_VARIANT}.yaml "
                       f"(variants: {', '.join(VARIANTS) or 'none'}); add the file or fix variant.name")
# the test splits (data/splits.py) and the kinematic baseline scored on each (base.yaml eval.baselines, Tab. 1)
TEST_SPLITS = [s for s in DATA_SPLITS if s != "train"]
BASELINE_OF_SPLIT = {split: name for name, _phase, split in _BASE.eval.baselines}
COMMON_DEPS = ["configs/base.yaml", "configs/profiles/{p}.yaml", "src/fullbody_grasp/config"]


@dataclass(frozen=True)
class Resources:
    gpu: int = 0            # scheduling token only: the stage itself picks and checks the device
    mem_mb: int = 4000
    runtime_min: int = 30   # on the paper profile's hardware; smoke runs take seconds to minutes
    threads: int = 1


@dataclass(frozen=True)
class Stage:
    name: str
    doc: str
    deps: list                      # input paths (templates), incl. code
    outs: list                      # output paths (templates); a trailing '/' marks a directory
    config_keys: list               # config sections read (recorded as DVC params of base.yaml)
    metrics: list = field(default_factory=list)   # JSON metric files (also outs)
    plots: list = field(default_factory=list)     # image/CSV plot files (also outs)
    variants: bool = False          # one concrete stage per ablation variant
    splits: bool = False            # one concrete stage per test split
    resources: Resources = field(default_factory=Resources)
    extra_args: str = ""
    variant_deps: dict = field(default_factory=dict)  # variant -> extra input templates (that variant only)
    # DVC sharing: a glob of checkpoint files inside the stage's directory outputs of which only the
    # newest (largest number in the name) is cached and pushed; the others stay local (fbg align writes
    # the .dvcignore beside the folder). See README "Sharing results".
    share_latest_only: str = ""
    share_leave_out: str = ""       # a glob of files in its directory outputs that are not shared at all


@dataclass(frozen=True)
class ConcreteStage:
    rule: str                       # unique name: name[__variant][__split]
    stage: str
    cmd: str
    deps: tuple
    outs: tuple
    metrics: tuple
    plots: tuple
    config_keys: tuple
    resources: Resources
    variant: Optional[str]
    split: Optional[str]
    share_latest_only: str = ""
    share_leave_out: str = ""       # a glob of files in its directory outputs that are not shared at all


# ---- what DVC caches (and `fbg push` sends to a remote) ------------------------------------------
# Every output is cached, except under these folders: git carries them (the default job's and the
# committed runs' reports and tables are in the repository; DVC refuses to cache a git-tracked path).
GIT_CARRIED = ("reports/", "paper_tables/")


def dvc_cache(path: str) -> bool:
    """Whether DVC caches this output (so `dvc push` sends it); see docs/decisions.md "Sharing results"."""
    return not path.startswith(GIT_CARRIED)


# the frozen priors each HOI variant drives (variant.decoupling: body + hand, else the full-body prior)
HOI_PRIOR_DEPS = {v: (["results/{p}/priors/body/", "results/{p}/priors/hand/"] if sec.decoupling else
                      ["results/{p}/priors/fullbody/"]) for v, sec in VARIANT_SWITCHES.items()}


def _script(name: str) -> str:
    return f"stages/{name}.py"


STAGES: list[Stage] = [
    Stage(
        name="prepare_body_model",
        doc="SMPL-X model: validate the user's SMPLX_NEUTRAL.npz, or write the synthetic stand-in; render it",
        deps=["src/fullbody_grasp/bodymodel"],
        outs=["results/{p}/body_model/"],
        plots=["reports/{p}/figures/body_model.png"],
        config_keys=["data", "run"],
    ),
    Stage(
        name="prepare_dataset",
        doc="GRAB sequences: index the user's GRAB tree, or generate GRAB-format synthetic sequences",
        # the synthetic generator checks each grasp in the simulator (data/grasp_check.py: humanoid,
        # objects, sim, eval.hold and their config)
        deps=["src/fullbody_grasp/data", "src/fullbody_grasp/humanoid", "src/fullbody_grasp/objects",
              "src/fullbody_grasp/sim", "src/fullbody_grasp/eval/hold.py", "src/fullbody_grasp/eval/grasp_check.py",
              "results/{p}/body_model/"],
        outs=["results/{p}/dataset/"],
        config_keys=["data", "run", "humanoid", "objects", "sim", "eval", "preprocess"],
    ),
    Stage(
        name="preprocess",
        doc="neutral-model motions, ground/object alignment, hand references, refinement, targets, windows",
        deps=["src/fullbody_grasp/data", "results/{p}/body_model/", "results/{p}/dataset/"],
        outs=["results/{p}/preprocessed/"],
        metrics=["results/{p}/preprocessed_summary.json"],
        config_keys=["data", "preprocess", "run"],
    ),
    Stage(
        name="prepare_objects",
        doc="object meshes for simulation: decimation, mass = volume x density, CoACD convex hulls, table box",
        deps=["src/fullbody_grasp/objects", "results/{p}/dataset/"],
        outs=["results/{p}/objects/"],
        config_keys=["objects", "sim"],
    ),
    Stage(
        name="build_humanoid",
        doc="SMPL-X -> simulated humanoid: LBS-weight hull bodies, masses, primitives, data-driven limits, PD gains; MJCF + summary.json",
        deps=["src/fullbody_grasp/humanoid", "results/{p}/body_model/", "results/{p}/preprocessed/"],
        outs=["results/{p}/humanoid/"],
        plots=["reports/{p}/figures/humanoid.png"],
        config_keys=["humanoid"],
    ),
    Stage(
        name="train_hand_prior",
        doc="hand skill prior (Sec. 4.1): ASE on the detached, fixed right hand; checkpoints, resume, curves",
        deps=["src/fullbody_grasp/pipeline/training.py", "src/fullbody_grasp/compose", "src/fullbody_grasp/tasks", "src/fullbody_grasp/rl", "src/fullbody_grasp/sim",
              "results/{p}/humanoid/", "results/{p}/objects/", "results/{p}/preprocessed/"],
        outs=["results/{p}/priors/hand/"],
        plots=["reports/{p}/figures/train_hand_prior.png"],
        share_latest_only="model_*.pt",   # what the HOI stages load (latest_checkpoint)
        config_keys=["hand_prior", "prior_env", "sim", "humanoid", "run"],
        resources=Resources(gpu=1, mem_mb=32000, runtime_min=8640),
    ),
    Stage(
        name="train_body_prior",
        doc="goal-conditioned body skill prior (Sec. 4.1, supp.): ASE + r_xi^b + r_reg^b on the full humanoid",
        deps=["src/fullbody_grasp/pipeline/training.py", "src/fullbody_grasp/compose", "src/fullbody_grasp/tasks", "src/fullbody_grasp/rl", "src/fullbody_grasp/sim",
              "results/{p}/humanoid/", "results/{p}/objects/", "results/{p}/preprocessed/"],
        outs=["results/{p}/priors/body/"],
        plots=["reports/{p}/figures/train_body_prior.png"],
        share_latest_only="model_*.pt",   # what the HOI stages load (latest_checkpoint)
        config_keys=["body_prior", "body_prior_reward", "prior_env", "sim", "humanoid", "run"],
        resources=Resources(gpu=1, mem_mb=32000, runtime_min=8640),
    ),
    Stage(
        name="train_fullbody_prior",
        doc="one full-body prior over body and hand DoF (no-decoupling ablation, Tab. 3 row 1)",
        deps=["src/fullbody_grasp/pipeline/training.py", "src/fullbody_grasp/compose", "src/fullbody_grasp/tasks", "src/fullbody_grasp/rl", "src/fullbody_grasp/sim",
              "results/{p}/humanoid/", "results/{p}/objects/", "results/{p}/preprocessed/"],
        outs=["results/{p}/priors/fullbody/"],
        plots=["reports/{p}/figures/train_fullbody_prior.png"],
        share_latest_only="model_*.pt",   # what the HOI stages load (latest_checkpoint)
        config_keys=["fullbody_prior", "body_prior_reward", "prior_env", "sim", "humanoid", "run"],
        resources=Resources(gpu=1, mem_mb=32000, runtime_min=8640),
    ),
    Stage(
        name="train_hoi_stage1",
        doc="hand-object policy (Sec. 4.2), stage 1: object fixed to the table (free for one-stage variants), over the frozen priors",
        deps=["src/fullbody_grasp/pipeline/training.py", "src/fullbody_grasp/compose", "src/fullbody_grasp/tasks", "src/fullbody_grasp/rl", "src/fullbody_grasp/sim",
              "results/{p}/humanoid/", "results/{p}/objects/", "results/{p}/preprocessed/", "results/{p}/body_model/"],
        outs=["results/{p}/hoi/{v}/stage1/"],
        plots=["reports/{p}/figures/train_hoi_stage1_{v}.png"],
        share_leave_out="model_*.pt",   # optimiser state for resuming; policy.pt is what stage 2 and evaluate load
        config_keys=["hoi", "prior_env", "sim", "humanoid", "run", "variant", "eval"],
        variants=True,
        variant_deps=HOI_PRIOR_DEPS,
        resources=Resources(gpu=1, mem_mb=32000, runtime_min=10080),
    ),
    Stage(
        name="train_hoi_stage2",
        doc="hand-object policy (Sec. 4.2), stage 2: object free, initialised from stage 1's weights",
        deps=["src/fullbody_grasp/pipeline/training.py", "src/fullbody_grasp/compose", "src/fullbody_grasp/tasks", "src/fullbody_grasp/rl", "src/fullbody_grasp/sim",
              "results/{p}/humanoid/", "results/{p}/objects/", "results/{p}/preprocessed/", "results/{p}/body_model/",
              "results/{p}/hoi/{v}/stage1/"],
        outs=["results/{p}/hoi/{v}/stage2/"],
        plots=["reports/{p}/figures/train_hoi_stage2_{v}.png"],
        share_leave_out="model_*.pt",   # optimiser state for resuming; policy.pt is what stage 2 and evaluate load
        config_keys=["hoi", "prior_env", "sim", "humanoid", "run", "variant", "eval"],
        variants=True,
        variant_deps=HOI_PRIOR_DEPS,
        resources=Resources(gpu=1, mem_mb=32000, runtime_min=10080),
    ),
]

# ---- evaluation and reporting (Sec. 5.2-5.3, Tabs. 1-5) -----------------------------------------
# Tab. 1 compares one baseline per test split (BASELINE_OF_SPLIT, from cfg.eval.baselines; evaluate_baselines
# checks a run's config against it): GOAL on the GOAL object split, IMoS on subject s10. "{b}" in a path = the
# split's baseline.
_EVAL_CODE = ["src/fullbody_grasp/eval", "src/fullbody_grasp/sim", "src/fullbody_grasp/humanoid"]
_EVAL_DATA = ["results/{p}/body_model/", "results/{p}/preprocessed/", "results/{p}/dataset/",
              "results/{p}/humanoid/", "results/{p}/objects/"]


def _eval_metrics(variants: bool = True) -> list:
    """Every metrics file of Tab. 1-5 (the inputs of make_tables / make_report)."""
    out = [f"results/{{p}}/eval/ground_truth/{s}/metrics.json" for s in TEST_SPLITS]
    out += [f"results/{{p}}/eval/baselines/{b}/{s}/metrics.json" for s, b in BASELINE_OF_SPLIT.items()]
    if variants and any(st.name == "evaluate" for st in STAGES):
        out += [f"results/{{p}}/eval/{v}/{s}/metrics.json" for v in VARIANTS for s in TEST_SPLITS]
    return out


STAGES += [
    Stage(
        name="evaluate_ground_truth",
        doc="Tab. 1 ground-truth rows: the test clips scored as data (GD/FS/IV/ID/CR; success by PD hold in the sim)",
        deps=_EVAL_CODE + _EVAL_DATA,
        outs=["results/{p}/eval/ground_truth/{s}/per_clip.json", "results/{p}/eval/ground_truth/{s}/provenance.json"],
        metrics=["results/{p}/eval/ground_truth/{s}/metrics.json"],
        config_keys=["eval", "sim", "run"],
        splits=True,
    ),
    Stage(
        name="evaluate",
        doc="our policy per variant x test split: T-pose start, rollout in the sim, SMPL-X + smoothing, Tab. 1/3/4/5 metrics",
        deps=_EVAL_CODE + ["src/fullbody_grasp/compose", "src/fullbody_grasp/tasks", "src/fullbody_grasp/rl"] + _EVAL_DATA
        + ["results/{p}/hoi/{v}/stage2/"],
        outs=["results/{p}/eval/{v}/{s}/per_clip.json", "results/{p}/eval/{v}/{s}/rollouts.npz",
              "results/{p}/eval/{v}/{s}/provenance.json"],
        metrics=["results/{p}/eval/{v}/{s}/metrics.json"],
        config_keys=["eval", "sim", "run", "hoi", "prior_env", "humanoid", "variant"],
        variants=True,
        splits=True,
        resources=Resources(gpu=1, mem_mb=16000, runtime_min=120),
    ),
    Stage(
        name="evaluate_baselines",
        doc="Tab. 1 GOAL/IMoS rows: their generated sequences scored like ours, or 'not provided' without files",
        deps=_EVAL_CODE + _EVAL_DATA,
        outs=["results/{p}/eval/baselines/{b}/{s}/per_clip.json", "results/{p}/eval/baselines/{b}/{s}/provenance.json"],
        metrics=["results/{p}/eval/baselines/{b}/{s}/metrics.json"],
        config_keys=["eval", "sim", "run"],
        splits=True,
    ),
]


# the priors' own skill (issue 13): the first rung before any hand-object training is spent
PRIOR_SKILL_METRICS = "reports/{p}/priors/metrics.json"
PRIOR_SKILL_PLOT = "reports/{p}/priors/skill.png"
STAGES += [
    Stage(
        name="evaluate_priors",
        doc="skill of the frozen priors: body target errors on held-out random targets, fall rate; hand style (D) and grasp-closure probe",
        deps=["src/fullbody_grasp/eval/priors.py", "src/fullbody_grasp/pipeline/training.py", "src/fullbody_grasp/compose",
              "src/fullbody_grasp/tasks",
              "src/fullbody_grasp/rl", "src/fullbody_grasp/sim", "results/{p}/humanoid/", "results/{p}/objects/",
              "results/{p}/preprocessed/", "results/{p}/priors/body/", "results/{p}/priors/hand/"],
        outs=["reports/{p}/priors/provenance.json"],
        metrics=[PRIOR_SKILL_METRICS],
        plots=[PRIOR_SKILL_PLOT],
        config_keys=["prior_eval", "prior_env", "body_prior", "hand_prior", "body_prior_reward", "sim", "humanoid",
                     "hoi", "run"],
    ),
]

# the tables and the report read every metrics file; before `evaluate` is registered the policy
# rows read "not provided" (--allow-missing)
_HAS_EVALUATE = any(st.name == "evaluate" for st in STAGES)
def _train_outs() -> list:
    """The training stages' output folders: their summary.json is the budget every caption states."""
    return [o.replace("{v}", v) for st in STAGES if st.name.startswith("train_") for o in st.outs
            for v in (VARIANTS if "{v}" in o else [""])]


STAGES += [
    Stage(
        name="make_tables",
        doc="the paper's Tabs. 1-5 as LaTeX (ours, and beside the paper's numbers) from the metrics files",
        deps=["src/fullbody_grasp/report", "src/fullbody_grasp/eval/results.py", "configs/paper_reported.yaml",
              "configs/profiles/paper.yaml"]
        + _eval_metrics() + _train_outs(),
        outs=["paper_tables/{p}/"],
        config_keys=["eval"],
        extra_args="" if _HAS_EVALUATE else "--allow-missing",
    ),
    Stage(
        name="make_report",
        doc="reports/<p>/report.md: the tables (Markdown), training curves, per-object bars, a GIF per test split",
        deps=["src/fullbody_grasp/report", "src/fullbody_grasp/eval/results.py", "src/fullbody_grasp/eval/rollout.py",
              "configs/paper_reported.yaml", "results/{p}/preprocessed/", "results/{p}/objects/"]
        + _eval_metrics()
        + ([f"results/{{p}}/eval/{MAIN_VARIANT}/{s}/rollouts.npz" for s in TEST_SPLITS] if _HAS_EVALUATE else [])
        + [pl.replace("{v}", v) for st in STAGES if st.name.startswith("train_") for pl in st.plots
           for v in (VARIANTS if "{v}" in pl else [""])]
        + [PRIOR_SKILL_METRICS, PRIOR_SKILL_PLOT] + ["configs/profiles/paper.yaml"] + _train_outs(),
        outs=["reports/{p}/report.md", "reports/{p}/videos/"],
        plots=["reports/{p}/figures/eval/per_object.png", "reports/{p}/figures/eval/metrics_vs_paper.png"],
        config_keys=["eval", "report", "sim"],
    ),
]


def _fmt(t: str, p: str, v: Optional[str], s: Optional[str]) -> str:
    b = BASELINE_OF_SPLIT.get(s or "", "")
    return t.replace("{p}", p).replace("{v}", v or "").replace("{s}", s or "").replace("{b}", b)


def _resources(r: Resources, profile: str) -> Resources:
    """The smoke profile runs on CPU (run.device: cpu): its jobs take no GPU token."""
    return Resources(0, r.mem_mb, r.runtime_min, r.threads) if profile == "smoke" and r.gpu else r


def concrete_stages(profile: str, stages: Optional[list] = None) -> list[ConcreteStage]:
    out = []
    for st in stages if stages is not None else STAGES:
        vs = VARIANTS if st.variants else [None]
        ss = TEST_SPLITS if st.splits else [None]
        for v, s in itertools.product(vs, ss):
            rule = st.name + (f"__{v}" if v else "") + (f"__{s}" if s else "")
            args = f"--profile {profile}" + (f" --variant {v}" if v else "") + (f" --split {s}" if s else "")
            if st.extra_args:
                args += " " + st.extra_args
            deps = [_script(st.name)] + [_fmt(d, profile, v, s) for d in COMMON_DEPS + st.deps]
            if v:
                deps.append(_fmt("configs/ablations/{v}.yaml", profile, v, s))
                deps += [_fmt(d, profile, v, s) for d in st.variant_deps.get(v, [])]
            out.append(ConcreteStage(
                rule=rule, stage=st.name, cmd=f"python {_script(st.name)} {args}",
                deps=tuple(dict.fromkeys(deps)),
                outs=tuple(_fmt(o, profile, v, s) for o in st.outs),
                metrics=tuple(_fmt(o, profile, v, s) for o in st.metrics),
                plots=tuple(_fmt(o, profile, v, s) for o in st.plots),
                config_keys=tuple(st.config_keys), resources=_resources(st.resources, profile), variant=v, split=s,
                share_latest_only=st.share_latest_only, share_leave_out=st.share_leave_out))
    return out


def stage_by_name(name: str) -> Stage:
    for st in STAGES:
        if st.name == name:
            return st
    raise KeyError(f"unknown stage '{name}'; known: {', '.join(s.name for s in STAGES)}")


def all_outputs(profile: str) -> list[str]:
    paths = []
    for cs in concrete_stages(profile):
        paths += list(cs.outs) + list(cs.metrics) + list(cs.plots)
    return paths


# ---- rendered videos and exports of the evaluation rollouts (issue 15) --------------------------
STAGES += [
    Stage(
        name="render_rollouts",
        doc="shaded SMPL-X/object/table videos of variant full's rollouts beside the ground truth (MP4, GIF, still; "
            "headless VTK) and exports: SMPL-X .npz, rerun .rrd",
        deps=["src/fullbody_grasp/report", "src/fullbody_grasp/bodymodel", "src/fullbody_grasp/eval/hand.py",
              "src/fullbody_grasp/eval/sequence.py", "src/fullbody_grasp/eval/ground_truth.py",
              "results/{p}/eval/full/{s}/rollouts.npz", "results/{p}/body_model/", "results/{p}/preprocessed/",
              "results/{p}/dataset/", "results/{p}/objects/"],
        outs=["reports/{p}/renders/{s}/", "results/{p}/exports/full/{s}/"],
        config_keys=["render", "eval", "sim"],
        splits=True,
    ),
]
# the report embeds the renders' stills beside its per-clip table and links their videos
STAGES = [replace(st, deps=st.deps + [f"reports/{{p}}/renders/{s}/" for s in TEST_SPLITS])
          if st.name == "make_report" else st for st in STAGES]
