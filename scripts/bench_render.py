#!/usr/bin/env python
"""Benchmark: rendering and exporting one 4 s clip (120 policy frames at 30 Hz) on the CPU.

    PYTHONPATH=src python scripts/bench_render.py                 # -> reports/bench_render.json + .png
    PYTHONPATH=src python scripts/bench_render.py --seconds 2 --no-mujoco

Self-contained (no pipeline outputs needed): the synthetic SMPL-X model (written to a temporary
folder), a procedural reach-and-lift motion of the right hand, a 8 cm box as the object, the
table. Measures, wall clock and process CPU time (all threads, so llvmpipe's too), each step of
what the render_rollouts stage does for one clip: SMPL-X forward, contacts, rendering the frames
(one row = rollout only; two rows = rollout above ground truth, as the stage renders), MP4, GIF,
PNG, the .npz and .rrd exports. ``--mujoco`` (default on) also times MuJoCo's own renderer on the
same deforming mesh (the alternative measured for docs/decisions.md). The machine's load average
is recorded: on a shared machine the wall time is an upper bound, the CPU time is the cost.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def _cpu() -> float:
    """CPU seconds of this process (all threads) and its finished children (ffmpeg)."""
    import resource

    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime


class Timer:
    def __init__(self):
        self.rows = {}

    def __call__(self, name):
        timer = self

        class _T:
            def __enter__(self):
                self.w, self.c = time.perf_counter(), _cpu()

            def __exit__(self, *a):
                timer.rows[name] = {"wall_s": round(time.perf_counter() - self.w, 3),
                                    "cpu_s": round(_cpu() - self.c, 3)}
        return _T()


def motion(T: int):
    import numpy as np
    from scipy.spatial.transform import Rotation

    t = np.linspace(0.0, 1.0, T)[:, None]
    s = np.clip(t * 1.6, 0, 1)
    body = np.zeros((T, 63))
    body[:, (17 - 1) * 3 + 2] = 1.2 * s[:, 0]        # right shoulder (joint 17) raises the arm
    body[:, (19 - 1) * 3 + 1] = -0.6 * s[:, 0]       # right elbow (joint 19)
    return {"transl": np.array([0.0, 0.0, 0.95]) + 0.02 * t,
            "global_orient": np.tile(Rotation.from_euler("x", 90, degrees=True).as_rotvec(), (T, 1)),
            "body_pose": body, "right_hand_pose": 0.5 * np.clip(t * 2 - 0.8, 0, 1) * np.ones((T, 45))}


def bench_mujoco(v0, faces, frames: int, size) -> dict:
    """MuJoCo's renderer on the same mesh: vertices replaced and re-uploaded every frame."""
    import numpy as np

    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    spec = mujoco.MjSpec()
    mesh = spec.add_mesh()
    mesh.name = "body"
    mesh.uservert = v0.astype(np.float32).ravel().tolist()
    mesh.userface = faces.ravel().tolist()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="body", rgba=[0.85, 0.7, 0.6, 1])
    spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1])
    model = spec.compile()
    data = mujoco.MjData(model)
    r = mujoco.Renderer(model, size[1], size[0])
    cam = mujoco.MjvCamera()
    cam.lookat[:] = v0.mean(0)
    cam.distance = 2.5
    mujoco.mj_forward(model, data)
    adr, n = model.mesh_vertadr[0], model.mesh_vertnum[0]
    base = model.mesh_vert[adr:adr + n].copy()
    w, c = time.perf_counter(), time.process_time()
    for i in range(frames):
        model.mesh_vert[adr:adr + n] = base * (1 + 0.01 * np.sin(i))
        mujoco.mjr_uploadMesh(model, r._mjr_context, 0)
        r.update_scene(data, cam)
        r.render()
    out = {"frames": frames, "view": list(size), "wall_s_per_frame": (time.perf_counter() - w) / frames,
           "cpu_s_per_frame": (time.process_time() - c) / frames}
    r.close()
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seconds", type=float, default=4.0, help="clip length (s) at 30 Hz")
    p.add_argument("--out", default=str(ROOT / "reports" / "bench_render.json"), help="JSON written here (+ .png)")
    p.add_argument("--no-mujoco", dest="mujoco", action="store_false", help="skip the MuJoCo renderer comparison")
    args = p.parse_args(argv)

    import numpy as np
    import torch
    import trimesh

    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.config import load_config
    from fullbody_grasp.eval.hand import hand_mesh_from_weights
    from fullbody_grasp.report import export, render

    torch.set_num_threads(1)
    cfg = load_config("smoke", "full", [])
    fps = float(cfg.sim.policy_hz)
    T = int(round(args.seconds * fps))
    tm = Timer()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_synthetic_smplx(tmp / "bm", seed=0)
        with tm("setup (body model, hand ids)"):
            model = export.body_model(tmp / "bm")
            faces = model.faces.astype(np.int64)
            hand = hand_mesh_from_weights(model.lbs_weights.numpy(), faces, cfg.eval.hand_joint_ids).vertex_ids
        params = motion(T)
        with tm("smplx forward"):
            v = export.vertices(model, params)
        wrist = v[:, hand].mean(1)
        obj = trimesh.creation.box((0.08, 0.08, 0.08))
        opos = wrist[T // 2] + np.array([0.0, 0.0, -0.02])
        m = export.Motion("bench/box@0", "policy rollout", params, fps, "box", np.tile(opos, (T, 1)),
                          np.tile([0.0, 0.0, 0.0, 1.0], (T, 1)), np.array([opos[0], opos[1], opos[2] - 0.04]),
                          np.array([0.0, 0.0, 0.0, 1.0]), {"profile": "bench"})
        with tm("contacts"):
            clip = export.mesh_clip(m, v, faces, hand, np.asarray(obj.vertices), np.asarray(obj.faces),
                                    [1.0, 0.6, 0.04], cfg.eval.contact_m, "benchmark clip")
        size = (cfg.render.view_width, cfg.render.view_height)
        with tm("render, 1 row (2 views)"):
            frames1 = list(render.render_frames([clip], size, cfg.render.closeup_m))
        with tm("render, 2 rows (4 views, as the stage)"):
            frames = list(render.render_frames([clip, clip], size, cfg.render.closeup_m))
        with tm("mp4"):
            n = render.write_mp4(frames, tmp / "c.mp4", fps, cfg.render.mp4_crf)
        with tm("gif"):
            render.write_gif(frames, tmp / "c.gif", fps, cfg.render.gif_stride, cfg.render.gif_scale,
                             (size[1], size[0]), cfg.render.gif_colors)
        with tm("png"):
            render.write_png(frames[render.still_frame(clip)], tmp / "c.png")
        with tm("npz export"):
            export.write_smplx_npz(m, tmp / "c.npz", np.asarray(obj.vertices), np.asarray(obj.faces))
        with tm("rrd export"):
            export.write_rrd(m, clip, tmp / "c.rrd")
        sizes = {s: (tmp / f"c.{s}").stat().st_size for s in ("mp4", "gif", "png", "npz", "rrd")}
        assert n == T == len(frames1)
        mj = bench_mujoco(v[0], faces, 10, size) if args.mujoco else None
    stage = [k for k in tm.rows if k != "render, 1 row (2 views)"]
    total = {"wall_s": round(sum(tm.rows[k]["wall_s"] for k in stage), 2),
             "cpu_s": round(sum(tm.rows[k]["cpu_s"] for k in stage), 2)}
    doc = {"what": f"render_rollouts for one {args.seconds:g} s clip ({T} frames at {fps:g} Hz), synthetic SMPL-X "
                   f"model, views {size[0]}x{size[1]}", "machine": platform.node(), "cpus": os.cpu_count(),
           "python": platform.python_version(),
           "renderer": "pyvista/VTK vtkEGLRenderWindow (Mesa llvmpipe)", "steps": tm.rows,
           "total_as_stage (2 rows + files)": total, "bytes": sizes, "mujoco_renderer": mj,
           "created_unix": int(time.time())}
    doc["load_average_1min"] = round(os.getloadavg()[0], 2)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2) + "\n")
    _figure(doc, out.with_suffix(".png"))
    print(json.dumps(doc, indent=2))
    return 0


def _figure(doc: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(doc["steps"])
    wall = [doc["steps"][k]["wall_s"] for k in names]
    cpu = [doc["steps"][k]["cpu_s"] for k in names]
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=100)
    y = range(len(names))
    ax.barh([i + 0.2 for i in y], wall, 0.4, label="wall clock (shared machine)", color="#9ecae1")
    ax.barh([i - 0.2 for i in y], cpu, 0.4, label="CPU time (all threads)", color="#3182bd")
    ax.set_yticks(list(y), names, fontsize=7)
    ax.invert_yaxis()
    ax.axvline(60, color="#d62728", ls="--", lw=1)
    ax.text(60, len(names) - 0.5, " 60 s", color="#d62728", fontsize=7)
    t = doc["total_as_stage (2 rows + files)"]
    ax.set_xlabel("seconds")
    ax.set_title(f"{doc['what']}\nstage total: {t['cpu_s']} s CPU, {t['wall_s']} s wall "
                 f"(load avg {doc['load_average_1min']} on {doc['cpus']} cores)", fontsize=7)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
