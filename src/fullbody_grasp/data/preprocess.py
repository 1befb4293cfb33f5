"""The paper's preprocessing of one GRAB sequence (supp. "Preprocessing"), step by step.

``preprocess_sequence`` chains the pure functions of ``preprocess_align``, ``preprocess_refs``
and ``preprocess_refine``:

1. contacts: per-frame count of object vertices touched by the right hand; the first contact
   frame f0 (none: the sequence is *skipped*, see ``NoContact``); the reference frame = most
   contacts in ``[f0, f0 + reference_window_seconds]``, plus neighbouring references;
2. neutral body: same pose parameters, translation recomputed so the pelvis stays put;
3. feet on the ground: each frame lifted/lowered so the lowest neutral vertex is at z = 0;
4. object and table translated by (neutral - subject) thumb joint at the reference frame;
5. references refined on the neutral right hand against the shifted object;
6. per-frame joints, root and wrist world rotations, for targets every 1/15 s from f0.

Windows (clips) are cut by ``make_clips`` from the returned ``SequenceResult``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from scipy.spatial.transform import Rotation

from ..log import get_logger
from .preprocess_align import (PELVIS, POSE_KEYS, R_FINGERTIP_VERTS, R_HAND_JOINTS, R_WRIST, SmplxPoser,
                               fullpose_matrix, global_rotations, ground_offsets, hand_vertex_ids,
                               neutral_transl, thumb_offset)
from .preprocess_refine import (RefineWeights, keep_if_not_better, mesh_signed_distance, refine_hand_pose,
                                sample_surface, surface_metrics)
from .preprocess_refs import (eval_clip_start, first_contact_frame, frames_per, hand_contact_counts,
                              neighbour_references, object_frame, reference_frame, relative_rotation,
                              target_frames, window_starts)

log = get_logger("data.preprocess")


class NoContact(ValueError):
    """A sequence in which the right hand never touches the object (skipped, counted)."""


@dataclass
class SequenceResult:
    """One sequence on the neutral body, aligned, with its refined hand references (T frames, R refs)."""
    name: str
    subject: str
    object_name: str
    intent: str
    source_file: str
    fps: float
    params: dict                    # neutral SMPL-X params (T, d): transl + POSE_KEYS (hands 45-D absolute)
    joints: np.ndarray              # (T, 55, 3) world joint positions
    fingertips: np.ndarray          # (T, 5, 3) right thumb, index, middle, ring, pinky tip vertices
    root_rot: np.ndarray            # (T, 3, 3) pelvis world rotation
    wrist_rot: np.ndarray           # (T, 3, 3) right wrist world rotation
    ground_offset: np.ndarray       # (T,) z shift applied per frame (after the pelvis alignment)
    thumb_offset: np.ndarray        # (3,) object/table shift
    object_transl: np.ndarray       # (T, 3) shifted
    object_global_orient: np.ndarray
    table_transl: np.ndarray        # (T, 3) shifted
    table_global_orient: np.ndarray
    contact_counts: np.ndarray      # (T,)
    first_contact: int
    ref_best: int                   # the reference frame with most contacts
    ref_frames: np.ndarray          # (R,) sequence frames, sorted, includes ref_best
    ref: dict                       # per-reference arrays (see docs/data_format.md "preprocessed")
    refine_before: dict             # mean metrics over references, captured pose
    refine_after: dict              # ... refined pose
    feet_ground_error_m: float      # max |lowest vertex z| re-measured on the stored params
    extras: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return int(self.joints.shape[0])


def _subject_params(seq) -> dict:
    p = seq.smplx_params()
    p.pop("expression", None)
    return {k: np.asarray(v, np.float64) for k, v in p.items()}


def _rot(aa) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(aa, np.float64).reshape(-1, 3)).as_matrix()


def find_references(seq, pc) -> tuple[int, int, np.ndarray, np.ndarray]:
    """(first contact, best reference frame, reference frames, per-frame counts); NoContact if none."""
    counts = hand_contact_counts(seq.contact_object)
    f0 = first_contact_frame(counts)
    if f0 is None:
        raise NoContact(f"{seq.path or seq.name}: the right hand never touches the object "
                        f"(no contact.object label of a right-hand joint); skipped")
    fps = float(seq.framerate)
    best = reference_frame(counts, f0, frames_per(pc.reference_window_seconds, fps, "reference_window_seconds"),
                           pc.reference_frame_step)
    refs = neighbour_references(counts, best, pc.n_reference_neighbours, pc.reference_neighbour_stride)
    return f0, best, refs, counts


def refine_references(neutral: SmplxPoser, params: dict, refs: np.ndarray, seq, obj_R, obj_t,
                      hand_ids: np.ndarray, pc, seed: int):
    """Refine the right-hand pose at the reference frames; returns (refined poses (R, 45),
    target-contact masks (R, Vh), per-ref metrics before and after, final hand vertices and joints)."""
    import torch

    R = len(refs)
    sub = {k: np.asarray(v)[refs] for k, v in params.items()}
    fixed = neutral.torch_params(sub, R)
    pose0 = fixed.pop("right_hand_pose")
    hid = torch.as_tensor(hand_ids)

    def hand_fn(pose):
        v, _ = neutral.forward_torch({**fixed, "right_hand_pose": pose}, R)
        return v[:, hid]

    pts, nrm = sample_surface(seq.object_vertices, seq.object_faces, pc.refine_surface_points, seed)
    pts_w = np.einsum("rij,nj->rni", obj_R, pts) + obj_t[:, None]
    nrm_w = np.einsum("rij,nj->rni", obj_R, nrm)
    obj_world = [seq.object_vertices @ obj_R[r].T + obj_t[r] for r in range(R)]
    with torch.no_grad():
        v0 = hand_fn(pose0).numpy()
    labelled = np.asarray(seq.contact_body)[refs][:, hand_ids] > 0
    masks = np.zeros_like(labelled)
    for r in range(R):
        if labelled[r].any():
            masks[r] = labelled[r]
        else:   # no body labels on the hand at this frame: the geometric contacts instead
            _, d = mesh_signed_distance(v0[r], obj_world[r], seq.object_faces)
            masks[r] = d < pc.contact_threshold_m
    pose, _ = refine_hand_pose(hand_fn, pose0, pts_w, nrm_w, masks.astype(np.float32),
                               RefineWeights.from_config(pc))
    with torch.no_grad():
        v1 = hand_fn(pose).numpy()
    before = [surface_metrics(v0[r], obj_world[r], seq.object_faces, np.flatnonzero(masks[r]),
                              pc.contact_threshold_m) for r in range(R)]
    after = [surface_metrics(v1[r], obj_world[r], seq.object_faces, np.flatnonzero(masks[r]),
                             pc.contact_threshold_m) for r in range(R)]
    # never worse than the input: keep the captured pose where the refinement did not help
    pose, after, _ = keep_if_not_better(pose0.numpy(), pose.numpy(), before, after)
    with torch.no_grad():
        v_all, j_all = neutral.forward_torch({**fixed, "right_hand_pose": torch.as_tensor(pose)}, R)
    v1 = v_all[:, hid].numpy()
    return pose, masks, before, after, v1, v_all.numpy(), j_all.numpy(), obj_world


def contact_joints(hand_verts: np.ndarray, obj_world: np.ndarray, faces: np.ndarray, vert_joint: np.ndarray,
                   threshold: float) -> np.ndarray:
    """c_bar_h (16,): hand joint j is a target contact when one of its vertices lies within
    ``threshold`` of the object surface or inside it."""
    s, _ = mesh_signed_distance(hand_verts, obj_world, faces)
    touch = s < threshold
    return np.array([bool(touch[vert_joint == j].any()) for j in R_HAND_JOINTS])


def _mean_metrics(ms: list) -> dict:
    keys = ms[0].keys() if ms else []
    return {k: float(np.nanmean([m[k] for m in ms])) if ms else float("nan") for k in keys}


def preprocess_sequence(seq, subject: SmplxPoser, neutral: SmplxPoser, pc, seed: int = 0) -> SequenceResult:
    """All preprocessing of one ``GrabSequence`` (see the module docstring). Raises ``NoContact``
    for a sequence without right-hand contact and ``ValueError`` for one without frames."""
    where = seq.path or seq.name
    if seq.n_frames <= 0:
        raise ValueError(f"{where}: zero frames; nothing to preprocess (remove the file or regenerate the dataset)")
    f0, best, refs, counts = find_references(seq, pc)
    sp = _subject_params(seq)
    # 2. neutral body, pelvis kept
    tn = neutral_transl(sp["transl"], subject.pelvis_rest(sp), neutral.pelvis_rest(sp))
    params = {**sp, "transl": tn}
    verts, joints = neutral.pose(params)
    # 3. feet on the ground, per frame
    dz = ground_offsets(verts)
    params["transl"] = tn + np.stack([np.zeros_like(dz), np.zeros_like(dz), dz], axis=1)
    joints = joints + np.array([0.0, 0.0, 1.0]) * dz[:, None, None]
    fingertips = verts[:, R_FINGERTIP_VERTS] + np.array([0.0, 0.0, 1.0]) * dz[:, None, None]
    del verts
    # 4. object and table follow the thumb joint at the reference frame
    _, j_sub = subject.pose(sp, frames=[best], need_vertices=False)
    off = thumb_offset(joints[best, pc.align_joint], j_sub[0, pc.align_joint])
    obj_t = np.asarray(seq.object_transl, np.float64) + off
    tab_t = np.asarray(seq.table_transl, np.float64) + off
    obj_R_all = _rot(seq.object_global_orient)
    # 5. refine the references
    hand_ids = hand_vertex_ids(neutral.lbs_weights)
    vert_joint = neutral.lbs_weights[hand_ids].argmax(axis=1)
    pose_r, masks, before, after, hv, _, jr, obj_world = refine_references(
        neutral, params, refs, seq, obj_R_all[refs], obj_t[refs], hand_ids, pc, seed)
    # 6. rotations and the reference's hand in the object frame
    rots = global_rotations(fullpose_matrix(params), neutral.parents)
    ref = _reference_arrays(params, refs, pose_r, masks, hv, jr, obj_world, seq, obj_R_all, obj_t,
                            hand_ids, vert_joint, neutral.parents, pc)
    # re-measure feet on the stored (float32) params at every target-step frame
    step = frames_per(pc.target_dt, float(seq.framerate), "target_dt")
    chk = np.arange(0, seq.n_frames, step)
    vchk, _ = neutral.pose({k: np.asarray(v, np.float32)[chk] for k, v in params.items()})
    feet_err = float(np.abs(vchk[..., 2].min(axis=1)).max())
    return SequenceResult(
        name=seq.name, subject=seq.subject, object_name=seq.object_name, intent=seq.intent,
        source_file=str(seq.path or ""), fps=float(seq.framerate), params=params, joints=joints[:, :55],
        fingertips=fingertips, root_rot=rots[:, PELVIS], wrist_rot=rots[:, R_WRIST], ground_offset=dz,
        thumb_offset=off, object_transl=obj_t, object_global_orient=np.asarray(seq.object_global_orient, np.float64),
        table_transl=tab_t, table_global_orient=np.asarray(seq.table_global_orient, np.float64),
        contact_counts=counts, first_contact=f0, ref_best=best, ref_frames=refs, ref=ref,
        refine_before=_mean_metrics(before), refine_after=_mean_metrics(after), feet_ground_error_m=feet_err,
        extras={"hand_vertex_ids": hand_ids})


def _reference_arrays(params, refs, pose_r, masks, hv, jr, obj_world, seq, obj_R_all, obj_t, hand_ids,
                      vert_joint, parents, pc) -> dict:
    """The hand pose reference Psi = (theta_bar_h, t_bar_h, T_bar_o) per reference frame, plus the
    hand's target points and contacts in the object frame."""
    R = len(refs)
    fp = fullpose_matrix({k: np.asarray(v)[refs] for k, v in params.items() if k in POSE_KEYS})
    fp[:, 40:55] = pose_r.reshape(R, 15, 3)
    rots = global_rotations(fp, parents)
    oR, ot = obj_R_all[refs], obj_t[refs]
    pts = np.concatenate([jr[:, R_HAND_JOINTS], jr_tips(hv, hand_ids)], axis=1)   # (R, 21, 3)
    pts_obj = np.stack([object_frame(pts[r], oR[r], ot[r]) for r in range(R)])
    wrist_obj = np.stack([object_frame(jr[r, R_WRIST], oR[r], ot[r]) for r in range(R)])
    hand_rot_obj = np.stack([relative_rotation(oR[r], rots[r, R_HAND_JOINTS]) for r in range(R)])
    cj = np.stack([contact_joints(hv[r], obj_world[r], seq.object_faces, vert_joint, pc.contact_threshold_m)
                   for r in range(R)])
    return {"right_hand_pose": pose_r, "right_hand_pose_captured": np.asarray(params["right_hand_pose"])[refs],
            "wrist_pos_obj": wrist_obj, "wrist_rot_obj": hand_rot_obj[:, 0], "hand_rot_obj": hand_rot_obj,
            "hand_points_obj": pts_obj, "contact_joints": cj, "contact_vertices": masks,
            "object_transl": ot, "object_global_orient": np.asarray(seq.object_global_orient)[refs],
            "wrist_pos": jr[:, R_WRIST], "wrist_rot": rots[:, R_WRIST]}


