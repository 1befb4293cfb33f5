"""Same seed, same bytes (issue 23, "Determinism across machines"): two runs of a small slice of
the pipeline in fresh processes, under different hash seeds and BLAS thread counts, give identical
outputs. The slice touches each source of numbers a stage has: the synthetic SMPL-X model and one
synthetic sequence (numpy, scipy, torch kinematics), a few ASE iterations on the toy env (torch
networks, rsl-rl, seeded draws), and steps of the warp/MuJoCo scene with the stick humanoid (warp
CPU kernels). A difference names the part that differs. Also: the provenance an output carries
names the code, not the time it ran (pipeline.stage.provenance), and the numerical libraries'
CPU code paths are pinned (fullbody_grasp/determinism.py)."""
import json
import os
import subprocess
import sys

import pytest

from fullbody_grasp.config.loader import REPO_ROOT

SLICE = REPO_ROOT / "scripts" / "determinism_slice.py"


def _run_slice(tmp_path, name: str, hashseed: str, threads: str) -> dict:
    d = tmp_path / name
    d.mkdir()
    env = dict(os.environ, PYTHONHASHSEED=hashseed, OMP_NUM_THREADS=threads, FBG_NO_PROGRESS="1")
    r = subprocess.run([sys.executable, str(SLICE), str(d)], capture_output=True, text=True, env=env, timeout=1800)
    assert r.returncode == 0, r.stderr[-4000:]
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("HASHES ")]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    return json.loads(line[-1][len("HASHES "):])


@pytest.mark.slow
def test_two_runs_of_a_pipeline_slice_give_the_same_bytes(tmp_path):
    a = _run_slice(tmp_path, "a", "0", "1")
    b = _run_slice(tmp_path, "b", "12345", "2")
    assert set(a) == {"body_model", "sequence", "ase", "scene"}
    differ = [k for k in a if a[k] != b[k]]
    assert not differ, f"two runs differ in {differ}: {a} vs {b}"


def test_provenance_names_the_code_not_the_clock():
    """No wall-clock time in provenance (it made every output differ between two runs); the code
    version is the newest commit outside the pipeline's committed outputs, so the commit that adds
    the default job's outputs does not change what a fresh clone's outputs say."""
    from fullbody_grasp.config import load_config
    from fullbody_grasp.pipeline.stage import OUTPUT_PATHS, provenance

    cfg = load_config("smoke")
    p1 = provenance(cfg, "make_tables", "synthetic", inputs=["x"])
    p2 = provenance(cfg, "make_tables", "synthetic", inputs=["x"])
    assert p1 == p2
    assert "created_unix" not in p1 and p1["code_date"] != "unknown"
    assert {"reports", "paper_tables", "dvc.lock"} <= set(OUTPUT_PATHS)


def test_cpu_code_paths_are_pinned_in_a_fresh_process():
    """A fresh process that imports the package before numpy/torch runs them on the pinned kernels
    (the values reach the libraries: torch reports AVX2, not the host's AVX-512); a value the user
    set wins."""
    import platform

    from fullbody_grasp.determinism import PINNED

    if platform.machine().lower() not in ("x86_64", "amd64"):
        pytest.skip("pins are for x86_64")
    env = {k: v for k, v in os.environ.items() if k not in PINNED}
    env["MKL_CBWR"] = "COMPATIBLE"                        # the user's own choice is kept
    code = ("import json, os, fullbody_grasp, torch; print(json.dumps({k: os.environ.get(k) for k in %r})); "
            "print(torch.backends.cpu.get_cpu_capability())" % (sorted(PINNED),))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    got, cap = r.stdout.split("\n")[:2]
    assert json.loads(got) == {**PINNED, "MKL_CBWR": "COMPATIBLE"}
    assert cap in ("AVX2", "DEFAULT"), cap


def test_parallel_map_returns_results_in_input_order():
    """The process pool the synthetic generator and the grasp check share (fullbody_grasp/parallel.py):
    results come back in input order whatever the worker count."""
    import operator

    from fullbody_grasp.parallel import map_ordered

    args = [(i, 3) for i in range(7)]
    assert map_ordered(operator.mul, args, 2) == map_ordered(operator.mul, args, 1) == [3 * i for i in range(7)]


def test_grasp_check_objects_go_whole_to_workers():
    """Each object's items stay together (one hold scene per object, as in one process), largest
    objects first to the least loaded worker."""
    from fullbody_grasp.eval.hold_parallel import _objects_to_workers

    items = [(o, None, None, None) for o in ["mug", "apple", "mug", "cube", "mug", "apple", "cube", "torus"]]
    groups = _objects_to_workers(items, 2)
    assert sorted(i for g in groups for i in g) == list(range(len(items)))
    for g in groups:
        objs = {items[i][0] for i in g}
        assert all(all(items[j][0] != o for j in range(len(items)) if j not in g) for o in objs)
    assert sorted(len(g) for g in groups) == [4, 4]
    assert _objects_to_workers(items, 8) and len(_objects_to_workers(items, 8)) == 4
