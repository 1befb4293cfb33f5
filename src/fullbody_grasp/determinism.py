"""Same seed, same numbers, on any x86_64 machine: pin the CPU code paths that numerical
libraries otherwise pick per machine (docs/decisions.md, "Determinism across machines").

The libraries choose SIMD kernels at run time from the CPU they find, and different kernels sum
in different orders, so the same seed gave different floats on the last session's Intel Xeon and
on an AMD EPYC (AVX-512): measured here, numpy's float32 matmul changes its bytes between
OpenBLAS's AVX-512 kernel (the default on this EPYC) and its Haswell (AVX2) kernel. A few ulps
are enough: training and the simulator are chaotic, so they grow into different tables.

``PINNED`` fixes every such choice to AVX2 + FMA (x86-64-v3: every x86_64 CPU since ~2013-2015):
- ``OPENBLAS_CORETYPE=Haswell``: numpy's / scipy's OpenBLAS kernels.
- ``MKL_CBWR=AVX2``: torch's MKL BLAS/LAPACK (MKL's conditional numerical reproducibility;
  without it MKL picks per vendor and per ISA).
- ``ATEN_CPU_CAPABILITY=avx2``: torch's vectorised CPU kernels.
- ``ONEDNN_MAX_CPU_ISA=AVX2``: torch's oneDNN kernels.
- ``NPY_DISABLE_CPU_FEATURES``: numpy's own AVX-512 dispatch targets.
- warp: CPU kernels compiled for x86-64-v3 instead of ``-march=native``
  (``-target-cpu x86-64-v3``: warp-clang takes clang cc1 flags; ``WARP_CPU_FLAGS``, applied by
  ``log.configure_warp``); CUDA kernels as cubins from warp's NVRTC for the device's arch, not PTX
  JIT-compiled by whichever driver the machine has (``WARP_CUDA_OUTPUT``).
Each is a default (``os.environ.setdefault``): a variable set by the user wins. They act only if
set before the library loads: ``import fullbody_grasp`` sets them, so every stage script, the CLI,
the Snakefile and tests/conftest.py import the package before numpy/torch. Thread counts are
pinned where they matter (``torch.set_num_threads(1)`` in every stage; Snakemake passes
``OMP_NUM_THREADS`` = the job's threads).
"""
from __future__ import annotations

import os
import platform
import sys

NPY_AVX512 = "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
PINNED = {
    "OPENBLAS_CORETYPE": "Haswell",
    "MKL_CBWR": "AVX2",
    "ATEN_CPU_CAPABILITY": "avx2",
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "NPY_DISABLE_CPU_FEATURES": NPY_AVX512,
}
# warp's CPU compiler flags: its default with -march=native replaced by a fixed target
WARP_CPU_FLAGS = ("-target-cpu x86-64-v3 -mllvm=-inline-threshold=9000 -mllvm=-inline-cold-callsite-threshold=3000"
                  " -mllvm=-slp-recursion-max-depth=4")
# warp's CUDA output: cubin for the device's arch from warp's own NVRTC (not PTX left to the driver's JIT)
WARP_CUDA_OUTPUT = "cubin"


def pin_numerics() -> list:
    """Set ``PINNED`` as environment defaults (x86_64 only); returns the names of libraries that
    were already loaded, for which the setting comes too late in this process."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return []
    for k, v in PINNED.items():
        if k == "NPY_DISABLE_CPU_FEATURES" and "NPY_ENABLE_CPU_FEATURES" in os.environ:
            continue                      # numpy refuses both at once (ImportError): the user's choice wins
        os.environ.setdefault(k, v)
    return [m for m in ("numpy", "torch") if m in sys.modules]