def jr_tips(hand_verts: np.ndarray, hand_ids: np.ndarray) -> np.ndarray:
    """Fingertip vertices (R, 5, 3) picked out of the hand-vertex array (R, Vh, 3)."""
    pos = np.searchsorted(hand_ids, R_FINGERTIP_VERTS)
    if not np.array_equal(hand_ids[np.clip(pos, 0, len(hand_ids) - 1)], R_FINGERTIP_VERTS):
        raise ValueError("the model's right fingertip vertices (smplx ids 8079, 7669, 7794, 7905, 8022) are not "
                         "skinned to the right hand; the SMPL-X model file has an unexpected vertex order")
    return hand_verts[:, pos]


def targets(res: SequenceResult, start: int, end: int, pc) -> dict:
    """Root (pelvis) and right-wrist targets every ``target_dt`` from the first contact, inside
    the clip [start, end): frames relative to the clip start, times in seconds."""
    step = frames_per(pc.target_dt, res.fps, "target_dt")
    tf = target_frames(res.first_contact, end, step)
    return {"target_frames": tf - start, "target_times": (tf - start) / res.fps,
            "root_target_pos": res.joints[tf, PELVIS], "root_target_rot": res.root_rot[tf],
            "wrist_target_pos": res.joints[tf, R_WRIST], "wrist_target_rot": res.wrist_rot[tf]}


def clip_windows(res: SequenceResult, split: str, pc) -> list[tuple[int, int]]:
    """(start, end) frames of the clips of one sequence: every window for training, one for a test split."""
    fps = res.fps
    W = frames_per(min(pc.window_seconds, pc.max_clip_seconds), fps, "window_seconds")
    step = frames_per(pc.target_dt, fps, "target_dt")
    if split == "train":
        starts = window_starts(res.first_contact, res.ref_best, W,
                               frames_per(pc.window_stride_seconds, fps, "window_stride_seconds"), step)
    else:
        starts = [eval_clip_start(res.first_contact, res.ref_best,
                                  frames_per(pc.test_approach_seconds, fps, "test_approach_seconds"), W, step)]
    return [(s, min(s + W, res.n_frames)) for s in starts]
