"""One logger setup for every stage and tool; progress bars through tqdm."""
from __future__ import annotations

import logging
import os
import platform
import sys

from .determinism import WARP_CPU_FLAGS, WARP_CUDA_OUTPUT

_FMT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"


def setup_logging(level: str | int | None = None) -> logging.Logger:
    """Configure the root 'fullbody_grasp' logger once (level from $FBG_LOG_LEVEL, default INFO)."""
    level = level or os.environ.get("FBG_LOG_LEVEL", "INFO")
    logger = logging.getLogger("fullbody_grasp")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter(_FMT, datefmt="%H:%M:%S"))
        logger.addHandler(handler)
        logger.propagate = False
    logger.setLevel(level)
    return logger


def debug_enabled() -> bool:
    """Debug output on: $FBG_DEBUG set (not empty or 0) or $FBG_LOG_LEVEL=DEBUG."""
    return os.environ.get("FBG_DEBUG", "") not in ("", "0") or os.environ.get("FBG_LOG_LEVEL", "").upper() == "DEBUG"


def configure_warp():
    """Warp's own log level: warnings and errors only, unless debug output is on ($FBG_DEBUG=1 or
    $FBG_LOG_LEVEL=DEBUG), when its init banner and per-module "Module ... load on device" lines
    come back. CPU kernels are compiled for a fixed x86-64-v3 target, not ``-march=native``
    (``determinism.WARP_CPU_FLAGS``; ``$FBG_WARP_CPU_FLAGS`` overrides); CUDA kernels as cubins for the
    device's arch (``WARP_CUDA_OUTPUT``; ``$FBG_WARP_CUDA_OUTPUT`` overrides). Call before warp initialises (the first device query, kernel launch or model
    build); idempotent. Warp >= 1.10 reads ``config.log_level``; older versions ``config.quiet``.
    Returns the warp module."""
    import warp as wp


    if platform.machine().lower() in ("x86_64", "amd64"):   # the same kernel code on every x86_64 CPU (determinism.py)
        wp.config.cpu_compiler_flags = os.environ.get("FBG_WARP_CPU_FLAGS", WARP_CPU_FLAGS)
    # CUDA kernels as cubins for the device's own arch, whatever the driver: warp's automatic choice is PTX
    # (JIT-compiled by the driver) when the driver is at least as new as its NVRTC, which would ignore the
    # sm_90 cubins compiled ahead on the CPU machine (pipeline.kernel_cache) and leave the SASS to each
    # machine's driver ($FBG_WARP_CUDA_OUTPUT=ptx or =auto overrides; docs/decisions.md "CUDA output")
    out = os.environ.get("FBG_WARP_CUDA_OUTPUT", WARP_CUDA_OUTPUT)
    if out not in ("cubin", "ptx", "auto"):   # warp would fall back to its automatic choice without a word
        raise ValueError(f"FBG_WARP_CUDA_OUTPUT={out!r}: use cubin (the default), ptx, or auto (warp's own choice)")
    wp.config.cuda_output = None if out == "auto" else out
    debug = debug_enabled()
    if hasattr(wp.config, "log_level"):
        wp.config.log_level = wp.LOG_INFO if debug else wp.LOG_WARNING
    else:                                   # pragma: no cover - warp < 1.10
        wp.config.quiet = not debug
    return wp


def get_logger(name: str) -> logging.Logger:
    setup_logging()
    return logging.getLogger(f"fullbody_grasp.{name}")


def progress(iterable=None, **kwargs):
    """tqdm progress bar to stderr, quiet when $FBG_NO_PROGRESS is set (CI logs stay short)."""
    from tqdm.auto import tqdm

    disable = bool(os.environ.get("FBG_NO_PROGRESS")) or kwargs.pop("disable", False)
    return tqdm(iterable, disable=disable, dynamic_ncols=True, file=sys.stderr, **kwargs)
