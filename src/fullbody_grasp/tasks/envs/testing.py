"""Small stand-ins for tests of the prior environments, independent of the humanoid build.

``stick_humanoid_mjcf``: a capsule stick figure in the T-pose with the SMPL-X body names the envs
use (pelvis with a free joint; legs, spine, neck, head, arms; a right hand with ``fingers`` of
three phalanges each), three hinges ``<body>_x/_y/_z`` per non-root joint, in the layout of the
real humanoid MJCF (``humanoid.mjcf``). ``sine_segments``: smooth reference motions in
simulator coordinates (small sinusoidal hinge angles, a slowly drifting standing root).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .motion_lib import Segment

FINGERS = ("thumb", "index", "middle", "ring", "pinky")


def _tree(fingers) -> list:
    """(name, parent, offset from parent (m), hinges?)"""
    t = [("pelvis", None, (0, 0, 0), False)]
    for side, y in (("left", 0.1), ("right", -0.1)):
        t += [(f"{side}_hip", "pelvis", (0, y, -0.06), True), (f"{side}_knee", f"{side}_hip", (0, 0, -0.4), True),
              (f"{side}_ankle", f"{side}_knee", (0, 0, -0.4), True),
              (f"{side}_foot", f"{side}_ankle", (0.08, 0, -0.05), True)]
    t += [("spine1", "pelvis", (0, 0, 0.1), True), ("spine2", "spine1", (0, 0, 0.12), True),
          ("spine3", "spine2", (0, 0, 0.12), True), ("neck", "spine3", (0, 0, 0.16), True),
          ("head", "neck", (0, 0, 0.1), True)]
    for side, s in (("left", 1), ("right", -1)):
        t += [(f"{side}_collar", "spine3", (0, s * 0.07, 0.1), True),
              (f"{side}_shoulder", f"{side}_collar", (0, s * 0.12, 0), True),
              (f"{side}_elbow", f"{side}_shoulder", (0, s * 0.26, 0), True),
              (f"{side}_wrist", f"{side}_elbow", (0, s * 0.25, 0), True)]
    for k, f in enumerate(fingers):
        x = -0.03 + 0.06 * k / max(len(fingers) - 1, 1)
        parent, off = "right_wrist", (x, -0.09, 0)
        for seg in (1, 2, 3):
            t.append((f"right_{f}{seg}", parent, off, True))
            parent, off = f"right_{f}{seg}", (0, -0.03, 0)
    return t


def stick_humanoid_mjcf(path: Path, fingers=FINGERS, root_z: float = 0.98) -> Path:
    tree = _tree(fingers)
    children: dict = {}
    for name, parent, off, _ in tree:
        children.setdefault(parent, []).append((name, off))
    info = {n: (p, o, h) for n, p, o, h in tree}

    def radius(name):
        return 0.008 if any(f in name for f in FINGERS) else 0.035

    def body(name, indent):
        parent, off, hinged = info[name]
        pad = "  " * indent
        pos = "0 0 %g" % root_z if parent is None else " ".join(f"{v:g}" for v in off)
        L = [f'{pad}<body name="{name}" pos="{pos}">']
        if parent is None:
            L.append(f'{pad}  <freejoint name="root"/>')
            L.append(f'{pad}  <geom name="{name}_g" type="box" size="0.07 0.09 0.05" density="1000"/>')
        else:
            lo = "-0.6" if "knee" not in name else "-0.1"
            for ax, a in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")):
                L.append(f'{pad}  <joint name="{name}_{ax}" type="hinge" axis="{a}" range="{lo} 0.6"/>')
            kids = children.get(name, [])
            if kids:
                v = np.asarray(kids[0][1], float)
                a, b = 0.2 * v, 0.8 * v
                L.append(f'{pad}  <geom name="{name}_g" type="capsule" fromto="{a[0]:g} {a[1]:g} {a[2]:g} '
                         f'{b[0]:g} {b[1]:g} {b[2]:g}" size="{radius(name)}" density="1000"/>')
            else:
                L.append(f'{pad}  <geom name="{name}_g" type="sphere" size="{radius(name) * 1.2:g}" density="1000"/>')
        for kid, _ in children.get(name, []):
            L += body(kid, indent + 1)
        L.append(f"{pad}</body>")
        return L

    lines = ['<mujoco model="stick_humanoid">', '<compiler angle="radian"/>', "<worldbody>"]
    lines += body("pelvis", 1) + ["</worldbody>", "</mujoco>"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def sine_segments(n_dofs: int, n_segments: int = 2, frames: int = 40, fps: float = 30.0, amplitude: float = 0.2,
                  root_z: float = 0.98, seed: int = 0) -> list[Segment]:
    """Reference segments: hinge angle_i(t) = A sin(w_i t + p_i), root drifting at a few cm/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps
    out = []
    for k in range(n_segments):
        w = rng.uniform(1.0, 4.0, n_dofs)
        p = rng.uniform(0, 2 * np.pi, n_dofs)
        q = amplitude * np.sin(w[None] * t[:, None] + p[None])
        root = np.stack([0.05 * t + k, 0.02 * t, np.full_like(t, root_z)], 1)
        yaw = 0.3 * t
        quat = np.stack([np.zeros_like(t), np.zeros_like(t), np.sin(yaw / 2), np.cos(yaw / 2)], 1)
        out.append(Segment(f"sine{k}", root.astype(np.float32), quat.astype(np.float32), q.astype(np.float32)))
    return out
