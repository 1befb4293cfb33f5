"""Grasp success of a kinematic pose (ground truth, GOAL, IMoS) in the simulator (supp. "Metric
details"): "we directly initialize the sequences in the predicted grasping pose without a table
and consider a grasp successful if the object does not drop to the ground within 0.5 s"; the
humanoid "maintains the grasp via PD-control" (Sec. 5.2).

Protocol: every world of a ``sim.Scene`` is reset to one pose (humanoid joint angles, root and
object pose; the table moved out of reach, ``cfg.eval.hold_table_xy_m``); each policy step the
PD targets are the initial joint angles, the fingers' closed a little further
(``cfg.eval.hold_close_offset_rad``, ``close_hand``: a pose in contact has no PD force without
it) (the action that makes theta_hat = target under the scene's residual PD law); after each step the object is *held* when it touches the hand and its
lowest point is above the floor (``metrics.held_mask``); success = held for 0.5 s
(``metrics.grasp_success``), i.e. at every step of the replay.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from . import metrics as M
from ..humanoid.mapping import PoseMapping
from ..sim import Scene


def hold_actions(target_q: torch.Tensor, theta: torch.Tensor, limit_centre: torch.Tensor,
                 is_hand: torch.Tensor, k_s: torch.Tensor) -> torch.Tensor:
    """Residual action a with theta_ref + k_s a = target_q, where theta_ref is the current angle
    for hand DoF and the limit centre for body DoF (``sim.pd.theta_ref``)."""
    ref = torch.where(is_hand, theta, limit_centre.expand_as(theta))
    return (target_q - ref) / k_s


def _rotate_xyzw(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vertices v (N,3) by quaternions q (W,4) in x,y,z,w order -> (W,N,3)."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(q).as_matrix()            # scipy uses x, y, z, w
    return np.einsum("wij,nj->wni", R, v)


def object_lowest_z(object_vertices: np.ndarray, pos: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """Lowest vertex height (W,) of the object mesh (body frame) at the given poses."""
    return (_rotate_xyzw(np.asarray(quat_xyzw, float), np.asarray(object_vertices, float))[..., 2]
            + np.asarray(pos, float)[:, None, 2]).min(axis=1)


def close_hand(right_hand_pose: np.ndarray, offset_rad: float, min_rad: float = 0.05) -> np.ndarray:
    """The grip's PD target (hold protocol, docs/decisions.md "Ground-truth hold"): every finger
    joint of an absolute (flat-hand-mean) right-hand pose (..., 45) turned ``offset_rad`` further
    about its own rotation axis, i.e. a little further closed than the pose; joints nearly straight
    (< ``min_rad``: no closing direction) keep their angle."""
    r = np.asarray(right_hand_pose, np.float64).reshape(-1, 15, 3)
    ang = np.linalg.norm(r, axis=-1, keepdims=True)
    grow = np.where(ang > min_rad, (ang + offset_rad) / np.maximum(ang, 1e-12), 1.0)
    return (r * grow).reshape(np.shape(right_hand_pose))


def hold_success(scene, joint_q: torch.Tensor, object_pose: torch.Tensor, object_vertices: np.ndarray, ev,
                 policy_hz: float, root_pose: torch.Tensor | None = None,
                 target_q: torch.Tensor | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Replay the poses (one per world) with PD for ``ev.success_hold_seconds``.

    joint_q (W,A) actuated joint angles, object_pose (W,7) and root_pose (W,7) as position +
    quaternion x,y,z,w (Newton's order), object_vertices (N,3) in the object body's frame;
    target_q (W,A) the PD targets held throughout (default: joint_q, the pose itself).
    Returns (success (W,) bool, held (steps, W) bool)."""
    W = scene.W
    dev = scene.device
    far = torch.zeros(W, 7, device=dev)
    far[:, 0], far[:, 1] = float(ev.hold_table_xy_m[0]), float(ev.hold_table_xy_m[1])
    far[:, 2], far[:, 6] = float(scene.cfg.sim.table_height), 1.0
    q0 = torch.as_tensor(joint_q, dtype=torch.float32, device=dev)
    target = q0 if target_q is None else torch.as_tensor(target_q, dtype=torch.float32, device=dev)
    scene.reset(root_pose=root_pose, joint_q=q0, object_pose=object_pose, table_pose=far)
    n = math.ceil(ev.success_hold_seconds * policy_hz - 1e-9)
    held = []
    for _ in range(n):
        s = scene.state()
        scene.step(hold_actions(target, s["joint_q"], scene.limit_centre, scene.is_hand, scene.k_s))
        s = scene.state()
        low = object_lowest_z(object_vertices, s["object_pos"].cpu().numpy(), s["object_quat"].cpu().numpy())
        contact = (s["contact_hand_object"].norm(dim=-1) > 0).any(dim=1).cpu().numpy()
        held.append(M.held_mask(low, np.full(W, ev.ground_z_m), ev.success_support_tol_m, contact))
    held = np.stack(held)
    return np.array([M.grasp_success(held[:, w], policy_hz, ev.success_hold_seconds) for w in range(W)]), held


