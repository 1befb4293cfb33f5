"""Issue 22's cold start: the sm_90 kernels compiled on the CPU machine must sit under the identifiers a
CUDA run looks up. Warp keys a module's binary by its block size; a CPU run launches everything with
block size 1, so the AOT tool records the block sizes the launches request and compiles those variants
(pipeline.kernel_cache). Checked here on a toy module: the recorded variants, and that the compiled
cubin lands where ``Module.load(cuda, block_dim)`` would look for it."""
import warp as wp

from fullbody_grasp.pipeline import kernel_cache as kc

wp.init()


@wp.kernel(module="unique")
def _scale_kernel(x: wp.array[float], s: float):
    i = wp.tid()
    x[i] = x[i] * s


@wp.kernel(module="unique")
def _shift_kernel(x: wp.array[float], s: float):
    i = wp.tid()
    x[i] = x[i] + s


def test_recording_gives_the_block_sizes_a_cuda_run_loads(tmp_path, monkeypatch):
    x = wp.ones(8, dtype=float, device="cpu")
    with kc.recording() as rec:
        wp.launch(_scale_kernel, dim=8, inputs=[x, 2.0], device="cpu", block_dim=64)
        wp.launch(_shift_kernel, dim=8, inputs=[x, 1.0], device="cpu")
    assert wp.launch is not None and wp.launch.__name__ == "launch"          # restored
    assert float(x.numpy()[0]) == 3.0                                       # the launches ran
    scale, shift = _scale_kernel.module, _shift_kernel.module
    assert rec["launch"][scale] == {64} and rec["launch"][shift] == {None}
    v = kc.cuda_variants(rec, 2, {4096})
    # the launch's 64, and the module default (occupancy queries load it); CUDA's 256 where none was named
    assert v[scale] == {64, scale.options["block_dim"]} and v[shift] == {kc.CUDA_LAUNCH_BLOCK_DIM}
    # the CPU run itself loaded block size 1 only: the 64 variant has another identifier
    assert scale.get_module_identifier(block_dim=64) != scale.get_module_identifier(block_dim=1)


def test_compiled_variant_sits_where_a_cuda_load_looks(tmp_path, monkeypatch):
    monkeypatch.setattr(wp.config, "kernel_cache_dir", str(tmp_path))
    m = _scale_kernel.module
    assert kc.compile_variant(m, 64, 90) is True
    assert kc.compile_variant(m, 64, 90) is False                            # cached: not again
    ident = m.get_module_identifier(block_dim=64)
    d = tmp_path / ident
    assert sorted(p.suffix for p in d.iterdir() if p.suffix in (".cubin", ".meta")) == [".cubin", ".meta"]
    assert (d / f"{ident}.sm90.cubin").is_file()
    assert not (tmp_path / m.get_module_identifier(block_dim=256)).exists()
