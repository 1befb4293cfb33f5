"""The simulator benchmark's measurement (``stages/bench.py``, ``bench_contacts.py``, ``bench_training.py``
write it to reports/): ``Scene.step`` with its state readout against the raw MuJoCo solver substeps on the same
model and device, and the assets and machine labels the reports carry."""
from __future__ import annotations

import json
import platform
import time
from pathlib import Path

import mujoco_warp as mjw
import torch
import warp as wp

from .scene import Scene
from .testing import hand_mjcf, primitive_object


def bench_assets(cfg, results_dir: Path, humanoid, object_dir, tmp: Path):
    """(humanoid folder, object folder, labels) to measure on: the given or built ones under ``results_dir``
    (results/<profile>), else stand-ins written under ``tmp`` (sim.testing), labelled as such."""
    res = Path(results_dir)
    hum = Path(humanoid) if humanoid else res / "humanoid"
    label = {"humanoid": str(hum)}
    if not (hum.exists() and any(hum.glob("*.xml"))):
        hum = hand_mjcf(tmp / "humanoid" / "humanoid.xml", n_fingers=5, root_z=0.3).parent
        label["humanoid"] = "stand-in hand (sim.testing.hand_mjcf, 5 fingers): humanoid not built"
    if object_dir:
        obj = Path(object_dir)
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
    wp.synchronize_device(dev)
    if torch.cuda.is_available():
        torch.cuda.synchronize()


def _timed(loop, warmup: int, steps: int, dev) -> float:
    """Seconds of ``loop(steps)`` after ``loop(warmup)``, the device synchronised around the timed part."""
    loop(warmup)
    _sync(dev)
    t0 = time.perf_counter()
    loop(steps)
    _sync(dev)
    return time.perf_counter() - t0


def measure(cfg, hum, obj, worlds: int, device: str, steps: int, warmup: int) -> dict:
    """``Scene.step`` + state readout vs the raw solver substeps on the same model, ``worlds`` worlds: rates,
    ratio, build time, NaN resets, overflow and accuracy-limit counts (reports/bench.json's rows)."""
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

    env_s = _timed(env_loop, warmup, steps, sc.wp_device)
    nan, ovf = sc.nan_count, sc.check_overflow()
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

        raw_s = _timed(raw_loop, warmup, steps, sc.wp_device)
    env_rate, raw_rate = worlds * steps / env_s, worlds * steps / raw_s
    return {"worlds": worlds, "env_steps_per_s": round(env_rate, 1), "raw_steps_per_s": round(raw_rate, 1),
            "ratio_env_to_raw": round(env_rate / raw_rate, 4),
            "physics_steps_per_s_raw": round(raw_rate * sc.substeps, 1), "timed_policy_steps": steps,
            "build_s": round(build_s, 2), "cuda_graph": sc.graph is not None, "nan_resets": nan,
            "overflow_worlds": ovf, "iteration_limit_worlds": sc.iteration_limit_count,
            "accuracy_limit_worlds_by_kind": iter_bits, "contacts_per_world_last_step": contacts_per_world, "njmax": sc.njmax, "nconmax": sc.nconmax,
            "num_actions": sc.num_actions, "bodies_per_world": sc.B_local}


def device_name(device: str) -> str:
    """The GPU's name, else the CPU model."""
    if device.startswith("cuda"):
        return torch.cuda.get_device_name(torch.device(device))
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "cpu"


def merge_write(path: Path, kind: str, entry: dict) -> None:
    """Merge ``entry`` into ``path``'s JSON under ``sim.<kind>``."""
    path = Path(path)
    data = json.loads(path.read_text()) if path.exists() else {}
    data.setdefault("sim", {})[kind] = entry
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")
