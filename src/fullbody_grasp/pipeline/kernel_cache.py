"""Warp kernels for the GPU compiled ahead, on a machine without one (issue 22's cold start).

``python -m fullbody_grasp.pipeline.kernel_cache aot --cache DIR [--stages hand body] [--arch 90]``
runs each campaign stage on the CPU at a tiny scale (2 worlds, 1 iteration, its skill evaluation:
the same config otherwise, so the same kernels), then compiles every warp module that run loaded
(``warp._src.context.user_modules`` with a CPU executable; MuJoCo-Warp's per-model "unique" modules
included) for ``sm_<arch>`` with ``wp.compile_aot_module`` into ``DIR`` (``WARP_CACHE_PATH``), and
writes ``DIR/aot_manifest.json`` (modules compiled, failed, seconds).

A module is compiled once per block size: warp keys a module's binary by its ``block_dim``, and a
CPU run launches every kernel with ``block_dim`` 1, where a CUDA run uses the launch's requested
size (256 when none is given) and, for occupancy queries, the module's own default. So the CPU run
is recorded (``recording``): every launch's requested ``block_dim`` per module, and the arguments of
the MuJoCo-Warp kernel factories whose closures differ on a GPU run (``cuda_variants``): the N^2
broadphase is specialised on the world count (the gpu profile's training and evaluation counts, not
the tiny run's 2), the sparse JTDAJ update on its threads per group (1 on CPU, 32 on CUDA with the
elliptic cone), the fused sparse LD solve runs with ``block_dim`` 1 on CPU and 128 on CUDA, newton's
FK is a level-parallel tile kernel on CUDA (a factory of the model's level width; recorded from the
CPU run's ``eval_fk`` calls) and its MuJoCo contact conversion runs with 32 threads on CUDA when a
scene's contact capacity is small. Each (module, block size) a GPU run would load is compiled for
``sm_<arch>``.

What it still cannot cover: code paths a CPU run never takes and this list does not name (a newer
newton or MuJoCo-Warp may add some). Those are compiled by the first GPU call; ``campaign train`` reports which (``kernels.compiled``)
and the call returns its cache (``scripts/gpu_campaign.sh``), so the next period loads them.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from collections import defaultdict
from contextlib import contextmanager
from pathlib import Path

CUDA_LAUNCH_BLOCK_DIM = 256    # warp's block_dim on CUDA for a launch that names none (CPU: 1)
# MuJoCo-Warp kernel factories whose arguments differ on a GPU run of the same scene (see cuda_variants)
FACTORIES = (("mujoco_warp._src.collision_driver", "_nxn_broadphase"), ("mujoco_warp._src.solver", "_JTDACJ_sparse"))


def loaded_modules() -> list:
    from warp._src.context import user_modules

    return [m for m in list(user_modules.values()) if m.execs]


@contextmanager
def recording():
    """Record what a CUDA run of the code inside would ask of the kernel cache beyond what the CPU
    loads: ``rec["launch"][module]`` = the block sizes its launches request (None: none named),
    ``rec["factory"][name]`` = the argument tuples the FACTORIES were called with, and
    ``rec["fk_tile"]`` = the (level width, write all, joint mask) of each ``newton.eval_fk`` call that
    CUDA would run as the tile kernel."""
    import inspect

    import newton  # lazy: newton is only needed for this tool
    import warp as wp

    from ..log import configure_warp  # lazy: the run's warp settings, before any module is named

    # first the run's warp settings: a unique module's name hashes the module options (the CPU compiler
    # flags included) when it is declared, so nothing may be imported with warp's defaults
    configure_warp()
    from newton._src.sim import articulation as art  # lazy: newton is only needed for this tool
    from newton._src.sim.articulation_cuda import FK_TILE_MIN_LEVEL_WIDTH  # lazy: newton is only needed for this tool

    assert newton.solvers.SolverMuJoCo   # a lazy import that binds eval_fk by name: load it before patching
    rec = {"launch": defaultdict(set), "factory": defaultdict(set), "fk_tile": set()}
    launch, tiled, fk = wp.launch, wp.launch_tiled, art.eval_fk
    fk_sig = inspect.signature(fk)

    def recorded(f):   # wp.launch / wp.launch_tiled, noting the block size each launch requests
        def g(kernel, *a, **k):
            rec["launch"][kernel.module].add(k.get("block_dim"))
            return f(kernel, *a, **k)
        return g

    def rec_fk(*a, **k):   # newton's FK: on CUDA a level-parallel tile kernel (a factory of the level width)
        b = fk_sig.bind(*a, **k)
        b.apply_defaults()
        model = b.arguments["model"]
        if model._fk_articulation_level_start is not None and model._fk_level_capacity >= FK_TILE_MIN_LEVEL_WIDTH:
            rec["fk_tile"].add((int(model._fk_level_capacity), b.arguments["body_flag_filter"] == art.BodyFlags.ALL,
                                b.arguments["joint_mask"] is not None))
        return fk(*a, **k)

    saved = []
    for mod in [m for name, m in list(sys.modules.items()) if name.startswith("newton") and m is not None]:
        if getattr(mod, "eval_fk", None) is fk:
            saved.append((mod, "eval_fk", fk))
            setattr(mod, "eval_fk", rec_fk)
    for mod_name, fn in FACTORIES:
        mod = importlib.import_module(mod_name)
        orig = getattr(mod, fn)

        def wrapper(*args, _orig=orig, _fn=fn):
            rec["factory"][_fn].add(tuple(args))
            return _orig(*args)

        saved.append((mod, fn, orig))
        setattr(mod, fn, wrapper)
    wp.launch, wp.launch_tiled = recorded(launch), recorded(tiled)
    try:
        yield rec
    finally:
        wp.launch, wp.launch_tiled = launch, tiled
        for mod, fn, orig in saved:
            setattr(mod, fn, orig)


def _cuda_block_dims(module, requested: set) -> set:
    """Block sizes a CUDA run loads ``module`` with: each launch's request (warp's CUDA default where
    none was named) and the module's own default (``wp.get_suggested_block_size`` loads that one)."""
    bds = {module.options["block_dim"]}
    bds |= {CUDA_LAUNCH_BLOCK_DIM if (b is None or b <= 0) else int(b) for b in requested}
    if any("_solve_LD_sparse_fused" in k for k in module.kernels):   # smooth.solve_LD: 1 on CPU only
        from mujoco_warp._src.types import BlockDim  # lazy: mujoco_warp is only needed for this tool

        bds.discard(1)
        bds.add(BlockDim.solve_LD_sparse_fused)
    if any("convert_mjw_contacts_to_newton" in k for k in module.kernels):
        bds.add(32)   # newton's SolverMuJoCo: 32 threads on CUDA when the contact capacity is small (an eval scene)
    return bds


