"""Rollouts and test clips as files other tools open (documented in docs/data_format.md).

- ``smplx_params_of_rollout`` / ``smplx_params_of_clip``: the SMPL-X parameters (neutral body,
  betas 0, axis-angle, hands absolute: ``flat_hand_mean=True``) of one evaluation rollout (read
  from the ``rollouts.npz`` the evaluate stage writes) or one ground-truth test clip.
- ``write_smplx_npz``: a GRAB-like parameter file (flat arrays, not GRAB's 0-d object arrays) that
  ``smplx.create(...)(**params)`` and aitviewer load; with the object pose, mesh and the table.
- ``write_rrd``: a rerun recording (.rrd): body and object meshes per frame, the table, hand
  contacts, and the simulated hand-object contact forces as arrows and plots; ``rerun FILE.rrd``.
- ``mesh_clip``: the ``render.MeshClip`` of the same motion (vertices through ``smplx``,
  contacts = hand vertices within ``contact_m`` of the object surface, as the CR metric).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np
from scipy.spatial.transform import Rotation

from ..files import read_npz
from ..bodymodel.model import create_body_model
from ..eval.sequence import smplx_forward
from .render import CONTACT, MeshClip, OBJECT, SKIN, TABLE

FORMAT = "fullbody_grasp.smplx_sequence/1"
POSE_KEYS = {"transl": 3, "global_orient": 3, "body_pose": 63, "left_hand_pose": 45, "right_hand_pose": 45,
             "jaw_pose": 3, "leye_pose": 3, "reye_pose": 3}
N_BETAS, N_EXPR = 10, 10


@dataclass
class Motion:
    """One motion to export/render, whatever produced it."""
    name: str                         # clip name, e.g. 's1/apple_lift@0'
    kind: str                         # 'policy rollout' | 'ground truth'
    params: dict                      # POSE_KEYS -> (T, k), hands absolute (flat_hand_mean=True)
    fps: float
    object_name: str
    object_pos: np.ndarray            # (T, 3) object mesh frame, world
    object_quat: np.ndarray           # (T, 4) x y z w
    table_pos: Optional[np.ndarray]   # (3,) table top centre
    table_quat: Optional[np.ndarray]  # (4,) x y z w
    meta: dict = field(default_factory=dict)      # profile, data_source, method, variant, split, success
    hand_object_force: Optional[np.ndarray] = None  # (T, H, 3) simulated, per right-hand body
    hand_body_pos: Optional[np.ndarray] = None      # (T, H, 3)
    hand_body_names: Optional[list] = None

    @property
    def n_frames(self) -> int:
        return int(np.asarray(self.params["transl"]).shape[0])


def _full_params(params: dict, T: int) -> dict:
    out = {}
    for k, w in POSE_KEYS.items():
        a = np.asarray(params[k], np.float32) if k in params else np.zeros((T, w), np.float32)
        if a.shape != (T, w):
            raise ValueError(f"SMPL-X parameter '{k}' has shape {a.shape}, expected {(T, w)}")
        out[k] = a
    return out


def rollout_motions(npz_path: Path, fps: float) -> list:
    """Every rollout in an evaluate ``rollouts.npz`` as a ``Motion`` (trimmed to its own length;
    ``fps`` = the policy rate, ``sim.policy_hz``)."""
    npz_path = Path(npz_path)
    d = read_npz(npz_path, "an evaluate rollouts.npz", "rerun its evaluate stage (snakemake -R evaluate__full__<split>)")
    missing = [f"smplx_{k}" for k in ("transl", "global_orient", "body_pose", "right_hand_pose") if f"smplx_{k}" not in d]
    if missing:
        raise ValueError(f"{npz_path}: no SMPL-X parameters ({', '.join(missing)} missing): written by an older "
                         "evaluate stage; rerun it (snakemake -R evaluate__full__<split>)")
    names = [str(n) for n in d["hand_body_names"]] if "hand_body_names" in d else None
    rows = None
    if names and "body_names" in d:
        body = [str(n) for n in d["body_names"]]
        rows = [body.index(n) for n in names] if all(n in body for n in names) else None
    out = []
    for i, clip in enumerate(d["clip"]):
        t = int(d["n_frames"][i])
        params = {k: d[f"smplx_{k}"][i, :t] for k in POSE_KEYS if f"smplx_{k}" in d}
        force = d["hand_object_force"][i, :t].astype(np.float32) if "hand_object_force" in d else None
        hand_pos = d["body_pos"][i, :t][:, rows].astype(np.float32) if rows is not None else None
        meta = {k: str(d[k]) for k in ("profile", "data_source", "method", "variant", "split") if k in d}
        meta["success"] = bool(d["success"][i])
        meta["source"] = str(npz_path)
        if "clip_frames" in d and t < int(d["clip_frames"][i]):
            meta["terminated_at_frame"] = t
        out.append(Motion(str(clip), "policy rollout", params, float(fps), str(d["object"][i]),
                          d["object_pos"][i, :t].astype(float), d["object_quat"][i, :t].astype(float),
                          d["table_pos"][i, 0].astype(float), d["table_quat"][i, 0].astype(float), meta,
                          force, hand_pos, names))
    return out


def clip_motion(clip, table_top_local, meta: Optional[dict] = None) -> Motion:
    """A ground-truth test clip (``data.preprocess_io.Clip``, any rate) as a ``Motion``."""
    R_t = Rotation.from_rotvec(np.asarray(clip.table_global_orient[0], float))
    top = np.asarray(clip.table_transl[0], float) + R_t.apply(np.asarray(table_top_local, float))
    params = {k: np.asarray(getattr(clip, k), np.float32) for k in POSE_KEYS}
    m = {"data_source": clip.data_source, "method": "ground_truth", "split": clip.split}
    m.update(meta or {})
    return Motion(clip.name, "ground truth", params, float(clip.fps), clip.object_name,
                  np.asarray(clip.object_transl, float), Rotation.from_rotvec(np.asarray(clip.object_global_orient,
                                                                                          float)).as_quat(),
                  top, R_t.as_quat(), m)


def body_model(model_dir: Path):
    """The project's SMPL-X model as the exports assume it: neutral, 45-D absolute hand poses."""
    return create_body_model(model_dir, batch_size=1, use_pca=False, flat_hand_mean=True, num_betas=N_BETAS)


