"""The HOI stages in the DAG: one chain per ablation variant, each with only its own priors."""

from conftest import snakemake_dry_run
from fullbody_grasp.pipeline.registry import VARIANTS, concrete_stages

UPSTREAM = {"prepare_body_model", "prepare_dataset", "preprocess", "prepare_objects", "build_humanoid"}


def _dry_run(target: str) -> set:
    return snakemake_dry_run([target])


def test_hoi_stage2_target_runs_only_its_variant_chain():
    jobs = _dry_run("results/smoke/hoi/full/stage2")
    assert jobs == UPSTREAM | {"train_body_prior", "train_hand_prior", "train_hoi_stage1__full",
                               "train_hoi_stage2__full"}, jobs
    jobs = _dry_run("results/smoke/hoi/none/stage2")
    assert jobs == UPSTREAM | {"train_fullbody_prior", "train_hoi_stage1__none", "train_hoi_stage2__none"}, jobs


def test_hoi_stages_per_variant_with_their_priors():
    rules = {cs.rule: cs for cs in concrete_stages("smoke")}
    for v in VARIANTS:
        s1, s2 = rules[f"train_hoi_stage1__{v}"], rules[f"train_hoi_stage2__{v}"]
        assert s1.outs == (f"results/smoke/hoi/{v}/stage1/",) and s2.outs == (f"results/smoke/hoi/{v}/stage2/",)
        assert f"results/smoke/hoi/{v}/stage1/" in s2.deps and f"--variant {v}" in s2.cmd
        priors = {d for d in s1.deps if d.startswith("results/smoke/priors/")}
        assert priors == ({"results/smoke/priors/fullbody/"} if v == "none" else
                          {"results/smoke/priors/body/", "results/smoke/priors/hand/"})