def kinematic_success(cfg, humanoid_dir, objects_dir, items: list, device: str = "cpu") -> list:
    """PD-hold success of kinematic frames. ``items``: [(object_name, params, object_transl (3,),
    object_rotvec (3,))] with ``params`` one SMPL-X frame (transl, global_orient, body_pose,
    right_hand_pose). One ``sim.Scene`` per object (its worlds = that object's items); the pose
    goes through the humanoid's SMPL-X <-> joint mapping (``humanoid.mapping.PoseMapping``).
    The one hold protocol of every kinematic row (ground truth, GOAL, IMoS; docs/decisions.md
    "Ground-truth hold"): the world starts in the pose, the root is free (the humanoid stands on
    its PD), the body's PD targets are the pose, the fingers' are the pose closed by
    ``cfg.eval.hold_close_offset_rad`` (``close_hand``). Returns success per item, in order."""
    from pathlib import Path

    from scipy.spatial.transform import Rotation

    mapping = PoseMapping.from_summary(Path(humanoid_dir))
    out: list = [None] * len(items)
    by_obj: dict = {}
    for i, it in enumerate(items):
        by_obj.setdefault(it[0], []).append(i)
    for obj, idx in sorted(by_obj.items()):
        obj_dir = Path(objects_dir) / obj
        verts = _visual_vertices(obj_dir)
        scene = Scene(cfg, Path(humanoid_dir), obj_dir, len(idx), device)
        order = _dof_order(scene.dof_names, mapping.joint_names)
        def qpos(i, hand):
            p = items[i][1]
            return mapping.smplx_to_qpos(p["global_orient"], p["body_pose"], hand, p["transl"], quat_order="xyzw")

        q = np.concatenate([qpos(i, items[i][1]["right_hand_pose"]) for i in idx])
        q_close = np.concatenate([qpos(i, close_hand(items[i][1]["right_hand_pose"], cfg.eval.hold_close_offset_rad))
                                  for i in idx])
        obj_pose = np.concatenate([np.concatenate([np.asarray(items[i][2], float).reshape(1, 3),
                                                   Rotation.from_rotvec(np.asarray(items[i][3], float).reshape(1, 3)).as_quat()],
                                                  axis=1) for i in idx])
        t = lambda a: torch.as_tensor(a, dtype=torch.float32, device=scene.device)  # noqa: E731
        succ, _ = hold_success(scene, t(q[:, 7:][:, order]), t(obj_pose), verts, cfg.eval, cfg.sim.policy_hz,
                               root_pose=t(q[:, :7]), target_q=t(q_close[:, 7:][:, order]))
        for i, s in zip(idx, succ):
            out[i] = bool(s)
    return out


def _visual_vertices(obj_dir) -> np.ndarray:
    import trimesh

    p = obj_dir / "visual.ply"
    if not p.is_file():
        raise FileNotFoundError(f"{p}: object not prepared; run the prepare_objects stage")
    return np.asarray(trimesh.load(p, process=False, force="mesh").vertices, dtype=np.float64)


def _dof_order(scene_names: list, mapping_names: list) -> np.ndarray:
    """Index into the mapping's hinges for each of the scene's actuated DoF (by name). The scene
    names a DoF either by its hinge (``left_hip_x``) or, where Newton's MJCF import merged a
    body's three hinges into one joint, ``<hinge>_<hinge>_<hinge>:<k>`` (the k-th of them)."""
    pos = {n: i for i, n in enumerate(mapping_names)}
    groups: dict = {}
    for n in mapping_names:
        groups.setdefault(n.rsplit("_", 1)[0], []).append(n)
    for g in list(groups.values()):
        for k, n in enumerate(g):
            pos.setdefault(f"{'_'.join(g)}:{k}", pos[n])
    missing = [n for n in scene_names if n not in pos]
    if missing:
        raise ValueError(f"scene DoF {missing[:5]} not in the humanoid summary's joint_names: rebuild the humanoid")
    return np.array([pos[n] for n in scene_names])
