"""Grasp success of a kinematic pose (ground truth, GOAL, IMoS) in the simulator (supp. "Metric
details"): "we directly initialize the sequences in the predicted grasping pose without a table
and consider a grasp successful if the object does not drop to the ground within 0.5 s"; "the
PD-controller only maintains the input pose" (SPEC decision 10).

Protocol (``hold_success``): every world of a ``sim.Scene`` is reset to one pose (humanoid joint
angles, root and object pose, velocities zero; the table moved out of reach,
``cfg.eval.hold_table_xy_m``); the root is free (the humanoid stands on its own PD and may fall);
each policy step the PD targets are the initial joint angles, fingers included (the action that
makes theta_hat = target under the scene's residual PD law). After each policy step the object
is *held* when the simulator's contact sensor reports a hand-object contact force and no
object-floor or object-table contact force (``metrics.held_from_contacts``); success = held at
every step of the ``cfg.eval.success_hold_seconds`` (0.5 s) replay (``metrics.grasp_success``).

``cfg.eval.hold_close_offset_rad`` > 0 closes the finger targets that far beyond the pose
(``close_hand``): *not* the paper's protocol; 0 (the default) is. A row measured with it must say
so (``protocol_text``). Contact capacity: the hold scenes use ``cfg.eval.nconmax`` contacts per
world (``eval_sim_cfg``; a fallen humanoid needs far more than one standing), and every world's
buffer overflow is counted and returned (``HoldResult.overflow``), never dropped silently.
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


def eval_sim_cfg(cfg):
    """``cfg`` with the evaluation scenes' contact capacity: ``sim.nconmax`` = ``eval.nconmax`` when
    that is larger (``sim.Scene`` sizes ``njmax`` from it), so a humanoid lying on the floor does not
    overflow the contact buffer (MuJoCo Warp pools ``nconmax x worlds`` contacts across worlds)."""
    import dataclasses

    n = int(getattr(cfg.eval, "nconmax", 0) or 0)
    if n <= int(cfg.sim.nconmax):
        return cfg
    return dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, nconmax=n))


def protocol_text(ev, frames: str) -> str:
    """The success protocol in words, every constant named (metrics.json ``success_protocol``)."""
    close = (f"finger targets closed {ev.hold_close_offset_rad:.2f} rad beyond the pose (NOT the paper's protocol)"
             if ev.hold_close_offset_rad else "PD targets = the input pose, fingers included (paper)")
    return (f"{frames} initialised in the simulator without a table, root free, velocities zero; {close}; "
            f"success = the contact sensor reports hand-object contact and no object-floor/object-table contact "
            f"at every policy step for {ev.success_hold_seconds:.1f} s")


class HoldResult(dict):
    """Per world: success (bool), held (steps,) bool, first_floor_step / first_release_step (step
    index of the first object-floor/table contact, of the first step without hand contact; -1 =
    never), overflow (bool: the world's contact/constraint buffers overflowed), peak_contacts
    (most contacts of that world in any step)."""


def _contacts_per_world(scene) -> np.ndarray | None:
    """Active contacts per world right now (MuJoCo Warp's pooled contact buffer), or None."""
    try:
        d = scene.solver.mjw_data
        n = int(d.nacon.numpy()[0])
        wid = d.contact.worldid.numpy()[:n]
    except AttributeError:
        return None
    return np.bincount(wid, minlength=scene.W)[: scene.W]


def hold_success(scene, joint_q: torch.Tensor, object_pose: torch.Tensor, ev, policy_hz: float,
                 root_pose: torch.Tensor | None = None, target_q: torch.Tensor | None = None) -> list:
    """Replay the poses (one per world) with PD for ``ev.success_hold_seconds``.

    joint_q (W,A) actuated joint angles, object_pose (W,7) and root_pose (W,7) as position +
    quaternion x,y,z,w (Newton's order); target_q (W,A) the PD targets held throughout (default:
    joint_q, the pose itself). Returns one ``HoldResult`` per world."""
    W = scene.W
    dev = scene.device
    far = torch.zeros(W, 7, device=dev)
    far[:, 0], far[:, 1] = float(ev.hold_table_xy_m[0]), float(ev.hold_table_xy_m[1])
    far[:, 2], far[:, 6] = float(scene.cfg.sim.table_height), 1.0
    q0 = torch.as_tensor(joint_q, dtype=torch.float32, device=dev)
    target = q0 if target_q is None else torch.as_tensor(target_q, dtype=torch.float32, device=dev)
    scene.reset(root_pose=root_pose, joint_q=q0, object_pose=object_pose, table_pose=far)
    scene.overflow_t.zero_()
    n = math.ceil(ev.success_hold_seconds * policy_hz - 1e-9)
    hand, support, peak = [], [], np.zeros(W, np.int64)
    for _ in range(n):
        s = scene.state()
        scene.step(hold_actions(target, s["joint_q"], scene.limit_centre, scene.is_hand, scene.k_s))
        s = scene.state()
        hand.append((s["contact_hand_object"].norm(dim=-1) > 0).any(dim=1).cpu().numpy())
        support.append(((s["contact_object_floor"].norm(dim=-1) > 0) | (s["contact_object_table"].norm(dim=-1) > 0))
                       .cpu().numpy())
        c = _contacts_per_world(scene)
        if c is not None:
            peak = np.maximum(peak, c)
    hand, support = np.stack(hand), np.stack(support)
    held = M.held_from_contacts(hand, support)
    over = ((scene.overflow_t & ~scene._accuracy_bits) != 0).cpu().numpy()
    first = lambda a: int(np.flatnonzero(a)[0]) if a.any() else -1  # noqa: E731
    return [HoldResult(success=bool(M.grasp_success(held[:, w], policy_hz, ev.success_hold_seconds)),
                       held=held[:, w], first_floor_step=first(support[:, w]), first_release_step=first(~hand[:, w]),
                       overflow=bool(over[w]), peak_contacts=int(peak[w])) for w in range(W)]


def kinematic_hold(cfg, humanoid_dir, objects_dir, items: list, device: str = "cpu",
                   close_offset_rad: float | None = None) -> list:
    """PD-hold of kinematic frames. ``items``: [(object_name, params, object_transl (3,),
    object_rotvec (3,))] with ``params`` one SMPL-X frame (transl, global_orient, body_pose,
    right_hand_pose). One ``sim.Scene`` per object (its worlds = that object's items, contact
    capacity ``eval_sim_cfg``); the pose goes through the humanoid's SMPL-X <-> joint mapping
    (``humanoid.mapping.PoseMapping``). The world starts in the pose, the root is free, the PD
    targets are the pose (fingers closed ``close_offset_rad`` further when given, default
    ``cfg.eval.hold_close_offset_rad``: 0 = the paper's protocol). Returns one ``HoldResult``
    per item, in order."""
    from pathlib import Path

    from scipy.spatial.transform import Rotation

    off = cfg.eval.hold_close_offset_rad if close_offset_rad is None else float(close_offset_rad)
    scfg = eval_sim_cfg(cfg)
    mapping = PoseMapping.from_summary(Path(humanoid_dir))
    out: list = [None] * len(items)
    by_obj: dict = {}
    for i, it in enumerate(items):
        by_obj.setdefault(it[0], []).append(i)
    for obj, idx in sorted(by_obj.items()):
        obj_dir = Path(objects_dir) / obj
        scene = Scene(scfg, Path(humanoid_dir), obj_dir, len(idx), device)
        order = _dof_order(scene.dof_names, mapping.joint_names)

        def qpos(i, hand):
            p = items[i][1]
            return mapping.smplx_to_qpos(p["global_orient"], p["body_pose"], hand, p["transl"], quat_order="xyzw")

        q = np.concatenate([qpos(i, items[i][1]["right_hand_pose"]) for i in idx])
        q_t = q if not off else np.concatenate([qpos(i, close_hand(items[i][1]["right_hand_pose"], off)) for i in idx])
        obj_pose = np.concatenate([np.concatenate([np.asarray(items[i][2], float).reshape(1, 3),
                                                   Rotation.from_rotvec(np.asarray(items[i][3], float).reshape(1, 3)).as_quat()],
                                                  axis=1) for i in idx])
        t = lambda a: torch.as_tensor(a, dtype=torch.float32, device=scene.device)  # noqa: E731
        res = hold_success(scene, t(q[:, 7:][:, order]), t(obj_pose), cfg.eval, cfg.sim.policy_hz,
                           root_pose=t(q[:, :7]), target_q=t(q_t[:, 7:][:, order]))
        scene.check_overflow()
        for i, r in zip(idx, res):
            out[i] = r
    return out


def kinematic_success(cfg, humanoid_dir, objects_dir, items: list, device: str = "cpu",
                      close_offset_rad: float | None = None) -> list:
    """Success (bool) per item of ``kinematic_hold``."""
    return [r["success"] for r in kinematic_hold(cfg, humanoid_dir, objects_dir, items, device, close_offset_rad)]


def hold_summary(results: list) -> dict:
    """Counts over ``HoldResult``s for metrics.json: how the holds ended, overflow, contact peak."""
    res = [r for r in results if r is not None]
    return {"n_holds": len(res), "n_success": sum(r["success"] for r in res),
            "n_touched_floor_or_table": sum(r["first_floor_step"] >= 0 for r in res),
            "n_lost_hand_contact": sum(r["first_release_step"] >= 0 for r in res),
            "contact_overflow_worlds": sum(r["overflow"] for r in res),
            "peak_contacts_per_world": max((r["peak_contacts"] for r in res), default=0)}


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
