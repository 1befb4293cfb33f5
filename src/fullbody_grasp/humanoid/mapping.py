"""SMPL-X parameters <-> simulator joint coordinates (the paper's one-to-one correspondence).

The humanoid's bodies sit at the neutral SMPL-X rest joints with SMPL-X's canonical axes, so
(betas = 0, the neutral body the paper simulates):

* root: the pelvis body's world position is ``transl + J_pelvis_rest`` (smplx adds the rest pelvis
  to ``transl``) and its world rotation is ``global_orient`` (GRAB's already includes the y-up to
  z-up turn); the free joint's qpos is that pose;
* every actuated joint: its three hinge angles (x, y, z, applied in that order) are the intrinsic
  XYZ Euler angles of the joint's local SMPL-X rotation (``body_pose`` / ``right_hand_pose``
  axis-angle, absolute: smplx's ``flat_hand_mean=True`` convention, as ``data.Clip`` stores it).

Joints without hinges (jaw, eyes, left-hand fingers, the welded left wrist) map to the identity
rotation on the way back. qpos layout: MuJoCo's (position, quaternion w x y z, hinges in
``summary['joint_names']`` order); ``quat_order='xyzw'`` gives Newton's ``joint_q`` order.
Both directions are exact up to float rounding, except at the Euler chart's gimbal lock (middle
angle +-pi/2) where the split between the outer angles is arbitrary but the rotation is kept.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .limits import EULER_ORDER
from ..files import read_json

NUM_JOINTS = 55
BODY_JOINTS = range(1, 22)      # body_pose covers joints 1..21
RIGHT_HAND_JOINTS = range(40, 55)
AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


@dataclass
class PoseMapping:
    joint_names: list             # hinge names, qpos order after the root's 7
    hinge_joint: np.ndarray       # (H,) SMPL-X joint of each hinge
    hinge_axis: np.ndarray        # (H,) 0 = x, 1 = y, 2 = z
    root_rest: np.ndarray         # (3,) neutral rest pelvis (SMPL-X canonical frame)

    @classmethod
    def from_summary(cls, summary) -> "PoseMapping":
        """From the build_humanoid ``summary.json`` (a dict, the file, or its folder)."""
        if not isinstance(summary, dict):
            p = Path(summary)
            p = p / "summary.json" if p.is_dir() else p
            if not p.is_file():
                raise FileNotFoundError(f"{p}: humanoid summary not found; run the build_humanoid stage")
            summary = read_json(p)
        of_body = summary["smplx_joint_of_body"]
        names = list(summary["joint_names"])
        hj, ha = [], []
        for h in names:
            body, ax = h.rsplit("_", 1)
            if body not in of_body or ax not in AXIS_INDEX:
                raise ValueError(f"humanoid summary: hinge '{h}' is not '<body>_<x|y|z>' of a listed body")
            hj.append(of_body[body])
            ha.append(AXIS_INDEX[ax])
        for j in set(hj):
            if sorted(a for h, a in zip(hj, ha) if h == j) != [0, 1, 2]:
                raise ValueError(f"humanoid summary: SMPL-X joint {j} does not have exactly hinges x, y, z")
        return cls(names, np.asarray(hj), np.asarray(ha), np.asarray(summary["root_rest_pos_smplx"], float))

    @property
    def n_hinges(self) -> int:
        return len(self.joint_names)

    # ---------------------------------------------------------------- full pose <-> hinges
    def fullpose_to_hinges(self, fullpose: np.ndarray) -> np.ndarray:
        """(T, 55, 3) local axis-angles -> (T, H) hinge angles."""
        fp = np.asarray(fullpose, np.float64)
        T = fp.shape[0]
        joints = np.unique(self.hinge_joint)
        eul = Rotation.from_rotvec(fp[:, joints].reshape(-1, 3)).as_euler(EULER_ORDER).reshape(T, len(joints), 3)
        col = {j: k for k, j in enumerate(joints)}
        return eul[:, [col[j] for j in self.hinge_joint], self.hinge_axis]

    def hinges_to_fullpose(self, q: np.ndarray) -> np.ndarray:
        """(T, H) hinge angles -> (T, 55, 3) local axis-angles (identity where there is no hinge)."""
        q = np.asarray(q, np.float64)
        T = q.shape[0]
        eul = np.zeros((T, NUM_JOINTS, 3))
        present = np.zeros(NUM_JOINTS, bool)
        eul[:, self.hinge_joint, self.hinge_axis] = q
        present[self.hinge_joint] = True
        out = np.zeros((T, NUM_JOINTS, 3))
        js = np.flatnonzero(present)
        out[:, js] = Rotation.from_euler(EULER_ORDER, eul[:, js].reshape(-1, 3)).as_rotvec().reshape(T, len(js), 3)
        return out

    # ---------------------------------------------------------------- SMPL-X <-> qpos
    def smplx_to_qpos(self, global_orient, body_pose, right_hand_pose, transl, quat_order: str = "wxyz") -> np.ndarray:
        """(T, 7 + H) simulator coordinates of SMPL-X parameters (axis-angle; hands absolute)."""
        go = np.asarray(global_orient, np.float64).reshape(-1, 3)
        T = go.shape[0]
        fp = np.zeros((T, NUM_JOINTS, 3))
        fp[:, 0] = go
        fp[:, 1:22] = np.asarray(body_pose, np.float64).reshape(T, 21, 3)
        fp[:, 40:55] = np.asarray(right_hand_pose, np.float64).reshape(T, 15, 3)
        pos = np.asarray(transl, np.float64).reshape(T, 3) + self.root_rest
        quat = Rotation.from_rotvec(go).as_quat()                    # x y z w
        if quat_order == "wxyz":
            quat = quat[:, [3, 0, 1, 2]]
        elif quat_order != "xyzw":
            raise ValueError(f"quat_order '{quat_order}': use 'wxyz' (MuJoCo) or 'xyzw' (Newton)")
        return np.concatenate([pos, quat, self.fullpose_to_hinges(fp)], axis=1)

    def qpos_to_smplx(self, qpos: np.ndarray, quat_order: str = "wxyz") -> dict:
        """SMPL-X parameters (T-batched, float64) of simulator coordinates ``qpos`` (T, 7 + H)."""
        qpos = np.atleast_2d(np.asarray(qpos, np.float64))
        if qpos.shape[1] != 7 + self.n_hinges:
            raise ValueError(f"qpos has {qpos.shape[1]} columns, expected 7 + {self.n_hinges} hinges")
        T = qpos.shape[0]
        quat = qpos[:, 3:7] if quat_order == "xyzw" else qpos[:, [4, 5, 6, 3]]
        fp = self.hinges_to_fullpose(qpos[:, 7:])
        zeros3 = np.zeros((T, 3))
        return {"transl": qpos[:, :3] - self.root_rest,
                "global_orient": Rotation.from_quat(quat).as_rotvec(),
                "body_pose": fp[:, 1:22].reshape(T, 63),
                "right_hand_pose": fp[:, 40:55].reshape(T, 45),
                "left_hand_pose": fp[:, 25:40].reshape(T, 45),
                "jaw_pose": zeros3, "leye_pose": zeros3.copy(), "reye_pose": zeros3.copy()}