def cuda_variants(rec: dict, tiny_worlds: int, world_counts: set) -> dict:
    """{module: block sizes} a GPU run of the recorded CPU run loads, at the GPU's world counts.

    - every recorded module at ``_cuda_block_dims``;
    - ``_nxn_broadphase(filter, 7 batch sizes, ...)``: a batch size equal to the tiny run's world count
      is the world count (unbatched arrays have 1), so the factory is called again with each of
      ``world_counts``; the new modules get the block sizes their CPU counterpart was launched with;
    - ``_JTDACJ_sparse(compact, cone, max_condim, block_dim, ...)``: with the elliptic cone the CPU
      passes ``block_dim`` 1, CUDA ``solver._JTDAJ_THREADS_PER_GROUP``;
    - newton's FK tile kernel for each recorded ``eval_fk`` call, at its tile block size.
    """
    out = {m: _cuda_block_dims(m, req) for m, req in rec["launch"].items()}
    fac = {fn: getattr(importlib.import_module(mn), fn) for mn, fn in FACTORIES}
    for args in rec["factory"].get("_nxn_broadphase", ()):
        cpu = fac["_nxn_broadphase"](*args).module
        for n in sorted(world_counts):
            new = (args[0], *[n if a == tiny_worlds else a for a in args[1:8]], *args[8:])
            m = fac["_nxn_broadphase"](*new).module
            out.setdefault(m, set()).update(out.get(cpu, _cuda_block_dims(cpu, set())))
    from mujoco_warp._src import solver  # lazy: mujoco_warp is only needed for this tool
    from mujoco_warp._src.types import ConeType  # lazy: mujoco_warp is only needed for this tool

    for args in rec["factory"].get("_JTDACJ_sparse", ()):
        if args[1] == ConeType.ELLIPTIC and len(args) > 3 and args[3] == 1:
            m = fac["_JTDACJ_sparse"](*args[:3], solver._JTDAJ_THREADS_PER_GROUP, *args[4:]).module
            out.setdefault(m, set()).add(m.options["block_dim"])
    from newton._src.sim.articulation_cuda import TILE_BLOCK_DIM, create_eval_articulation_fk_tile  # lazy: newton is only needed for this tool

    for args in rec.get("fk_tile", ()):
        m = create_eval_articulation_fk_tile(*args).module
        out.setdefault(m, set()).update({TILE_BLOCK_DIM, m.options["block_dim"]})
    return out


