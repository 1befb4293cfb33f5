"""The evaluation's start state, the one function that evaluation and training both call (issue 24,
SPEC d.11).

Evaluation (supp. "Metric details", ``eval.rollout``) starts every test clip with the humanoid at
rest in the T-pose (all hinges 0, the SMPL-X rest pose), standing (lowest body-model vertex on
the floor) at the clip's first root position with the clip's first heading (yaw only), the object
and the table where the clip has them at its first frame. Clips begin a fixed time before their
first contact (preprocessing), so starting at clip frame 0 starts "the same time before first
contact". Training (``tasks.envs.hoi_env``) puts a configurable share of its resets
(``hoi.tpose_start_share``) in this state through ``HOIReferences.start_*``, which
``references_from_clips`` fills by calling ``tpose_start_state`` on each clip: the two cannot
drift apart.

Poses are Newton's (x, y, z, qx, qy, qz, qw); the root pose is the humanoid's free-joint pose.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

# SMPL-X's canonical frame is y-up; GRAB's global_orient includes the y-up -> z-up turn (+90 deg
# about x, NOTES "GRAB sequence files"); an upright body is that turn followed by a heading yaw.
Y_UP_TO_Z_UP = Rotation.from_euler("x", np.pi / 2)

_WIDTHS = {"global_orient": 3, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45, "jaw_pose": 3,
           "leye_pose": 3, "reye_pose": 3, "transl": 3}


def upright_heading(global_orient: np.ndarray) -> np.ndarray:
    """The rotation (axis-angle) of an upright body facing like ``global_orient`` (yaw only)."""
    rel = Rotation.from_rotvec(np.asarray(global_orient, float)) * Y_UP_TO_Z_UP.inv()
    fwd = rel.apply([1.0, 0.0, 0.0])
    yaw = math.atan2(fwd[1], fwd[0])
    return (Rotation.from_euler("z", yaw) * Y_UP_TO_Z_UP).as_rotvec()


def _rest_lowest_z(model, transl: np.ndarray, global_orient: np.ndarray) -> float:
    """Lowest vertex z of the neutral body model in the rest pose at ``transl``/``global_orient``."""
    import torch

    kw = {k: torch.zeros(1, w) for k, w in _WIDTHS.items()}
    kw["transl"] = torch.as_tensor(np.asarray(transl, np.float32).reshape(1, 3))
    kw["global_orient"] = torch.as_tensor(np.asarray(global_orient, np.float32).reshape(1, 3))
    kw["betas"] = torch.zeros(1, int(model.num_betas))
    kw["expression"] = torch.zeros(1, int(getattr(model, "num_expression_coeffs", 10)))
    with torch.no_grad():
        v = model(**kw, return_verts=True).vertices
    return float(v[0, :, 2].min())


def tpose_start_state(clip, model, mapping, table_top_local, ground_z: float = 0.0) -> dict:
    """The evaluation's start of ``clip`` (any rate; frame 0 is used): {root_pose (7,), object_pose
    (7,) of the object mesh frame, table_pose (7,) of the table top centre, n_steps (policy steps =
    clip frames - 1)}; hinges are 0 and every velocity is 0."""
    go = upright_heading(clip.global_orient[0])
    transl = np.asarray(clip.transl[:1], float).copy()
    transl[0, 2] += ground_z - _rest_lowest_z(model, transl, go)
    q = mapping.smplx_to_qpos(go[None], np.zeros((1, 63)), np.zeros((1, 45)), transl, quat_order="xyzw")[0]
    obj = np.concatenate([np.asarray(clip.object_transl[0], float),
                          Rotation.from_rotvec(np.asarray(clip.object_global_orient[0], float)).as_quat()])
    R_t = Rotation.from_rotvec(np.asarray(clip.table_global_orient[0], float))
    table = np.concatenate([np.asarray(clip.table_transl[0], float) + R_t.apply(np.asarray(table_top_local, float)),
                            R_t.as_quat()])
    return {"root_pose": np.asarray(q[:7], np.float64), "object_pose": obj, "table_pose": table,
            "n_steps": int(np.asarray(clip.transl).shape[0]) - 1}
