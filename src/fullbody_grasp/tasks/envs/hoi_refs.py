"""Per-clip references of the hand-object task (the builder's first job): the humanoid's reference
motion, the trajectory targets (world), the hand pose references (object frame), the table pose,
and which object each clip belongs to. Built once from the preprocessed clips through the
humanoid's SMPL-X mapping and the MJCF forward kinematics; read by ``hoi_commands.HOICommands``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import torch

from ..rotations import quat_conj, quat_mul, quat_rotate_inverse
from .kinematics import points_in_frames
from .motion_lib import MotionLib
from .motion_lib import hinge_columns, sim_segments
from ...bodymodel.skeleton import JOINT_NAMES
from ...data.preprocess_align import R_HAND_JOINTS


@dataclass
class HOIReferences:
    """Per-clip references on the device, simulator coordinates, policy rate. C clips, K targets
    (padded with the last), R hand pose references (padded with the first), J hand joints."""
    names: list
    motion: MotionLib            # segment c = clip c (the humanoid's reference motion)
    first_contact: torch.Tensor  # (C,) clip-local policy frame of the first hand-object contact
    root_target: torch.Tensor    # (C, K, 3) world
    wrist_target: torch.Tensor   # (C, K, 3) world
    n_targets: torch.Tensor      # (C,)
    ref_x: torch.Tensor          # (C, R, J, 3) hand joint positions, object frame
    ref_q: torch.Tensor          # (C, R, J, 4) hand joint rotations (x, y, z, w), object frame
    ref_c: torch.Tensor          # (C, R, J) target contacts (0/1)
    ref_object_pose: torch.Tensor  # (C, R, 7) world object pose of each reference
    n_refs: torch.Tensor         # (C,)
    table_pose: torch.Tensor     # (C, 7) table top centre, world
    clip_object: Optional[torch.Tensor] = None   # (C,) index into ``object_names`` (None: all 0)
    object_names: list = field(default_factory=lambda: ["object"])
    # the evaluation's start of each clip (``tasks.start_state.tpose_start_state``): the T-pose root
    # pose and the clip's first object pose; None = no T-pose resets (hoi.tpose_start_share must be 0)
    start_root_pose: Optional[torch.Tensor] = None    # (C, 7) free-joint pose, hinges 0
    start_object_pose: Optional[torch.Tensor] = None  # (C, 7) object at clip frame 0
    # policy frame (clip-local) each trajectory target is due at; None = from the first contact every
    # 2 frames (1/15 s at 30 Hz, supp. Preprocessing)
    target_frames: Optional[torch.Tensor] = None      # (C, K)
    # fingertip points of each hand pose reference, object frame (``kinematics.fingertip_offsets`` on
    # the tip bodies); they join the J joints in r_x's x_all (supp. Position Reward). None = no tips
    ref_tips: Optional[torch.Tensor] = None           # (C, R, T, 3)

    def __post_init__(self):
        dev = self.n_refs.device
        if self.clip_object is None:
            self.clip_object = torch.zeros(len(self.names), dtype=torch.long, device=dev)
        if self.target_frames is None:
            K = self.root_target.shape[1]
            self.target_frames = self.first_contact.view(-1, 1) + 2 * torch.arange(K, device=dev).view(1, -1)

    @property
    def has_tpose_start(self) -> bool:
        return self.start_root_pose is not None and self.start_object_pose is not None

    @property
    def num_clips(self) -> int:
        return len(self.names)

    def check(self, J: int) -> None:
        C = self.num_clips
        if len(self.motion.names) != C:
            raise ValueError(f"HOIReferences: {len(self.motion.names)} motion segments for {C} clips "
                             "(every clip needs >= 3 policy frames)")
        if self.ref_x.shape[2] != J:
            raise ValueError(f"HOIReferences: references have {self.ref_x.shape[2]} hand joints, the scene {J}")
        if self.clip_object.numel() != C or int(self.clip_object.max()) >= len(self.object_names):
            raise ValueError(f"HOIReferences: clip_object must name one of {self.object_names} for each of {C} clips")
        for key in ("start_root_pose", "start_object_pose"):
            v = getattr(self, key)
            if v is not None and tuple(v.shape) != (C, 7):
                raise ValueError(f"HOIReferences.{key}: shape {tuple(v.shape)}, expected ({C}, 7)")
        if bool((self.n_targets < 1).any()) or bool((self.n_refs < 1).any()):
            raise ValueError("HOIReferences: every clip needs >= 1 trajectory target and >= 1 hand pose reference")


def _pad(arrs: list, n: int) -> np.ndarray:
    return np.stack([np.concatenate([a, np.repeat(a[-1:], n - len(a), 0)]) if len(a) < n else a for a in arrs])


def references_from_clips(clips, mapping, fk, dof_names: list, hand_joint_names: list, table_top_local,
                          policy_hz: float, device, seed: int = 0, object_names: Optional[list] = None,
                          start_state: Optional[Callable] = None, tip_bodies: Optional[list] = None,
                          tip_offsets: Optional[torch.Tensor] = None) -> HOIReferences:
    """Preprocessed ``data.Clip`` s (capture rate) -> ``HOIReferences`` through the humanoid's
    SMPL-X mapping (``humanoid.mapping.PoseMapping``) and the MJCF forward kinematics (``fk``):
    hand references are the simulator's hand-body poses of the reference frame's full-body pose
    with the refined hand pose, expressed in that reference's object frame. ``object_names``: the
    scene's objects in world-block order (default: the clips' objects, sorted); every clip's object
    must be one of them. ``start_state(clip) -> dict`` (``tasks.start_state.tpose_start_state`` bound
    to the body model and mapping) gives each clip's evaluation start (``start_*``); None = none.
    ``tip_bodies``/``tip_offsets`` (T, 3): the fingertip points (``ref_tips``) on those bodies."""
    from scipy.spatial.transform import Rotation

    dev = torch.device(device)
    hinges = fk.hinge_names(dof_names)
    cols = hinge_columns(mapping, hinges)
    rows = [fk.body_names.index(n) for n in hand_joint_names]
    smplx_hand = [JOINT_NAMES[j] for j in R_HAND_JOINTS]
    missing = [n for n in hand_joint_names if n not in smplx_hand]
    if missing:
        raise ValueError(f"hand bodies {missing} have no SMPL-X joint of that name: rebuild the humanoid")
    c_cols = [smplx_hand.index(n) for n in hand_joint_names]
    top = np.asarray(table_top_local, np.float64)
    objs = list(object_names) if object_names else sorted({c.object_name for c in clips})
    segs, fc, rt, wt, nt, rx, rq, rc, ro, nr, tab, names, co = [], [], [], [], [], [], [], [], [], [], [], [], []
    s_root, s_obj, tfs, tips = [], [], [], []
    tip_rows = [fk.body_names.index(n) for n in tip_bodies] if tip_bodies else []
    for c in clips:
        step = int(round(c.fps / policy_hz))
        if step < 1 or abs(c.fps / policy_hz - step) > 1e-6:
            raise ValueError(f"clip {c.name}: {c.fps} Hz is not a multiple of policy_hz={policy_hz}")
        p = c.at_policy_rate(step)
        if p.n_frames < 3 or len(p.target_frames) < 1 or len(p.ref_frames) < 1:
            continue
        segs.append({"name": c.name, "transl": p.transl, "global_orient": p.global_orient, "body_pose": p.body_pose,
                     "right_hand_pose": p.right_hand_pose})
        fc.append(int(p.first_contact))
        rt.append(np.asarray(c.root_target_pos, np.float32))
        wt.append(np.asarray(c.wrist_target_pos, np.float32))
        nt.append(len(c.target_frames))
        tfs.append(np.asarray(p.target_frames, np.int64))
        if start_state is not None:
            st = start_state(p)
            s_root.append(np.asarray(st["root_pose"], np.float32))
            s_obj.append(np.asarray(st["object_pose"], np.float32))
        f = np.asarray(c.ref_frames, np.int64)
        q = mapping.smplx_to_qpos(c.global_orient[f], c.body_pose[f], c.ref_right_hand_pose, c.transl[f],
                                  quat_order="xyzw")
        t = lambda a: torch.as_tensor(np.asarray(a, np.float32))  # noqa: E731
        P_all, Q_all = fk.fk(t(q[:, :3]), t(q[:, 3:7]), t(q[:, cols]))
        P, Q = P_all[:, rows], Q_all[:, rows]
        o_t = t(c.ref_object_transl)
        o_q = t(Rotation.from_rotvec(np.asarray(c.ref_object_global_orient, np.float64)).as_quat())
        oq = o_q[:, None].expand(-1, len(rows), 4)
        if tip_rows:
            tw = points_in_frames(P_all[:, tip_rows], Q_all[:, tip_rows], torch.as_tensor(tip_offsets).float())
            tips.append(quat_rotate_inverse(o_q[:, None].expand(-1, len(tip_rows), 4), tw - o_t[:, None]).numpy())
        rx.append(quat_rotate_inverse(oq, P - o_t[:, None]).numpy())
        rq.append(quat_mul(quat_conj(oq), Q).numpy())
        rc.append(np.asarray(c.ref_contact_joints, np.float32)[:, c_cols])
        ro.append(torch.cat([o_t, o_q], -1).numpy())
        nr.append(len(f))
        tq = Rotation.from_rotvec(np.asarray(c.table_global_orient[0], np.float64))
        tab.append(np.concatenate([c.table_transl[0] + tq.apply(top), tq.as_quat()]).astype(np.float32))
        names.append(c.name)
        if c.object_name not in objs:
            raise ValueError(f"clip {c.name}: object '{c.object_name}' is not in the scene's objects {objs}")
        co.append(objs.index(c.object_name))
    if not names:
        raise ValueError("no usable HOI clip (each needs >= 3 policy frames, a target and a hand reference)")
    sims = sim_segments(segs, mapping, hinges)
    motion = MotionLib(sims, fk, 1.0 / policy_hz, dev, seed, min_frames=3)
    K, R = max(nt), max(nr)
    f32 = lambda a: torch.as_tensor(np.asarray(a, np.float32), device=dev)  # noqa: E731
    i64 = lambda a: torch.as_tensor(np.asarray(a, np.int64), device=dev)  # noqa: E731
    return HOIReferences(names, motion, i64(fc), f32(_pad(rt, K)), f32(_pad(wt, K)), i64(nt), f32(_pad(rx, R)),
                         f32(_pad(rq, R)), f32(_pad(rc, R)), f32(_pad(ro, R)), i64(nr), f32(np.stack(tab)), i64(co), objs,
                         start_root_pose=f32(np.stack(s_root)) if s_root else None,
                         start_object_pose=f32(np.stack(s_obj)) if s_obj else None,
                         target_frames=i64(_pad(tfs, K)), ref_tips=f32(_pad(tips, R)) if tips else None)
