"""Re-key a CPU-built sm_90 kernel archive to the module identifiers of the current code (issue 22).

    python scripts/rekey_aot_cache.py OLD_CACHE_DIR OUT_DIR    (OLD_CACHE_DIR: an unpacked
    warpcache_*.tar.xz, i.e. holding 1.19.0/<module id>/; OUT_DIR/1.19.0/ gets the re-keyed entries,
    OUT_DIR/remap.json says what was done)

Why: warp's module hash folds in every module option, ``cpu_compiler_flags`` included, also for the
CUDA binary. ``models/gpu/warpcache_sm90_aot.tar.xz`` was compiled before ``log.configure_warp`` pinned
the CPU flags to x86-64-v3 (determinism), so 66 of its 68 modules sat under identifiers that no run
of today's code asks for: a GPU call would have compiled them all again.

How: the script runs the hand and body campaign stages on the CPU at a tiny scale (like
``pipeline.kernel_cache aot``: the same modules load), then for every loaded module recomputes its
hash from today's kernels with warp's default CPU flags (what the old archive was built with). Only
where that hash equals the archive's (kernel sources, referenced functions, constants and all other
options identical; CUDA code does not depend on the CPU flags) and the archive's kernel symbols are
today's is the cubin copied under today's identifier. Modules without such a match are compiled for
sm_90 here (``wp.compile_aot_module``). Rebuild from scratch (``pipeline.kernel_cache aot``) when
newton, mujoco_warp or our kernels change.
"""
import argparse
import json
import shutil
import sys
from pathlib import Path



def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old", type=Path, help="unpacked old archive (holds 1.19.0/<module id>/)")
    ap.add_argument("out", type=Path, help="where the re-keyed 1.19.0/<module id>/ and remap.json go")
    ap.add_argument("--tmp", type=Path, default=Path("/tmp/rekey_aot"), help="store/out folders of the tiny CPU run")
    a = ap.parse_args()
    import warp as wp   # after the arguments: --help needs no warp

    wp.init()
    default_flags = wp.config.cpu_compiler_flags     # before configure_warp (inside train) pins them
    from warp._src import context as C

    from fullbody_grasp.pipeline.kernel_cache import loaded_modules, tiny_run

    tiny_run(("hand", "body"), "gpu", a.tmp)
    old_flags = C._resolve_cpu_compiler_flags(None, default_flags)
    arch = {p.name: p for p in (a.old / "1.19.0").iterdir() if p.is_dir()}
    res = {"old_flags": old_flags, "current_flags": wp.config.cpu_compiler_flags, "same": [], "remapped": [],
           "compiled_here": [], "unmatched": []}
    dest = a.out / "1.19.0"
    mods = loaded_modules()
    for m in mods:
        bd = m.options["block_dim"]
        cur_id = m.get_module_identifier()
        if cur_id in arch:
            shutil.copytree(arch[cur_id], dest / cur_id, dirs_exist_ok=True)
            res["same"].append(cur_id)
            continue
        opts = dict(m.resolve_options(wp.config, block_dim=bd))
        opts["cpu_compiler_flags"] = old_flags
        h = C.ModuleHasher(m._get_live_kernels(), opts).get_hash().hex()
        cur_h = m.get_module_hash(bd).hex()
        name = m.name[:-8] + h[:8] if m.name.endswith("_" + cur_h[:8]) else m.name   # unique modules carry their hash
        old_id = f"wp_{name}_{h[:7]}"
        ok = old_id in arch
        if ok:
            meta = json.loads((arch[old_id] / f"{old_id}.meta").read_text())
            syms = {k.get_mangled_name(kernel_hash=kh) for kh, k in m.hashers[bd].unique_kernels.items()}
            ok = {k.split("_cuda_kernel_")[0] for k in meta} <= syms
        if ok:
            (dest / cur_id).mkdir(parents=True, exist_ok=True)
            for f in arch[old_id].iterdir():
                shutil.copy2(f, dest / cur_id / f.name.replace(old_id, cur_id))
            res["remapped"].append([old_id, cur_id])
            continue
        try:
            wp.compile_aot_module(m, arch=90)
            src = Path(wp.config.kernel_cache_dir) / cur_id
            (dest / cur_id).mkdir(parents=True, exist_ok=True)
            for f in src.iterdir():
                if f.name.endswith((".sm90.cubin", ".meta")):
                    shutil.copy2(f, dest / cur_id / f.name)
            res["compiled_here"].append(cur_id)
        except Exception as e:   # noqa: BLE001 - recorded; the GPU compiles what is missing
            res["unmatched"].append(f"{cur_id}: {type(e).__name__}: {e}")
    res["loaded"] = len(mods)
    (a.out / "remap.json").write_text(json.dumps(res, indent=1))
    print(f"{len(mods)} modules loaded: {len(res['same'])} already keyed right, {len(res['remapped'])} re-keyed, "
          f"{len(res['compiled_here'])} compiled here, {len(res['unmatched'])} left for the GPU -> {dest}")


if __name__ == "__main__":
    sys.exit(main())
