"""scripts/gpu_stage.py splits the GPU packages + carried files into the fewest parts that fit beside the
checkout under one call's limit, and its stage.sh puts every byte back on the other side (issue 22)."""
import importlib.util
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


def test_round_trip_through_stage_sh(tmp_path):
    gpu = tmp_path / "gpu"
    seg = gpu / "segments"
    seg.mkdir(parents=True)
    rng = __import__("random").Random(0)
    warp = rng.randbytes(3 * MIB)            # incompressible, like the real binaries
    clang = rng.randbytes(MIB)
    _xz(seg / "warp.so.xz", warp)
    _xz(seg / "warp-clang.so.xz", clang)
    site = tmp_path / "site"
    (site / "warp" / "bin").mkdir(parents=True)
    (site / "warp" / "__init__.py").write_text("x = 1\n")
    with tarfile.open(seg / "site.tar.xz", "w:xz") as t:
        t.add(site, arcname="site")
    data = tmp_path / "data.tar.xz"
    data.write_bytes(rng.randbytes(2 * MIB + 17))
    tree = gpu_stage.travelling_bytes(REPO_ROOT)
    limit_mib = (tree + 3 * MIB) / MIB          # 2 MiB of room per call (1 MiB kept free)
    out = subprocess.run(["python3", str(REPO_ROOT / "scripts/gpu_stage.py"), "--gpu", str(gpu), "--carry", str(data),
                          "--limit-mib", str(limit_mib)], capture_output=True, text=True, check=True).stdout
    parts = sorted(p for p in gpu.iterdir() if p.name.isdigit())
    total = sum((seg / n).stat().st_size for n in gpu_stage.PACKAGE_SEGMENTS) + data.stat().st_size
    assert f"-> {len(parts)} staging calls" in out and len(parts) == -(-total // (2 * MIB))
    for p in parts:                              # each call fits beside the checkout
        assert sum(f.stat().st_size for f in p.iterdir()) + tree <= limit_mib * MIB - MIB + 4096
    gd = tmp_path / "gd"
    env = dict(os.environ, GPU_STAGE_DIR=str(gd), FBG_STAGE_NO_CHECK="1")
    for i, p in enumerate(parts):
        r = subprocess.run(["bash", str(p / "stage.sh")], env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert ("parked" in r.stdout) == (i < len(parts) - 1)
    assert (gd / "site/warp/bin/warp.so").read_bytes() == warp
    assert (gd / "site/warp/bin/warp-clang.so").read_bytes() == clang
    assert (gd / "site/warp/__init__.py").read_text() == "x = 1\n"
    assert (gd / "carry/data.tar.xz").read_bytes() == data.read_bytes()
    assert f"FBG_CARRY_DIR={gd}/carry" in (gd / "env.sh").read_text()
    # staged once: a repeated call with the same plan does nothing
    r = subprocess.run(["bash", str(parts[0] / "stage.sh")], env=env, capture_output=True, text=True)
    assert "already staged" in r.stdout
