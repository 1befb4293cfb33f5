"""scripts/gpu_stage.py splits the GPU packages + carried files into the fewest parts that fit beside the
checkout under one call's limit, and its stage.sh puts every byte back on the other side (issue 22)."""
import importlib.util
import json
import lzma
import os
import subprocess
import tarfile

import pytest

from fullbody_grasp.config.loader import REPO_ROOT

spec = importlib.util.spec_from_file_location("gpu_stage", REPO_ROOT / "scripts/gpu_stage.py")
gpu_stage = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gpu_stage)
MIB = gpu_stage.MIB


def test_plan_fits_beside_the_checkout():
    # 126.9 MB beside a 12.9 MB checkout: 3 calls; beside a 26 MB one (a committed checkpoint): 4
    for tree, want in ((12_864_483, 3), (26_000_000, 4)):
        n, per = gpu_stage.plan(126_877_836, tree, MIB)
        assert n == want and per + tree + MIB <= 64 * MIB and n * per >= 126_877_836
    with pytest.raises(SystemExit, match="checkout alone"):
        gpu_stage.plan(10 * MIB, 63 * MIB + MIB // 2, MIB)


def _xz(path, data: bytes):
    path.write_bytes(lzma.compress(data, preset=0))


def _wait_for(path, text, seconds=60):
    import time
    t = time.time()
    while text not in (path.read_text() if path.is_file() else ""):
        assert time.time() - t < seconds, (path.read_text() if path.is_file() else f"{path} missing")
        time.sleep(0.05)


@pytest.fixture
def staged(tmp_path):
    """A fake package set + carried file split by gpu_stage.py into 2-MiB parts beside the checkout."""
    gpu = tmp_path / "gpu"
    seg = gpu / "segments"
    seg.mkdir(parents=True)
    rng = __import__("random").Random(0)
    want = {"warp": rng.randbytes(3 * MIB), "clang": rng.randbytes(MIB)}   # incompressible, like the real binaries
    _xz(seg / "warp.so.xz", want["warp"])
    _xz(seg / "warp-clang.so.xz", want["clang"])
    site = tmp_path / "site"
    (site / "warp" / "bin").mkdir(parents=True)
    (site / "warp" / "__init__.py").write_text("x = 1\n")
    with tarfile.open(seg / "site.tar.xz", "w:xz") as t:
        t.add(site, arcname="site")
    data = tmp_path / "data.tar.xz"
    data.write_bytes(rng.randbytes(2 * MIB + 17))
    want["data"] = data.read_bytes()
    tree = gpu_stage.travelling_bytes(REPO_ROOT)
    limit_mib = (tree + 3 * MIB) / MIB          # 2 MiB of room per call (1 MiB kept free)
    out = subprocess.run(["python3", str(REPO_ROOT / "scripts/gpu_stage.py"), "--gpu", str(gpu), "--carry", str(data),
                          "--limit-mib", str(limit_mib)], capture_output=True, text=True, check=True).stdout
    parts = sorted((p for p in gpu.iterdir() if p.name.isdigit()), key=lambda p: int(p.name))
    total = sum((seg / n).stat().st_size for n in gpu_stage.PACKAGE_SEGMENTS) + data.stat().st_size
    gd = tmp_path / "gd"
    yield {"gpu": gpu, "parts": parts, "out": out, "total": total, "tree": tree, "limit_mib": limit_mib,
           "gd": gd, "want": want, "env": dict(os.environ, GPU_STAGE_DIR=str(gd), FBG_STAGE_WAIT_S="60")}
    pid = gd / "unpack.pid"
    if pid.is_file():                            # no unpacker outlives the test
        try:
            os.kill(int(pid.read_text()), 9)
        except (ProcessLookupError, ValueError):
            pass


def _call(part, env):
    return subprocess.run(["bash", str(part / "stage.sh")], env=env, capture_output=True, text=True)


def _check_unpacked(gd, want):
    assert (gd / "site/warp/bin/warp.so").read_bytes() == want["warp"]
    assert (gd / "site/warp/bin/warp-clang.so").read_bytes() == want["clang"]
    assert (gd / "site/warp/__init__.py").read_text() == "x = 1\n"
    assert (gd / "carry/data.tar.xz").read_bytes() == want["data"]
    assert f"FBG_CARRY_DIR={gd}/carry" in (gd / "env.sh").read_text()
    assert not list(gd.glob("part.??")), "the parts are removed once unpacked"


def test_round_trip_through_stage_sh_unpacks_while_the_parts_arrive(staged):
    parts, gd, env = staged["parts"], staged["gd"], staged["env"]
    assert f"-> {len(parts)} staging calls" in staged["out"] and len(parts) == -(-staged["total"] // (2 * MIB))
    for p in parts:                              # each call fits beside the checkout
        assert sum(f.stat().st_size for f in p.iterdir()) + staged["tree"] <= staged["limit_mib"] * MIB - MIB + 4096
    plan = json.loads((parts[0] / "plan.json").read_text())
    assert [s["name"] for s in plan["segments"]] == ["site.tar.xz", "data.tar.xz", "warp.so.xz", "warp-clang.so.xz"]
    assert [s["kind"] for s in plan["segments"]] == ["tar", "copy", "xz", "xz"]
    r = _call(parts[0], env)
    assert r.returncode == 0 and "parked" in r.stdout, r.stderr
    # the first call's unpacker outlives the call and unpacks site/ (all in part 1) before part 2 comes,
    # then byte-compiles it
    _wait_for(gd / "unpack.log", "site/: byte-compiling")
    assert (gd / "site/warp/__init__.py").is_file() and not (gd / "ready").exists()
    for i, p in enumerate(parts[1:], 1):
        r = _call(p, env)
        assert r.returncode == 0, r.stdout + r.stderr
        assert ("parked" in r.stdout) == (i < len(parts) - 1)
    assert "staged; waited" in r.stdout and "ready" in r.stdout
    _check_unpacked(gd, staged["want"])
    _wait_for(gd / "unpack.log", "byte-compiled (compileall exit 0)")
    assert list((gd / "site/warp/__pycache__").glob("__init__.*.pyc"))
    # staged once: a repeated call with the same plan does nothing
    r = _call(parts[0], env)
    assert "already staged" in r.stdout


def test_without_the_background_unpacker_the_last_call_unpacks(staged):
    env = dict(staged["env"], FBG_STAGE_NO_DAEMON="1")
    for p in staged["parts"][:-1]:
        r = _call(p, env)
        assert r.returncode == 0 and "parked" in r.stdout, r.stdout + r.stderr
    assert not (staged["gd"] / "unpack.log").exists() and not (staged["gd"] / "site").exists()
    r = _call(staged["parts"][-1], env)
    assert r.returncode == 0 and "staged; waited" in r.stdout, r.stdout + r.stderr
    assert (staged["gd"] / "unpack.log").read_text().count("part 1: read") == 1
    _check_unpacked(staged["gd"], staged["want"])


def test_a_damaged_part_fails_the_last_call_and_says_what_to_do(staged):
    parts, gd = staged["parts"], staged["gd"]
    last = parts[-1] / f"part.{len(parts):02d}"
    b = bytearray(last.read_bytes())
    b[len(b) // 2:len(b) // 2 + 64] = bytes(64)   # inside warp-clang.so.xz's stream
    last.write_bytes(bytes(b))
    for p in parts[:-1]:
        assert _call(p, staged["env"]).returncode == 0
    r = _call(parts[-1], staged["env"])
    assert r.returncode == 1 and "stage again from call 1" in r.stderr, r.stdout + r.stderr
    assert not (gd / "ready").exists() and (gd / "failed").is_file()
