"""Warp kernels for the GPU compiled ahead, on a machine without one (issue 22's cold start).

``python -m fullbody_grasp.pipeline.kernel_cache aot --cache DIR [--stages hand body] [--arch 90]``
runs each campaign stage on the CPU at a tiny scale (2 worlds, 1 iteration, its skill evaluation:
the same config otherwise, so the same kernels), then compiles every warp module that run loaded
(``warp._src.context.user_modules`` with a CPU executable; MuJoCo-Warp's per-model "unique" modules
included) for ``sm_<arch>`` with ``wp.compile_aot_module`` into ``DIR`` (``WARP_CACHE_PATH``), and
writes ``DIR/aot_manifest.json`` (modules compiled, failed, seconds).

What it cannot cover: modules that exist only on CUDA (MuJoCo-Warp picks some kernels by
``wp.get_device().is_cuda``, e.g. the solver's threads per group and the tiled Cholesky). Those
are compiled by the first GPU call; ``campaign train`` reports which (``kernels.compiled``) and the
call returns its cache (``scripts/gpu_campaign.sh``), so the next period loads them.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def loaded_modules() -> list:
    from warp._src.context import user_modules

    return [m for m in list(user_modules.values()) if m.execs]


def aot(cache: Path, stages: list, arch: int, profile: str, workers: int, extra_sets: list) -> dict:
    os.environ["WARP_CACHE_PATH"] = str(cache)
    import warp as wp

    wp.config.kernel_cache_dir = str(cache)
    wp.init()
    from .campaign import train  # lazy: campaign pulls the training stack

    tiny = ["run.device=cpu", "prior_eval.num_envs=2", "prior_eval.body_seconds=0.2", "prior_eval.style_steps=2",
            "prior_eval.grasp_seconds=0.1"]
    t0 = time.time()
    for st in stages:
        sec = f"{st}_prior" if st in ("hand", "body", "fullbody") else "hoi"
        sets = tiny + [f"{sec}.num_envs=2", f"{sec}.ppo.num_mini_batches=1"] + list(extra_sets)
        ns = argparse.Namespace(stage=st, profile=profile, variant="full", budget_s=1e9, store=str(cache / "_store"),
                                out=str(cache / "_out" / st), no_eval=False, store_in_place=False,
                                overrides=sets + [f"{sec}.max_iterations=1"])
        train(ns)
    run_s = time.time() - t0
    mods = loaded_modules()
    done, failed = [], {}

    def one(m):
        try:
            wp.compile_aot_module(m, arch=arch)
            return m.name, None
        except Exception as e:   # noqa: BLE001 - recorded, the GPU compiles what is missing
            return m.name, f"{type(e).__name__}: {e}"

    t1 = time.time()
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=max(1, workers)) as ex:
        for name, err in ex.map(one, mods):
            (failed.__setitem__(name, err) if err else done.append(name))
    man = {"arch": arch, "profile": profile, "stages": stages, "modules": len(mods), "compiled": sorted(done),
           "failed": failed, "cpu_run_s": run_s, "compile_s": time.time() - t1, "warp": wp.__version__}
    (cache / "aot_manifest.json").write_text(json.dumps(man, indent=1))
    print(f"aot: {len(done)} of {len(mods)} modules compiled for sm_{arch} in {man['compile_s']:.0f} s "
          f"(CPU run {run_s:.0f} s), {len(failed)} failed -> {cache}")
    return man


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m fullbody_grasp.pipeline.kernel_cache", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("aot", help="compile the campaign stages' warp modules for a GPU arch on this machine")
    a.add_argument("--cache", required=True, help="kernel cache folder (WARP_CACHE_PATH of the GPU run)")
    a.add_argument("--stages", nargs="+", default=["hand", "body"])
    a.add_argument("--arch", type=int, default=90, help="CUDA compute capability x10 (H100/H200: 90)")
    a.add_argument("--profile", default="gpu")
    a.add_argument("--workers", type=int, default=2)
    a.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    cache = Path(args.cache).resolve()
    cache.mkdir(parents=True, exist_ok=True)
    aot(cache, args.stages, args.arch, args.profile, args.workers, args.overrides)


if __name__ == "__main__":
    sys.exit(main())
