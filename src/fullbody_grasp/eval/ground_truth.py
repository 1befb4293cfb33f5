"""The ground-truth rows of Tab. 1: the test clips themselves, scored like every other method.

Metrics (GD, FS, IV, ID, CR) are computed on the test clip *as recorded* (``recorded_clip``): the
neutral-body conversion of the capture (pose kept, pelvis kept, object moved by the thumb offset)
*before* preprocessing's per-frame ground alignment, which moves every frame's lowest vertex to
z = 0 and so makes GD 0 by construction (the aligned clips stay the training references; SPEC
decision 10). The clip is subsampled to the policy rate (30 Hz, the rate of our rollouts and of
GOAL/SAGA's evaluation) and scored on both phases. The phase boundary is the first frame of
geometric hand-object contact, as for every method (not GRAB's labels), so all rows split alike.
TTR does not apply (the paper prints "-").

Success needs the simulator (``hold_items`` -> ``eval.hold.kinematic_hold``): approaching holds the
grasp frame the phase ends with (``cfg.eval.hold_grasp_frame``: 'boundary', the first contact),
manipulation the clip's last frame; each frame's body and object are the recorded ones, the two
moved up or down together so that the body's lowest vertex touches the floor (a rigid shift: the
hand-object relation stays as recorded). ``replay_clip`` is the diagnostic "ground truth,
replayed" row: the whole clip followed in the simulator.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Optional

import numpy as np

from .hand import HandMesh
from .hold import _dof_order, eval_sim_cfg, hold_actions
from .score import EvalSequence
from .sequence import eval_sequence
from ..humanoid.mapping import PoseMapping
from ..sim import Scene

POSE_KEYS = ("transl", "global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose",
             "left_hand_pose", "right_hand_pose")
OBJECT_MESH_DIR = "tools/object_meshes/contact_meshes"   # GRAB layout inside results/<p>/dataset


def load_object_mesh(dataset_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """The object's full-resolution mesh (GRAB object frame) from the dataset folder."""
    import trimesh

    p = Path(dataset_dir) / OBJECT_MESH_DIR / f"{name}.ply"
    if not p.is_file():
        raise FileNotFoundError(f"{p}: object mesh '{name}' not found; run prepare_dataset "
                                f"(or check data.grab_root points at GRAB with tools/object_meshes)")
    m = trimesh.load(p, process=False, force="mesh")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def policy_step(clip_fps: float, policy_hz: float) -> int:
    """Frames of the clip per policy step (120 Hz capture / 30 Hz = 4); must divide exactly."""
    step = clip_fps / policy_hz
    if abs(step - round(step)) > 1e-9 or round(step) < 1:
        raise ValueError(f"clip rate {clip_fps} Hz is not a multiple of the policy rate {policy_hz} Hz")
    return int(round(step))


def at_policy_rate(clip, policy_hz: float):
    """The clip subsampled to the policy rate (unchanged when already there)."""
    return clip.at_policy_rate(policy_step(clip.fps, policy_hz)) if clip.fps != policy_hz else clip


def reference_frame_ground_offset(clip) -> float:
    """The ground-alignment shift (m) at the clip's best reference frame: preprocessing moved the
    object and the table by the thumb offset measured on the *aligned* body there, so the recorded
    object is the stored one minus this shift."""
    g = np.asarray(clip.ground_offset, np.float64)
    f = int(np.asarray(clip.ref_frames)[int(clip.ref_best)])
    if not 0 <= f < len(g):
        raise ValueError(f"clip {clip.name}: its best reference frame {f} lies outside the clip's {len(g)} frames; "
                         "rerun preprocess (test clips contain their reference frame)")
    return float(g[f])


def recorded_clip(clip):
    """The clip before the per-frame ground alignment (the data as recorded, on the neutral body):
    body (transl, joints, fingertips) moved down by each frame's ``ground_offset``, object and
    table by the offset at the reference frame (``reference_frame_ground_offset``); pose
    parameters unchanged. Deterministic, from the stored arrays. Targets and the ``ref_*``
    arrays keep the aligned frame (the ground-truth rows do not use them)."""
    g = np.asarray(clip.ground_offset, np.float64)
    dz_ref = reference_frame_ground_offset(clip)
    ez = np.array([0.0, 0.0, 1.0])
    return replace(clip, transl=np.asarray(clip.transl, np.float64) - g[:, None] * ez,
                   joints=np.asarray(clip.joints, np.float64) - g[:, None, None] * ez,
                   fingertips=np.asarray(clip.fingertips, np.float64) - g[:, None, None] * ez,
                   object_transl=np.asarray(clip.object_transl, np.float64) - dz_ref * ez,
                   table_transl=np.asarray(clip.table_transl, np.float64) - dz_ref * ez,
                   ground_offset=np.zeros_like(g))