def vertices(model, params: dict) -> np.ndarray:
    """(T, V, 3) float32 SMPL-X vertices of ``params`` (``eval.sequence.smplx_forward``)."""
    return smplx_forward(model, params)[0].astype(np.float32)


def safe_name(clip_name: str) -> str:
    """A file stem for a clip name ('s1/apple_lift@12' -> 's1_apple_lift_12')."""
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in clip_name)


def write_smplx_npz(motion: Motion, path: Path, object_vertices: np.ndarray, object_faces: np.ndarray,
                    table_extents=None) -> Path:
    """The GRAB-like SMPL-X parameter file of ``motion`` (keys: docs/data_format.md)."""
    T = motion.n_frames
    p = _full_params(motion.params, T)
    fullpose = np.concatenate([p["global_orient"], p["body_pose"], p["jaw_pose"], p["leye_pose"], p["reye_pose"],
                               p["left_hand_pose"], p["right_hand_pose"]], axis=1)
    rv = Rotation.from_quat(np.asarray(motion.object_quat, float)).as_rotvec()
    arrays = dict(p, betas=np.zeros(N_BETAS, np.float32), expression=np.zeros((T, N_EXPR), np.float32),
                  fullpose=fullpose.astype(np.float32),
                  object_transl=np.asarray(motion.object_pos, np.float32), object_global_orient=rv.astype(np.float32),
                  object_global_orient_grab=(-rv).astype(np.float32),
                  object_quat_xyzw=np.asarray(motion.object_quat, np.float32),
                  object_vertices=np.asarray(object_vertices, np.float32), object_faces=np.asarray(object_faces, np.int32))
    if motion.table_pos is not None:
        arrays["table_top_transl"] = np.asarray(motion.table_pos, np.float32)
        arrays["table_quat_xyzw"] = np.asarray(motion.table_quat, np.float32)
        if table_extents is not None:
            arrays["table_extents"] = np.asarray(table_extents, np.float32)
    if motion.hand_object_force is not None:
        arrays["hand_object_force"] = np.asarray(motion.hand_object_force, np.float32)
        arrays["hand_body_names"] = np.array(motion.hand_body_names or [])
    meta = {k: str(v) for k, v in motion.meta.items()}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, format=FORMAT, name=motion.name, kind=motion.kind, gender="neutral",
                        model_type="smplx", use_pca=False, flat_hand_mean=True, num_betas=N_BETAS,
                        framerate=np.float32(motion.fps), n_frames=np.int64(T), object_name=motion.object_name,
                        meta_keys=np.array(list(meta)), meta_values=np.array(list(meta.values())), **arrays)
    return path


def load_smplx_npz(path: Path, model_path: Path, device: str = "cpu") -> tuple[np.ndarray, object]:
    """Vertices (T, V, 3) of an exported file through plain ``smplx`` (the documented recipe)."""
    import smplx
    import torch

    d = read_npz(path, f"a {FORMAT} export", "export it again with `fbg show`")
    if str(d.get("format", "")) != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} file (key 'format'); export it with `fbg show`")
    T = int(d["n_frames"])
    m = smplx.create(str(model_path), model_type="smplx", gender=str(d["gender"]), use_pca=bool(d["use_pca"]),
                     flat_hand_mean=bool(d["flat_hand_mean"]), num_betas=int(d["num_betas"]), batch_size=T, ext="npz")
    kw = {k: torch.from_numpy(d[k]) for k in POSE_KEYS}
    kw["betas"] = torch.from_numpy(np.broadcast_to(d["betas"], (T, int(d["num_betas"]))).copy())
    kw["expression"] = torch.from_numpy(d["expression"])
    with torch.no_grad():
        out = m.to(device)(**kw)
    return out.vertices.numpy(), m


