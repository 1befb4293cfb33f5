"""scripts/bench_make_run.py reads stage times from a Snakemake log (job start / finish lines) and
each job's CPU seconds from the `times` the Snakefile's shell writes after the job."""
import importlib.util

from fullbody_grasp.config.loader import REPO_ROOT

LOG = """Building DAG of jobs...
[Sun Dec 20 16:23:56 2026]
localrule prepare_body_model:
    output: results/smoke/body_model
    jobid: 1
    reason: Missing output files
[Sun Dec 20 16:24:07 2026]
Finished jobid: 1 (Rule: prepare_body_model)
1 of 3 steps (33%) done
[Sun Dec 20 16:24:07 2026]
localrule prepare_dataset:
    jobid: 2
[Sun Dec 20 16:24:07 2026]
rule evaluate__full__goal_test:
    jobid: 7
[Sun Dec 20 16:32:28 2026]
Finished jobid: 2 (Rule: prepare_dataset)
[Mon Dec 21 00:00:01 2026]
Finished jobid: 7 (Rule: evaluate__full__goal_test)
"""


def _bench():
    spec = importlib.util.spec_from_file_location("bench_make_run", REPO_ROOT / "scripts/bench_make_run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_jobs_from_the_snakemake_log_and_cpu_from_times(tmp_path):
    b = _bench()
    (tmp_path / ".snakemake/log").mkdir(parents=True)
    (tmp_path / ".snakemake/log/2026-12-20T162356.snakemake.log").write_text(LOG)
    logs = tmp_path / "results/smoke/logs"
    logs.mkdir(parents=True)
    (logs / "prepare_dataset.log.times").write_text("0m0.010s 0m0.002s\n5m1.500s 0m12.250s\n")
    jobs = {j["rule"]: j for j in b.snakemake_jobs(tmp_path)}
    assert set(jobs) == {"prepare_body_model", "prepare_dataset", "evaluate__full__goal_test"}
    assert jobs["prepare_body_model"]["wall_s"] == 11.0 and jobs["prepare_dataset"]["wall_s"] == 501.0
    assert jobs["evaluate__full__goal_test"]["wall_s"] == (7 * 3600 + 35 * 60 + 54)   # across midnight
    assert jobs["prepare_dataset"]["cpu_s"] == round(301.5 + 12.25, 1)
    assert "cpu_s" not in jobs["prepare_body_model"]


def test_pytest_durations_are_parsed(tmp_path):
    b = _bench()
    log = tmp_path / "t.log"
    log.write_text("...\n============ slowest 40 durations ============\n1141.20s call     tests/test_e2e_smoke.py::test_x\n"
                   "0.51s setup    tests/test_a.py::test_y\n=== 1 failed, 364 passed, 1 skipped in 2700.00s (0:45:00) ===\n")
    d = b.pytest_durations(log)
    assert d["slowest"][0] == {"seconds": 1141.2, "phase": "call", "test": "tests/test_e2e_smoke.py::test_x"}
    assert "364 passed" in d["summary"]
