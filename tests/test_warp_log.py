"""Warp's log lines (issue 27): its init banner and one "Module ... load on device" line per kernel
module (986 of ~4,300 lines of a smoke run) are silenced outside debug output; FBG_DEBUG=1 brings
them back. Warnings still pass (warp's log level is WARNING, not off)."""
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    from fullbody_grasp.log import configure_warp

    wp = configure_warp()

    @wp.kernel
    def twice(a: wp.array(dtype=float)):
        i = wp.tid()
        a[i] = 2.0 * a[i]

    a = wp.ones(4, dtype=float, device="cpu")
    wp.launch(twice, dim=4, inputs=[a], device="cpu")
    print("sum", float(a.numpy().sum()))
""")


def _run(tmp_path, **env):
    f = tmp_path / "kernel_mod.py"
    f.write_text(SCRIPT)
    e = {k: v for k, v in os.environ.items() if k not in ("FBG_DEBUG", "FBG_LOG_LEVEL")}
    e.update(env)
    r = subprocess.run([sys.executable, str(f)], capture_output=True, text=True, env=e, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "sum 8.0" in r.stdout
    return r.stdout + r.stderr


@pytest.mark.parametrize("debug", [None, "1"])
def test_warp_module_lines_only_with_debug(tmp_path, debug):
    out = _run(tmp_path, **({"FBG_DEBUG": debug} if debug else {}))
    loads = [ln for ln in out.splitlines() if ln.startswith("Module") and "load on device" in ln]
    if debug:
        assert loads and "initialized" in out, out[-2000:]
    else:
        assert not loads and "initialized" not in out, out[-2000:]


def test_cuda_output_is_cubin_unless_overridden(monkeypatch):
    """CUDA kernels as cubins for the device's arch (the sm_90 cubins compiled ahead on the CPU machine are
    what a GPU run loads; warp's automatic choice is PTX when the driver is newer than its NVRTC)."""
    import warp as wp

    from fullbody_grasp.log import configure_warp

    monkeypatch.setattr(wp.config, "cuda_output", wp.config.cuda_output)     # restored after the test
    monkeypatch.delenv("FBG_WARP_CUDA_OUTPUT", raising=False)
    configure_warp()
    assert wp.config.cuda_output == "cubin"
    monkeypatch.setenv("FBG_WARP_CUDA_OUTPUT", "auto")
    configure_warp()
    assert wp.config.cuda_output is None
    monkeypatch.setenv("FBG_WARP_CUDA_OUTPUT", "cubn")
    with pytest.raises(ValueError, match="FBG_WARP_CUDA_OUTPUT='cubn': use cubin"):
        configure_warp()