def compile_variant(module, block_dim: int, arch: int) -> bool:
    """Compile ``module`` at ``block_dim`` for ``sm_<arch>`` into the kernel cache (under the identifier
    a CUDA ``Module.load(device, block_dim)`` looks up); False if it was cached already."""
    import warp as wp

    return module._compile(None, output_arch=arch, options=module.resolve_options(wp.config, block_dim=block_dim))


TINY_WORLDS = 2


def _section(stage: str) -> str:
    return f"{stage}_prior" if stage in ("hand", "body", "fullbody") else "hoi"


def tiny_run(stages, profile: str, folder: Path, extra_sets=()) -> None:
    """Each campaign stage on the CPU at a tiny scale (``TINY_WORLDS`` worlds, 1 iteration, a short skill
    evaluation), the config otherwise as ``profile`` has it: the warp modules a run of the stage loads.
    Its store and outputs go under ``folder``. Used by ``aot`` and ``scripts/rekey_aot_cache.py``."""
    from .campaign import train  # lazy: campaign pulls the training stack

    w = TINY_WORLDS
    tiny = ["run.device=cpu", f"prior_eval.num_envs={w}", "prior_eval.body_seconds=0.2", "prior_eval.style_steps=2",
            "prior_eval.grasp_seconds=0.1"]
    for st in stages:
        sec = _section(st)
        sets = tiny + [f"{sec}.num_envs={w}", f"{sec}.ppo.num_mini_batches=1"] + list(extra_sets)
        train(argparse.Namespace(stage=st, profile=profile, variant="full", budget_s=1e9, store=str(folder / "_store"),
                                 out=str(folder / "_out" / st), no_eval=False, store_in_place=False,
                                 overrides=sets + [f"{sec}.max_iterations=1"]))


def aot(cache: Path, stages: list, arch: int, profile: str, workers: int, extra_sets: list) -> dict:
    os.environ["WARP_CACHE_PATH"] = str(cache)
    import warp as wp

    wp.config.kernel_cache_dir = str(cache)
    wp.init()
    from ..config import load_config  # lazy: the config stack is only needed when running

    gpu_cfg = load_config(profile, "full", list(extra_sets))
    worlds = {int(gpu_cfg.prior_eval.num_envs)} | {int(getattr(gpu_cfg, _section(st)).num_envs) for st in stages}
    t0 = time.time()
    with recording() as rec:
        tiny_run(stages, profile, cache, extra_sets)
    run_s = time.time() - t0
    mods = loaded_modules()
    rec["launch"] = {m: b for m, b in rec["launch"].items() if m.execs}   # a launch of size 0 loads nothing
    variants = cuda_variants(rec, TINY_WORLDS, worlds)
    for m in mods:
        variants.setdefault(m, {m.options["block_dim"]})
    jobs = sorted(((m, bd) for m, bds in variants.items() for bd in bds), key=lambda j: (j[0].name, j[1]))
    done, cached, failed = [], [], {}

    def one(job):
        m, bd = job
        ident = m.get_module_identifier(block_dim=bd)
        try:
            return ident, bd, ("compiled" if compile_variant(m, bd, arch) else "cached"), None
        except Exception as e:   # noqa: BLE001 - recorded, the GPU compiles what is missing
            return ident, bd, "failed", f"{type(e).__name__}: {e}"

    t1 = time.time()
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=max(1, workers)) as ex:
        for ident, bd, what, err in ex.map(one, jobs):
            if err:
                failed[ident] = err
            else:
                (done if what == "compiled" else cached).append(ident)
    man = {"arch": arch, "profile": profile, "stages": stages, "modules": len(mods),
           "gpu_world_counts": sorted(worlds), "variants": len(jobs),
           "variants_beyond_cpu_run": sorted(m.get_module_identifier(block_dim=bd) for m, bd in jobs
                                             if m not in mods or bd != m.options["block_dim"]),
           "compiled": sorted(done), "cached_before": sorted(cached), "failed": failed, "cpu_run_s": run_s,
           "compile_s": time.time() - t1, "warp": wp.__version__}
    (cache / "aot_manifest.json").write_text(json.dumps(man, indent=1))
    print(f"aot: {len(jobs)} module variants for sm_{arch} ({len(mods)} modules the CPU run loaded, "
          f"{len(man['variants_beyond_cpu_run'])} variants a GPU run asks beyond them): {len(done)} compiled in "
          f"{man['compile_s']:.0f} s, {len(cached)} cached already, {len(failed)} failed (CPU run {run_s:.0f} s) -> {cache}")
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
