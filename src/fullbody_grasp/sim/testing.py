"""Small stand-in assets for tests and the benchmark when the real ones are not built yet.

``hand_mjcf``: a free-floating "pelvis" box carrying a right wrist (3 hinges) with a palm box and
fingers of capsule phalanges (3 hinges per joint, SMPL-X joint names), so the scene's hand logic
(subtree of ``right_wrist``) and PD path are exercised exactly as with the SMPL-X humanoid.
``primitive_object``: a box or cylinder run through ``objects.prepare_object`` (same files as the
``prepare_objects`` stage writes).
"""
from __future__ import annotations

from pathlib import Path

from ..objects import prepare_object

FINGERS = ["index", "middle", "pinky", "ring", "thumb"]


def hand_mjcf(path: Path, n_fingers: int = 3, n_seg: int = 3, root_z: float = 1.0, free: bool = True,
              finger_range=(-0.3, 1.6), kp=None, kv=None, finger_effort_limit: float | None = None) -> Path:
    """Write the stand-in hand MJCF; returns its path. ``kp``/``kv``: optional position actuators.
    ``finger_effort_limit`` (N m): every finger hinge's actuator effort bound, as the humanoid's
    (``humanoid.finger_effort_limit``, written the same way by humanoid/build.py); None: unbounded."""
    L = ['<mujoco model="testhand">', '<compiler angle="radian"/>', "<worldbody>",
         f'<body name="pelvis" pos="0 0 {root_z}">']
    if free:
        L.append('<freejoint name="root"/>')
    L += ['<geom name="pelvis_g" type="box" size="0.08 0.08 0.08" density="1000"/>',
          '<body name="right_wrist" pos="0.12 0 0">']
    axes = [("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")]
    joints = []
    for ax, a in axes:
        L.append(f'<joint name="right_wrist_{ax}" type="hinge" axis="{a}" range="-1 1"/>')
        joints.append(f"right_wrist_{ax}")
    L.append('<geom name="palm_g" type="box" size="0.045 0.04 0.012" pos="0.05 0 0" density="1000"/>')
    for fi, fn in enumerate(FINGERS[:n_fingers]):
        y = -0.03 + 0.06 * fi / max(n_fingers - 1, 1)
        pos = f"0.1 {y:.3f} 0"
        for s in range(1, n_seg + 1):
            L.append(f'<body name="right_{fn}{s}" pos="{pos}">')
            for ax, a in axes:
                lo, hi = finger_range if ax == "y" else (-0.2, 0.2)
                frc = f' actuatorfrcrange="{-finger_effort_limit} {finger_effort_limit}"' if finger_effort_limit else ""
                L.append(f'<joint name="right_{fn}{s}_{ax}" type="hinge" axis="{a}" range="{lo} {hi}"{frc}/>')
                joints.append(f"right_{fn}{s}_{ax}")
            L.append(f'<geom name="right_{fn}{s}_g" type="capsule" fromto="0 0 0 0.026 0 0" size="0.009" '
                     'density="1000"/>')
            pos = "0.034 0 0"
        L += ["</body>"] * n_seg
    L += ["</body>", "</body>", "</worldbody>"]
    if kp is not None:
        L.append("<actuator>")
        L += [f'<position joint="{j}" kp="{kp}" kv="{kv or 0}"/>' for j in joints]
        L.append("</actuator>")
    L.append("</mujoco>")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L) + "\n")
    return path


def primitive_object(out_dir: Path, cfg, kind: str = "box", size=(0.1, 0.1, 0.1), radius: float = 0.03,
                     height: float = 0.2, mass: float | None = None) -> dict:
    """Write a box/cylinder object folder via ``prepare_object``; ``mass`` overrides density."""
    import copy

    import trimesh

    out_dir = Path(out_dir)
    mesh = trimesh.creation.box(extents=size) if kind == "box" else \
        trimesh.creation.cylinder(radius=radius, height=height, sections=24)
    src = out_dir.parent / f"_{out_dir.name}_src.ply"
    src.parent.mkdir(parents=True, exist_ok=True)
    mesh.export(src)
    c = copy.deepcopy(cfg)
    if mass is not None:
        c.sim.object_density = mass / mesh.volume
    c.objects.coacd_max_convex_hull = 1 if kind == "box" else c.objects.coacd_max_convex_hull
    return prepare_object(src, out_dir, c)
