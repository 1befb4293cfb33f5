"""The learner benchmark's A/B options (rl.bench_learner): variants parse to config overrides of the
prior's section, reach the runner, and the summary compares each variant with the default."""
import pytest

from fullbody_grasp.rl import bench_learner as bl


def test_variant_parses_and_bad_ones_say_the_form():
    assert bl.parse_variant("fused=ppo.fused_adam=true,ppo.defer_loss_reads=true") == (
        "fused", ["ppo.fused_adam=true", "ppo.defer_loss_reads=true"])
    for bad in ("tf32", "tf32=", "=ppo.tf32_matmul=true", "x=ppo.tf32_matmul"):
        with pytest.raises(SystemExit, match="NAME=KEY=VALUE"):
            bl.parse_variant(bad)
    with pytest.raises(SystemExit, match="default"):
        bl.parse_variant("default=ppo.tf32_matmul=true")


def test_summary_is_the_median_per_variant_and_its_ratio_to_default():
    rows = [{"variant": v, "num_envs": 8, "s_per_iter": s} for v, s in
            (("default", 2.0), ("tf32", 1.0), ("default", 2.2), ("tf32", 1.2), ("default", 9.0), ("tf32", 1.1))]
    s = bl.summarise(rows)["8"]
    assert s["default"] == {"median_s_per_iter": 2.2, "rounds": 3, "ratio_to_default": 1.0}
    assert s["tf32"]["median_s_per_iter"] == 1.1 and s["tf32"]["ratio_to_default"] == pytest.approx(0.5, abs=1e-4)


def test_each_variant_reaches_the_runner_in_turn(monkeypatch, tmp_path):
    """Rounds interleave the configurations, and a variant's override is what its runner trains with."""
    import fullbody_grasp.rl.runner as runner_mod

    seen = []

    class FakeRunner:
        def __init__(self, env, train_cfg, log_dir=None, device="cpu"):
            seen.append(train_cfg["algorithm"]["perf_cfg"]["tf32_matmul"])

        def learn(self, n):
            pass

    monkeypatch.setattr(runner_mod, "ASERunner", FakeRunner)
    out = tmp_path / "b.json"
    bl.main(["--profile", "smoke", "--prior", "hand", "--num-envs", "8", "--iterations", "1", "--rounds", "2",
             "--variant", "tf32=ppo.tf32_matmul=true", "--out", str(out)])
    assert seen == [False, True, False, True]
    import json

    rec = json.loads(out.read_text())["learner"]["cpu.hand"]
    assert rec["variants"] == {"default": [], "tf32": ["ppo.tf32_matmul=true"]}
    assert [(r["variant"], r["round"]) for r in rec["results"]] == [("default", 0), ("tf32", 0), ("default", 1), ("tf32", 1)]
    assert set(rec["summary"]["8"]) == {"default", "tf32"}
