#!/usr/bin/env python
"""Benchmark: env steps/s of ``Scene.step`` (PD targets + substeps + contact sensors + NaN guard +
state readout) next to the raw ``SolverMuJoCo.step`` loop of the same model, in the same run.

    PYTHONPATH=src python stages/bench.py --device cuda --worlds 2048 4096 8192
    PYTHONPATH=src python stages/bench.py --device cpu --worlds 4 16 --steps 20

Units: one env step = one policy step of one world (= sim_hz/policy_hz physics substeps); the raw
rate is in the same units (substeps x solver.step per iteration). On CUDA both loops replay a
CUDA graph. Results merge into ``--out`` (default ``reports/bench.json``) under
``sim.<device kind>`` without touching other sections. Needs only newton, warp, mujoco, torch,
trimesh (and pyyaml for the config); the humanoid and object default to
``results/<profile>/{humanoid, objects/<first>}`` and fall back to the stand-in hand + box
(``fullbody_grasp.sim.testing``), which the output then says.
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def _parser():
    p = argparse.ArgumentParser(prog="stages/bench.py", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--profile", default="smoke", help="config profile (sim constants; default smoke)")
    p.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N")
    p.add_argument("--worlds", type=int, nargs="+", default=[4, 16], help="world counts to measure")
    p.add_argument("--steps", type=int, default=None, help="timed policy steps (default 20 on CPU, 200 on CUDA)")
    p.add_argument("--warmup", type=int, default=None, help="untimed policy steps first (default 3 / 20)")
    p.add_argument("--humanoid", default=None, help="humanoid folder (default results/<profile>/humanoid)")
    p.add_argument("--object", default=None, help="object folder (default results/<profile>/objects/<first>)")
    p.add_argument("--out", default=str(ROOT / "reports" / "bench.json"), help="JSON to merge results into")
    p.add_argument("--per-profile-out", default=None, help="also write this run alone to this path")
    return p


def _assets(cfg, args, tmp: Path):
    from fullbody_grasp.sim.testing import hand_mjcf, primitive_object

    res = ROOT / "results" / cfg.profile
    hum = Path(args.humanoid) if args.humanoid else res / "humanoid"
    label = {"humanoid": str(hum)}
    if not (hum.exists() and any(hum.glob("*.xml"))):
        hum = hand_mjcf(tmp / "humanoid" / "humanoid.xml", n_fingers=5, root_z=0.3).parent
        label["humanoid"] = "stand-in hand (sim.testing.hand_mjcf, 5 fingers): humanoid not built"
    if args.object:
        obj = Path(args.object)
    else:
        objs = sorted(p.parent for p in (res / "objects").glob("*/info.json"))
        obj = objs[0] if objs else None
    if obj is None:
        obj = tmp / "objects" / "box"
        primitive_object(obj, cfg, "box", size=(0.06, 0.06, 0.12))
        label["object"] = "stand-in box 6x6x12 cm (objects not prepared)"
    else:
        label["object"] = str(obj)
    return hum, obj, label


def _sync(dev):
    import torch
    import warp as wp

    wp.synchronize_device(dev)
    if torch.cuda.is_available():
        torch.cuda.synchronize()


def measure(cfg, hum, obj, worlds: int, device: str, steps: int, warmup: int) -> dict:
    import torch
    import warp as wp

    from fullbody_grasp.sim import Scene

    t0 = time.perf_counter()
    sc = Scene(cfg, hum, obj, worlds, device)
    build_s = time.perf_counter() - t0
    top = cfg.sim.table_height
    ext = json.loads((Path(obj) / "info.json").read_text())["extents"]
    sc.reset(object_pose=torch.tensor([0.35, 0.0, top + ext[2] / 2 + 1e-3, 0, 0, 0, 1.0]))
    gen = torch.Generator(device=sc.device).manual_seed(cfg.run.seed)
    acts = 0.1 * torch.randn(8, worlds, sc.num_actions, device=sc.device, generator=gen)

    def env_loop(n):
        for i in range(n):
            sc.step(acts[i % 8])
            s = sc.state()
            torch.cat([v.reshape(worlds, -1).float() for v in s.values()], 1)   # readout

    env_loop(warmup)
    _sync(sc.wp_device)
    t0 = time.perf_counter()
    env_loop(steps)
    _sync(sc.wp_device)
    env_s = time.perf_counter() - t0
    nan, ovf = sc.nan_count, sc.check_overflow()
    import mujoco_warp as mjw

    bits = sc.overflow_t
    iter_bits = {k: int(((bits & int(getattr(mjw.OverflowType, k))) != 0).sum().item())
                 for k in ("ITERATIONS", "LS_ITERATIONS", "CCD", "EPA_HORIZON")}
    try:
        contacts_per_world = float(sc.solver.mjw_data.nacon.numpy()[0]) / worlds
    except Exception:  # noqa: BLE001 - diagnostic only
        contacts_per_world = None

    # raw solver: the same model, solver and states, substeps x solver.step, nothing else
    def raw_substeps():
        s0, s1 = sc.state_0, sc.state_1
        for _ in range(sc.substeps):
            sc.solver.step(s0, s1, sc.control, None, sc.dt)
            s0, s1 = s1, s0

    graph = None
    with wp.ScopedDevice(sc.wp_device):
        raw_substeps()
        if sc.wp_device.is_cuda:
            with wp.ScopedCapture() as cap:
                raw_substeps()
            graph = cap.graph

        def raw_loop(n):
            for _ in range(n):
                if graph is not None:
                    wp.capture_launch(graph)
                else:
                    raw_substeps()

        raw_loop(warmup)
        _sync(sc.wp_device)
        t0 = time.perf_counter()
        raw_loop(steps)
        _sync(sc.wp_device)
        raw_s = time.perf_counter() - t0
    env_rate, raw_rate = worlds * steps / env_s, worlds * steps / raw_s
    return {"worlds": worlds, "env_steps_per_s": round(env_rate, 1), "raw_steps_per_s": round(raw_rate, 1),
            "ratio_env_to_raw": round(env_rate / raw_rate, 4),
            "physics_steps_per_s_raw": round(raw_rate * sc.substeps, 1), "timed_policy_steps": steps,
            "build_s": round(build_s, 2), "cuda_graph": sc.graph is not None, "nan_resets": nan,
            "overflow_worlds": ovf, "iteration_limit_worlds": sc.iteration_limit_count,
            "accuracy_limit_worlds_by_kind": iter_bits, "contacts_per_world_last_step": contacts_per_world, "njmax": sc.njmax, "nconmax": sc.nconmax,
            "num_actions": sc.num_actions, "bodies_per_world": sc.B_local}


def device_name(device: str) -> str:
    if device.startswith("cuda"):
        import torch

        return torch.cuda.get_device_name(torch.device(device))
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "cpu"


def merge_write(path: Path, kind: str, entry: dict) -> None:
    path = Path(path)
    data = json.loads(path.read_text()) if path.exists() else {}
    data.setdefault("sim", {})[kind] = entry
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")


def main(argv=None) -> None:
    import os

    import mujoco
    import newton
    import torch
    import warp as wp

    from fullbody_grasp.config import load_config
    from fullbody_grasp.log import get_logger

    torch.set_num_threads(max(1, min(os.cpu_count() or 1, 16)))
    log = get_logger("bench")
    args = _parser().parse_args(argv)
    cfg = load_config(args.profile)
    cuda = args.device.startswith("cuda")
    steps = args.steps or (200 if cuda else 20)
    warmup = args.warmup if args.warmup is not None else (20 if cuda else 3)
    with tempfile.TemporaryDirectory() as td:
        hum, obj, label = _assets(cfg, args, Path(td))
        rows = []
        for w in args.worlds:
            r = measure(cfg, hum, obj, w, args.device, steps, warmup)
            log.info("%d worlds: env %.0f steps/s, raw %.0f steps/s, ratio %.3f", w, r["env_steps_per_s"],
                     r["raw_steps_per_s"], r["ratio_env_to_raw"])
            rows.append(r)
    entry = {"date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), "device": args.device,
             "device_name": device_name(args.device), "host_cpus": os.cpu_count(),
             "versions": {"newton": newton.__version__, "warp": wp.__version__, "mujoco": mujoco.__version__,
                          "torch": torch.__version__},
             "sim_hz": cfg.sim.sim_hz, "policy_hz": cfg.sim.policy_hz, "profile": cfg.profile, **label,
             "units": "env step = one policy step of one world (sim_hz/policy_hz physics substeps)",
             "results": rows}
    kind = "cuda" if cuda else "cpu"
    merge_write(Path(args.out), kind, entry)
    if args.per_profile_out:
        merge_write(Path(args.per_profile_out), kind, entry)
    log.info("wrote %s (sim.%s)", args.out, kind)


if __name__ == "__main__":
    main()
