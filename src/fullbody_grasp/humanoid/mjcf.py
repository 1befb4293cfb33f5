"""Write the humanoid as MJCF (+ STL hull meshes), loadable by MuJoCo and Newton's ``add_mjcf``.

Layout (documented for ``sim`` in ``humanoid/__init__.py``): nested ``<body>`` elements named
after their SMPL-X joints, each at its rest joint position relative to its parent (``pos`` only;
identity ``quat``), the root ``pelvis`` with a ``<freejoint name="root">`` whose rest ``quat``
turns SMPL-X's y-up frame into the simulator's z-up world and whose rest ``pos`` stands the
T-pose on the floor at the origin. An actuated body has three hinges ``<body>_x``, ``_y``,
``_z`` (axes x, y, z, in that order: R = Rx Ry Rz), each with a ``<position>`` actuator carrying
its kp/kv (MuJoCo's position actuator is the paper's PD law). Mass and inertia are explicit
``<inertial>`` (the hull's); geoms carry ``density="0"``. Body pairs whose geoms touch in the
rest pose (within ``humanoid.rest_contact_margin_m``) get a ``<contact><exclude>``, so the body
does not push itself apart at rest; parent-child pairs are excluded by MuJoCo and Newton anyway.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

AXES = (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1"))
Y_UP_TO_Z_UP = Rotation.from_euler("x", 90, degrees=True)  # SMPL-X canonical (y up) -> world (z up)


def _f(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.atleast_1d(v))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    R = np.asarray(R, float)
    if np.linalg.det(R) < 0:
        R = R * np.array([1.0, 1.0, -1.0])  # a reflected OBB frame: flip one axis (a box is symmetric)
    x, y, z, w = Rotation.from_matrix(R).as_quat()
    return np.array([w, x, y, z])


def root_pose(bodies) -> tuple[np.ndarray, np.ndarray]:
    """(pos, quat wxyz) of the pelvis frame in the world: z up, lowest hull point on z = 0, x = y = 0."""
    R = Y_UP_TO_Z_UP.as_matrix()
    lowest = min(float(((b.hull_vertices + b.joint_pos - bodies[0].joint_pos) @ R.T)[:, 2].min()) for b in bodies)
    x, y, z, w = Y_UP_TO_Z_UP.as_quat()
    return np.array([0.0, 0.0, -lowest]), np.array([w, x, y, z])


def _geom(parent: ET.Element, b, name: str) -> None:
    g = b.geom
    if b.shape in ("capsule", "cylinder"):
        ET.SubElement(parent, "geom", name=name, type=b.shape, fromto=_f(g["fromto"]), size=_f(g["radius"]))
    elif b.shape == "box":
        ET.SubElement(parent, "geom", name=name, type="box", pos=_f(g["pos"]), quat=_f(_quat_wxyz(g["rot"])),
                      size=_f(g["half_extents"]))
    else:
        ET.SubElement(parent, "geom", name=name, type="mesh", mesh=f"{b.name}_hull")


def build_tree(bodies, actuated: list, limits: dict, gains: dict, excludes=(), efforts=None) -> ET.ElementTree:
    """The MJCF tree. ``actuated[i]``: body i has hinges; ``limits``/``gains`` keyed by hinge name;
    ``efforts``: {hinge: N m} effort limits (the joint's ``actuatorfrcrange``, which Newton reads as
    its effort limit, and the position actuator's ``forcerange``); hinges not in it are unlimited."""
    efforts = efforts or {}
    root = ET.Element("mujoco", model="smplx_humanoid")
    ET.SubElement(root, "compiler", angle="radian", meshdir="meshes", autolimits="true")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", density="0", condim="3", contype="1", conaffinity="1")
    asset = ET.SubElement(root, "asset")
    for b in bodies:
        if b.shape == "hull":
            ET.SubElement(asset, "mesh", name=f"{b.name}_hull", file=f"{b.name}.stl")
    world = ET.SubElement(root, "worldbody")
    elems = {}
    pos0, quat0 = root_pose(bodies)
    for i, b in enumerate(bodies):
        if b.parent < 0:
            e = ET.SubElement(world, "body", name=b.name, pos=_f(pos0), quat=_f(quat0))
            ET.SubElement(e, "freejoint", name="root")
        else:
            e = ET.SubElement(elems[b.parent], "body", name=b.name, pos=_f(b.joint_pos - bodies[b.parent].joint_pos))
        if actuated[i]:
            for ax, axis in AXES:
                h = f"{b.name}_{ax}"
                j = ET.SubElement(e, "joint", name=h, type="hinge", axis=axis, range=_f(limits[h]),
                                  armature=_f(gains[h][2]))
                if efforts.get(h, 0.0) > 0:
                    j.set("actuatorfrclimited", "true")
                    j.set("actuatorfrcrange", _f([-efforts[h], efforts[h]]))
        I = b.inertia
        ET.SubElement(e, "inertial", pos=_f(b.com), mass=_f(b.mass),
                      fullinertia=_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        _geom(e, b, f"{b.name}_geom")
        elems[i] = e
    act = ET.SubElement(root, "actuator")
    for i, b in enumerate(bodies):
        if actuated[i]:
            for ax, _ in AXES:
                h = f"{b.name}_{ax}"
                a = ET.SubElement(act, "position", name=h, joint=h, kp=_f(gains[h][0]), kv=_f(gains[h][1]),
                                  ctrlrange=_f(limits[h]))
                if efforts.get(h, 0.0) > 0:
                    a.set("forcelimited", "true")
                    a.set("forcerange", _f([-efforts[h], efforts[h]]))
    if excludes:
        con = ET.SubElement(root, "contact")
        for a, c in excludes:
            ET.SubElement(con, "exclude", body1=a, body2=c)
    ET.indent(root)
    return ET.ElementTree(root)


def rest_contacts(xml_path: Path, margin: float, poses=()) -> list[tuple[str, str]]:
    """Body pairs whose geoms are within ``margin`` of each other in MuJoCo's rest pose (qpos0)
    and in each of ``poses`` ({hinge name: angle in degrees}, e.g. the arms lowered: the fitted
    upper-arm capsules overlap the torso boxes there, and the PD would fight a 2 kN self-contact
    that pushes the hand 7 cm sideways; issue 18)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(xml_path))
    m.geom_margin[:] = margin
    d = mujoco.MjData(m)
    pairs = set()
    for pose in [{}] + [dict(p) for p in poses]:
        d.qpos[:] = m.qpos0
        for name, deg in pose.items():
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if j < 0:
                raise ValueError(f"humanoid.rest_contact_poses_deg: no hinge '{name}' (use names like 'right_shoulder_z')")
            d.qpos[m.jnt_qposadr[j]] = np.deg2rad(deg)
        mujoco.mj_forward(m, d)
        for c in d.contact[: d.ncon]:
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            n1, n2 = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b1), mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b2)
            pairs.add(tuple(sorted((n1, n2))))
    return sorted(pairs)


def write_mjcf(out_dir: Path, bodies, actuated, limits, gains, rest_margin: float, contact_poses=(),
               efforts=None) -> tuple[Path, list]:
    """Write ``out_dir/humanoid.xml`` and ``out_dir/meshes/*.stl``; returns (xml path, excluded pairs)."""
    import trimesh

    out_dir = Path(out_dir)
    (out_dir / "meshes").mkdir(parents=True, exist_ok=True)
    for b in bodies:
        if b.shape == "hull":
            trimesh.Trimesh(b.hull_vertices, b.hull_faces, process=False).export(out_dir / "meshes" / f"{b.name}.stl")
    xml = out_dir / "humanoid.xml"
    build_tree(bodies, actuated, limits, gains, efforts=efforts).write(xml)
    excludes = rest_contacts(xml, rest_margin, contact_poses)
    build_tree(bodies, actuated, limits, gains, excludes, efforts).write(xml)
    return xml, excludes