def contact_mask(verts: np.ndarray, hand_ids: np.ndarray, obj_v: np.ndarray, obj_f: np.ndarray,
                 obj_pos: np.ndarray, obj_quat: np.ndarray, contact_m: float, samples: int = 20000) -> np.ndarray:
    """(T, V) bool: right-hand vertices within ``contact_m`` of the object surface (the CR
    metric's contact; surface sampled deterministically, KD-tree, sub-millimetre error)."""
    import trimesh
    from scipy.spatial import cKDTree

    mesh = trimesh.Trimesh(obj_v, obj_f, process=False)
    pts, _ = trimesh.sample.sample_surface(mesh, samples, seed=0)
    tree = cKDTree(np.concatenate([np.asarray(obj_v, float), pts]))
    T, V = verts.shape[:2]
    out = np.zeros((T, V), bool)
    R = Rotation.from_quat(np.asarray(obj_quat, float))
    for t in range(T):
        local = R[t].inv().apply(verts[t, hand_ids].astype(float) - obj_pos[t])
        dist, _ = tree.query(local, distance_upper_bound=contact_m)
        out[t, hand_ids] = np.isfinite(dist)
    return out


def mesh_clip(motion: Motion, verts: np.ndarray, faces: np.ndarray, hand_ids: np.ndarray, obj_v: np.ndarray,
              obj_f: np.ndarray, table_extents, contact_m: float, label: str):
    c = contact_mask(verts, hand_ids, obj_v, obj_f, motion.object_pos, motion.object_quat, contact_m)
    return MeshClip(label, verts, np.asarray(faces, np.int64), c, np.asarray(hand_ids), np.asarray(obj_v, float),
                    np.asarray(obj_f, np.int64), motion.object_pos, motion.object_quat, motion.table_pos,
                    motion.table_quat, None if table_extents is None else np.asarray(table_extents, float), motion.fps)


def _rgba(hexcolor: str, a: int = 255) -> list:
    h = hexcolor.lstrip("#")
    return [int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16), a]


def write_rrd(motion: Motion, clip, path: Path, force_scale: float = 0.01) -> Path:
    """A rerun recording of ``motion`` (its ``MeshClip`` ``clip`` gives vertices and contacts):
    ``world/body`` (mesh per frame, contact vertices red), ``world/object`` (mesh, pose per
    frame), ``world/table``, ``world/contact_forces`` (arrows, ``force_scale`` m per N) and
    ``plots/hand_object_force/<body>`` (N); timelines ``frame`` and ``time``."""
    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("fullbody_grasp", recording_id=f"{motion.kind}:{motion.name}")
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("description", rr.TextDocument(f"{motion.kind} {motion.name}, object {motion.object_name}; " +
                                           ", ".join(f"{k}: {v}" for k, v in motion.meta.items())), static=True)
    rec.log("world/object/mesh", rr.Mesh3D(vertex_positions=clip.object_vertices.astype(np.float32),
                                           triangle_indices=clip.object_faces.astype(np.uint32),
                                           albedo_factor=_rgba(OBJECT)), static=True)
    if clip.table_pos is not None:
        e = np.asarray(clip.table_extents, float)
        centre = np.asarray(clip.table_pos, float) + Rotation.from_quat(clip.table_quat).apply([0, 0, -0.5 * e[2]])
        rec.log("world/table", rr.Boxes3D(centers=[centre], half_sizes=[0.5 * e], quaternions=[rr.Quaternion(
            xyzw=np.asarray(clip.table_quat, float))], colors=[_rgba(TABLE)], fill_mode="solid"), static=True)
    rec.log("world/body", rr.Mesh3D(vertex_positions=clip.vertices[0], triangle_indices=clip.faces.astype(np.uint32)),
            static=True)
    skin, red = np.array(_rgba(SKIN), np.uint8), np.array(_rgba(CONTACT), np.uint8)
    for i in range(clip.n_frames):
        rec.set_time("frame", sequence=i)
        rec.set_time("time", duration=i / motion.fps)
        colors = np.where(clip.contact[i][:, None], red, skin)
        rec.log("world/body", rr.Mesh3D.from_fields(vertex_positions=clip.vertices[i], vertex_colors=colors))
        rec.log("world/object", rr.Transform3D(translation=clip.object_pos[i],
                                               quaternion=rr.Quaternion(xyzw=clip.object_quat[i])))
        rec.log("plots/contact_vertices", rr.Scalars(float(clip.contact[i].sum())))
        if motion.hand_object_force is not None and motion.hand_body_pos is not None:
            f = motion.hand_object_force[i]
            rec.log("world/contact_forces", rr.Arrows3D(origins=motion.hand_body_pos[i], vectors=f * force_scale,
                                                        colors=[_rgba(CONTACT)]))
        if motion.hand_object_force is not None:
            for name, fv in zip(motion.hand_body_names or [], motion.hand_object_force[i]):
                rec.log(f"plots/hand_object_force/{name}", rr.Scalars(float(np.linalg.norm(fv))))
    rec.flush()
    rr.disconnect(rec) if hasattr(rr, "disconnect") else None
    return path