def grasp_frame(clip, scored: dict, mode: str = "boundary"):
    """The frame whose pose is the grasp held for approaching success (``cfg.eval.hold_grasp_frame``):
    'boundary' -> the phase boundary, i.e. the grasp frame the approaching phase ends with (first
    hand-object contact; SPEC decision 10); 'reference' -> the clip's best hand reference
    (``clip.ref_frames[clip.ref_best]``, the most-contact frame after first contact). None when
    the clip has neither."""
    if mode not in ("reference", "boundary"):
        raise ValueError(f"eval.hold_grasp_frame = '{mode}': use 'boundary' or 'reference'")
    refs = getattr(clip, "ref_frames", None)
    if mode == "reference" and refs is not None and len(refs):
        return int(np.asarray(refs)[int(clip.ref_best)])
    return scored.get("boundary")


def hold_items(clip, scored: dict, mode: str = "boundary") -> list:
    """The frames whose pose is held in the simulator for the success metric, one per scored
    phase: approaching -> the grasp frame (``grasp_frame``), manipulation -> the clip's last
    frame. ``clip``: the aligned clip at the policy rate (``scored`` from its recorded version).
    Each frame is the recorded body and object shifted together so the body's lowest vertex is on
    the floor: body as aligned, object = recorded + that frame's ground offset. Returns
    [(phase, frame, (object_name, params, transl, rotvec))]."""
    out = []
    g = np.asarray(clip.ground_offset, np.float64)
    dz_ref = reference_frame_ground_offset(clip)
    for phase in ("approaching", "manipulation"):
        if not scored.get(phase):
            continue
        T = clip.transl.shape[0]
        gf = grasp_frame(clip, scored, mode) if phase == "approaching" else None
        f = min(int(gf), T - 1) if gf is not None else T - 1
        params = {k: np.asarray(getattr(clip, k))[f] for k in ("transl", "global_orient", "body_pose", "right_hand_pose")}
        obj_t = np.asarray(clip.object_transl, np.float64)[f] + np.array([0.0, 0.0, g[f] - dz_ref])
        out.append((phase, f, (clip.object_name, params, obj_t, np.asarray(clip.object_global_orient)[f])))
    return out


def ground_truth_sequence(clip, model, hand: HandMesh, object_vertices: np.ndarray, object_faces: np.ndarray,
                          policy_hz: float, success: Optional[dict] = None) -> EvalSequence:
    """An ``EvalSequence`` of one test clip at the policy rate (both phases, no TTR targets)."""
    c = at_policy_rate(clip, policy_hz)
    params = {k: np.asarray(getattr(c, k), dtype=np.float64) for k in POSE_KEYS}
    return eval_sequence(c.name, model, params, hand, c.object_name, object_vertices, object_faces,
                         c.object_transl, c.object_global_orient, c.fps, success=dict(success or {}))


