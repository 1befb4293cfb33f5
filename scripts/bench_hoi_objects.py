#!/usr/bin/env python
"""Benchmark: several train objects in one HOI run, two ways, on the warp CPU device.

  (a) one scene, a different object per block of worlds (``sim.Scene(cfg, hum, [obj_1, ..])``);
  (b) one scene per object, each with its share of the worlds, stepped one after the other.

Same humanoid (the stick test figure: the SMPL-X humanoid needs the pipeline's outputs), same
zero actions, same worlds in total; policy steps per second after a warm-up, the two layouts
measured alternately (the machine is shared). Writes ``reports/bench/hoi_multiobject.json``.

    PYTHONPATH=src python scripts/bench_hoi_objects.py --worlds 16 --objects 2 4 --steps 20
"""
from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--worlds", type=int, default=16, help="worlds in total (default 16)")
    ap.add_argument("--objects", type=int, nargs="+", default=[2, 4], help="numbers of objects to try")
    ap.add_argument("--steps", type=int, default=20, help="timed policy steps per layout and round")
    ap.add_argument("--rounds", type=int, default=2, help="alternating rounds (a, b, a, b, ...)")
    ap.add_argument("--out", type=Path, default=Path("reports/bench/hoi_multiobject.json"))
    args = ap.parse_args(argv)

    import torch

    from fullbody_grasp.config import load_config
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.sim.testing import primitive_object
    from fullbody_grasp.tasks.envs.testing import stick_humanoid_mjcf

    torch.set_num_threads(1)
    cfg = load_config("smoke")
    tmp = Path(tempfile.mkdtemp(prefix="bench_hoi_objects_"))
    hum = stick_humanoid_mjcf(tmp / "humanoid" / "humanoid.xml").parent
    sizes = [(0.1, 0.1, 0.1), (0.16, 0.12, 0.06), (0.06, 0.06, 0.2), (0.12, 0.08, 0.08)]
    dirs = []
    for k in range(max(args.objects)):
        d = tmp / "objects" / f"obj{k}"
        primitive_object(d, cfg, "box" if k % 2 == 0 else "cylinder", size=sizes[k % 4], radius=0.03 + 0.01 * k,
                         height=0.1 + 0.03 * k, mass=0.3 + 0.2 * k)
        dirs.append(d)

    def rate(scenes):
        for sc in scenes:                                   # warm-up
            sc.step(torch.zeros(sc.W, sc.num_actions))
        t0 = time.perf_counter()
        for _ in range(args.steps):
            for sc in scenes:
                sc.step(torch.zeros(sc.W, sc.num_actions))
        return args.steps / (time.perf_counter() - t0)      # policy steps of all worlds per second

    rows = []
    for n in args.objects:
        one = [Scene(cfg, hum, dirs[:n], args.worlds, "cpu")]
        per = [Scene(cfg, hum, d, w, "cpu") for d, w in zip(dirs[:n], _blocks(n, args.worlds))]
        a, b = [], []
        for _ in range(args.rounds):
            a.append(rate(one))
            b.append(rate(per))
        rows.append({"objects": n, "worlds": args.worlds,
                     "one_scene_object_per_world": {"steps_per_s": max(a), "world_steps_per_s": max(a) * args.worlds},
                     "scene_per_object": {"steps_per_s": max(b), "world_steps_per_s": max(b) * args.worlds},
                     "speedup_one_scene": max(a) / max(b)})
        print(json.dumps(rows[-1]))
    out = {"what": "HOI multi-object layouts, zero actions, stick humanoid + box/cylinder objects",
           "device": "cpu (warp)", "machine": platform.processor() or platform.machine(),
           "torch_threads": 1, "steps": args.steps, "rounds": args.rounds, "results": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


def _blocks(n, w):
    from fullbody_grasp.sim.builder import object_blocks

    return object_blocks(n, w)


if __name__ == "__main__":
    main()
