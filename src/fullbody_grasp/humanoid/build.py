"""SMPL-X model file -> humanoid (bodies, limits, gains) -> MJCF + meshes + summary.json."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from ..bodymodel.skeleton import JOINT_NAMES
from ..log import get_logger
from .bodies import build_bodies
from .gains import hinge_gains
from .limits import humanoid_limits
from .mjcf import AXES, root_pose, write_mjcf

log = get_logger("humanoid")
SUMMARY_VERSION = 1
_FINGERS = ("index", "middle", "pinky", "ring", "thumb")


def is_finger(name: str) -> bool:
    return any(name.removeprefix("left_").removeprefix("right_").startswith(f) for f in _FINGERS)


def load_smplx_rest(model_file: Path) -> dict:
    """v_template, weights, rest joints (J_regressor @ v_template) and parents of a model file."""
    with np.load(model_file, allow_pickle=True) as z:
        v = np.asarray(z["v_template"], np.float64)
        w = np.asarray(z["weights"], np.float64)
        J = np.asarray(z["J_regressor"], np.float64) @ v
        parents = np.asarray(z["kintree_table"][0], np.int64).copy()
    parents[0] = -1
    return {"v_template": v, "weights": w, "joints": J, "parents": parents}


def build_humanoid(model_file: Path, hc, out_dir: Path, pose_stats: Optional[Path] = None) -> dict:
    """Build the humanoid of ``model_file`` with config ``hc`` (``cfg.humanoid``) into ``out_dir``;
    joint limits from ``pose_stats`` (the preprocess stage's ``pose_stats.npz``) when given, else
    the anatomical defaults. Returns the summary (also written to ``out_dir/summary.json`` by the stage)."""
    rest = load_smplx_rest(model_file)
    names = list(JOINT_NAMES)
    dropped = {n for n in names if any(n.startswith(p) for p in hc.drop_joint_prefixes)}
    unknown = [w for w in hc.welded_joints if w not in names or w in dropped]
    if unknown:
        raise ValueError(f"humanoid.welded_joints {unknown}: not kept SMPL-X joints; use names like 'left_wrist'")
    bodies = build_bodies(rest["v_template"], rest["weights"], rest["joints"], names, rest["parents"], dropped,
                          hc.density, hc.collision_shapes)
    actuated = [b.parent >= 0 and b.name not in hc.welded_joints for b in bodies]
    lim55, limit_source = humanoid_limits(names, hc, pose_stats)
    hinge_names, limits, gains, groups, efforts = [], {}, {}, {"body": [], "hand": []}, {}
    if hc.finger_effort_limit < 0:
        raise ValueError(f"humanoid.finger_effort_limit = {hc.finger_effort_limit}: N m per finger hinge, > 0 "
                         "(0 = unlimited)")
    for i, b in enumerate(bodies):
        if not actuated[i]:
            continue
        hand_group = b.name.startswith("right_") and (is_finger(b.name) or b.name == "right_wrist")
        g = hinge_gains(bodies, i, is_finger(b.name), hc)
        for k, (ax, _) in enumerate(AXES):
            h = f"{b.name}_{ax}"
            hinge_names.append(h)
            limits[h] = lim55[b.smplx_joint, k].tolist()
            gains[h] = list(g[k])
            if is_finger(b.name) and hc.finger_effort_limit > 0:
                efforts[h] = float(hc.finger_effort_limit)
            groups["hand" if hand_group else "body"].append(h)
    xml, excludes = write_mjcf(out_dir, bodies, actuated, limits, gains, hc.rest_contact_margin_m,
                               hc.rest_contact_poses_deg, efforts)
    pos0, quat0 = root_pose(bodies)
    total = sum(b.mass for b in bodies)
    log.info("humanoid: %d bodies, %d hinges (%d body + %d hand), %.1f kg, limits from %s",
             len(bodies), len(hinge_names), len(groups["body"]), len(groups["hand"]), total, limit_source)
    return {
        "format_version": SUMMARY_VERSION,
        "mjcf": xml.name,
        "frame": "bodies in SMPL-X's canonical frame (y up, facing +z, +x = body's left); the root's rest "
                 "quat turns it z up; hinges x, y, z per body in that order (R = Rx Ry Rz, scipy 'XYZ')",
        "qpos_layout": "MuJoCo qpos: pelvis position (3), pelvis quaternion w x y z (4), then joint_names",
        "root_body": bodies[0].name,
        "root_rest_pos_smplx": bodies[0].joint_pos.tolist(),
        "root_xml_pos": pos0.tolist(), "root_xml_quat_wxyz": quat0.tolist(),
        "bodies": [{"name": b.name, "smplx_joint": b.smplx_joint,
                    "parent": bodies[b.parent].name if b.parent >= 0 else None,
                    "actuated": bool(actuated[i]), "mass": b.mass, "volume": b.volume,
                    "rest_pos_smplx": b.joint_pos.tolist(), "com": b.com.tolist(),
                    "inertia": b.inertia.tolist(), "shape": b.shape,
                    "geom": {k: v for k, v in b.geom.items()}} for i, b in enumerate(bodies)],
        "joint_names": hinge_names,
        "dof": {"body": len(groups["body"]), "hand": len(groups["hand"]), "total": len(hinge_names),
                "body_joints": groups["body"], "hand_joints": groups["hand"],
                "welded": list(hc.welded_joints), "dropped": sorted(dropped, key=names.index)},
        "limits": limits, "limit_source": limit_source,
        "gains": {h: {"kp": g[0], "kd": g[1], "armature": g[2]} for h, g in gains.items()},
        "gain_mode": hc.pd_gain_mode,
        "total_mass": total,
        "smplx_joint_of_body": {b.name: b.smplx_joint for b in bodies},
        "rest_contact_excludes": [list(p) for p in excludes],
    }