def replay_clips(cfg, humanoid_dir, objects_dir, clips: list, table_top_local, device: str = "cpu") -> list:
    """The "ground truth, replayed" diagnostic: each (aligned, policy-rate) clip followed in the
    simulator from its first frame, the object and the table where the clip has them. Each policy
    step the root is put at the clip's pose of that frame with the clip's velocity (finite
    difference; a kinematic root), the PD targets are the clip's next joint angles (fingers
    included); the object is free. Per clip: {object_lift_m (sim) and clip_object_lift_m (the clip's;
    highest object origin above its start), object_wrist_error_m (mean over the frames from first
    contact on of |(object - wrist)_sim - (object - wrist)_clip|, world frame, m),
    final_object_wrist_error_m (last frame), n_frames, contact_overflow}."""
    import torch
    from scipy.spatial.transform import Rotation


    scfg = eval_sim_cfg(cfg)
    mapping = PoseMapping.from_summary(Path(humanoid_dir))
    out: list = [None] * len(clips)
    by_obj: dict = {}
    for i, c in enumerate(clips):
        by_obj.setdefault(c.object_name, []).append(i)
    fps = float(cfg.sim.policy_hz)
    for obj, idx in sorted(by_obj.items()):
        scene = Scene(scfg, Path(humanoid_dir), Path(objects_dir) / obj, len(idx), device)
        order = _dof_order(scene.dof_names, mapping.joint_names)
        wrist = scene.body_names.index(cfg.sim.hand_root_body)
        Tm = max(clips[i].n_frames for i in idx)
        qs = []
        for i in idx:
            c = clips[i]
            q = mapping.smplx_to_qpos(c.global_orient, c.body_pose, c.right_hand_pose, c.transl, quat_order="xyzw")
            q = np.concatenate([q, np.repeat(q[-1:], Tm - len(q), axis=0)])     # shorter clips hold their end
            qs.append(q)
        qs = np.stack(qs)                                                        # (W, Tm, 7 + hinges)
        root = qs[:, :, :7]
        joints = qs[:, :, 7:][:, :, order]
        lin = np.diff(root[:, :, :3], axis=1) * fps
        rot = Rotation.from_quat(root.reshape(-1, 4 + 3)[:, 3:7]).as_matrix().reshape(len(idx), Tm, 3, 3)
        ang = np.stack([Rotation.from_matrix(rot[w, 1:] @ np.swapaxes(rot[w, :-1], 1, 2)).as_rotvec() * fps
                        for w in range(len(idx))])
        vel = np.concatenate([lin, ang], axis=2)                                 # (W, Tm-1, 6) world frame
        t = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32, device=scene.device)  # noqa: E731
        obj0 = np.stack([np.concatenate([clips[i].object_transl[0], Rotation.from_rotvec(clips[i].object_global_orient[0]).as_quat()])
                         for i in idx])
        tab = []
        for i in idx:
            R_t = Rotation.from_rotvec(clips[i].table_global_orient[0])
            tab.append(np.concatenate([clips[i].table_transl[0] + R_t.apply(np.asarray(table_top_local, float)), R_t.as_quat()]))
        scene.reset(root_pose=t(root[:, 0]), joint_q=t(joints[:, 0]), object_pose=t(obj0), table_pose=t(np.stack(tab)))
        scene.overflow_t.zero_()
        r0 = scene.root_q
        o_sim, w_sim = [scene.state()["object_pos"].cpu().numpy().copy()], [scene.state()["body_pos"][:, wrist].cpu().numpy().copy()]
        with torch.no_grad():
            for k in range(1, Tm):
                scene.jq[:, r0:r0 + 7] = t(root[:, k - 1])
                scene.jqd[:, 0:6] = t(vel[:, k - 1])
                s = scene.state()
                scene.step(hold_actions(t(joints[:, k]), s["joint_q"], scene.limit_centre, scene.is_hand, scene.k_s))
                s = scene.state()
                o_sim.append(s["object_pos"].cpu().numpy().copy())
                w_sim.append(s["body_pos"][:, wrist].cpu().numpy().copy())
        scene.check_overflow()
        over = ((scene.overflow_t & ~scene._accuracy_bits) != 0).cpu().numpy()
        o_sim, w_sim = np.stack(o_sim, 1), np.stack(w_sim, 1)                    # (W, Tm, 3)
        for k, i in enumerate(idx):
            c = clips[i]
            n = c.n_frames
            o_c = np.asarray(c.object_transl, float)
            w_c = np.asarray(c.joints, float)[:, 21]
            err = np.linalg.norm((o_sim[k, :n] - w_sim[k, :n]) - (o_c - w_c), axis=1)
            f0 = int(np.clip(c.first_contact, 0, n - 1))
            out[i] = {"clip": c.name, "n_frames": int(n),
                      "object_lift_m": float((o_sim[k, :n, 2] - o_sim[k, 0, 2]).max()),
                      "clip_object_lift_m": float((o_c[:, 2] - o_c[0, 2]).max()),
                      "object_wrist_error_m": float(err[f0:].mean()),
                      "final_object_wrist_error_m": float(err[-1]),
                      "contact_overflow": bool(over[k])}
    return out


def replay_summary(rows: list) -> dict:
    """Means over the replayed clips (metres), for metrics.json and the report."""
    rows = [r for r in rows if r is not None]
    m = lambda k: float(np.mean([r[k] for r in rows])) if rows else None  # noqa: E731
    return {"n_clips": len(rows), "clips": [r["clip"] for r in rows], "object_lift_m": m("object_lift_m"), "clip_object_lift_m": m("clip_object_lift_m"),
            "object_wrist_error_m": m("object_wrist_error_m"),
            "final_object_wrist_error_m": m("final_object_wrist_error_m"),
            "contact_overflow_worlds": sum(r["contact_overflow"] for r in rows),
            "protocol": "whole aligned clip followed in the simulator: root kinematic along the clip (pose and "
                        "finite-difference velocity set each policy step), PD targets = the clip's joint angles "
                        "(fingers included), object free, table in place; lift = highest object origin above its "
                        "start; object-to-wrist error = |(object - wrist)_sim - (object - wrist)_clip| (world "
                        "frame), mean from first contact on"}
