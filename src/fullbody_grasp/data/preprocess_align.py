"""Preprocessing, part 1: re-express a GRAB motion on the neutral SMPL-X body and align it.

Supp. "Preprocessing" (Braun et al. 2024): the humanoid is the *neutral* SMPL-X model, GRAB is
fitted with subject-specific templates. Three steps, each a small pure function:

1. **Neutral conversion** (``neutral_transl``). Pose parameters are kept as they are (they are
   joint rotations, meaningful on any SMPL-X shape); the neutral body (betas = 0) has other rest
   joint positions, so the root translation is recomputed such that the *pelvis joint* stays where
   the subject's was. In SMPL-X the global rotation acts about the pelvis joint, so the pelvis's
   world position is ``transl + J_0(shape)`` for every pose: the new translation is
   ``transl + J_0(subject) - J_0(neutral)``, one constant offset for the whole sequence.
2. **Feet on the ground** (``ground_offsets``): per frame, translate vertically by minus the
   lowest body vertex height, so the lowest vertex sits at z = 0 (the paper lifts or lowers the
   character frame by frame).
3. **Object and table alignment** (``thumb_offset``): translate object and table by the
   difference between the neutral and the subject's *thumb joint* (config
   ``preprocess.align_joint``, SMPL-X joint 54 = right_thumb3, the distal thumb joint) at the hand
   pose reference frame. One constant offset per sequence (chosen: a per-frame offset would move
   the object while it rests on the table before the grasp).

``SmplxPoser`` wraps ``smplx`` (use_pca=False, flat_hand_mean=True: GRAB's absolute 45-D hand
poses) and poses a whole sequence in chunks, returning numpy arrays.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
from scipy.spatial.transform import Rotation

from ..bodymodel.model import create_body_model

# SMPL-X structure (model file facts, not method constants): joint ids in SMPL-X order
PELVIS = 0
R_WRIST = 21
R_FINGER_JOINTS = list(range(40, 55))          # right index1..thumb3 (SMPL-X order)
R_HAND_JOINTS = [R_WRIST] + R_FINGER_JOINTS     # the 16 hand bodies of the paper (Sec. 3.1)
R_FINGERTIP_VERTS = [8079, 7669, 7794, 7905, 8022]   # thumb, index, middle, ring, pinky tips (smplx)
POSE_KEYS = ("global_orient", "body_pose", "jaw_pose", "leye_pose", "reye_pose",
             "left_hand_pose", "right_hand_pose")
POSE_DIMS = {"global_orient": 3, "body_pose": 63, "jaw_pose": 3, "leye_pose": 3, "reye_pose": 3,
             "left_hand_pose": 45, "right_hand_pose": 45}


# ----------------------------------------------------------------------------- pure functions
def neutral_transl(transl: np.ndarray, pelvis_rest_subject: np.ndarray, pelvis_rest_neutral: np.ndarray) -> np.ndarray:
    """Root translation on the neutral body that keeps the pelvis joint in place:
    ``t_n = t_s + J0_s - J0_n`` (pelvis world position = transl + J0 for any pose)."""
    return np.asarray(transl, np.float64) + (np.asarray(pelvis_rest_subject, np.float64)
                                             - np.asarray(pelvis_rest_neutral, np.float64))


def ground_offsets(vertices: np.ndarray) -> np.ndarray:
    """Per-frame vertical shift putting the lowest vertex at z = 0: ``-min_v z`` for (T, V, 3)."""
    return -np.asarray(vertices)[..., 2].min(axis=-1).astype(np.float64)


def thumb_offset(thumb_neutral: np.ndarray, thumb_subject: np.ndarray) -> np.ndarray:
    """Translation applied to object and table: neutral thumb joint minus the subject's (3,)."""
    return np.asarray(thumb_neutral, np.float64) - np.asarray(thumb_subject, np.float64)


def fullpose_matrix(params: dict) -> np.ndarray:
    """(T, 55, 3) axis-angle per SMPL-X joint from the per-part pose arrays."""
    parts = [np.asarray(params[k], np.float64).reshape(-1, POSE_DIMS[k]) for k in POSE_KEYS]
    return np.concatenate(parts, axis=1).reshape(parts[0].shape[0], 55, 3)


def global_rotations(fullpose: np.ndarray, parents) -> np.ndarray:
    """World rotation of every joint, ``R_j = R_parent(j) @ R_local(j)``: (T, J, 3) -> (T, J, 3, 3)."""
    T, J, _ = fullpose.shape
    local = Rotation.from_rotvec(fullpose.reshape(-1, 3)).as_matrix().reshape(T, J, 3, 3)
    out = np.empty_like(local)
    for j in range(J):
        p = int(parents[j])
        out[:, j] = local[:, j] if p < 0 else out[:, p] @ local[:, j]
    return out


def hand_vertex_ids(lbs_weights: np.ndarray, hand_joints=R_HAND_JOINTS) -> np.ndarray:
    """Vertices whose largest skinning weight belongs to a hand joint (the paper's vertex-to-body
    assignment): the right hand's surface, palm included."""
    return np.flatnonzero(np.isin(np.asarray(lbs_weights).argmax(axis=1), hand_joints))


# ----------------------------------------------------------------------------- the body model
class SmplxPoser:
    """Poses an SMPL-X model (numpy in, numpy out), in chunks of frames.

    ``v_template`` replaces the model's template (GRAB's subject meshes; betas stay zero), as GRAB's
    own loaders do. Build one per body (subject or neutral).
    """

    def __init__(self, model_file, v_template: Optional[np.ndarray] = None, chunk: int = 128):
        import torch

        self.model_file = Path(model_file)
        kw = {}
        if v_template is not None:
            kw["v_template"] = torch.as_tensor(np.asarray(v_template, np.float32))
        self.model = create_body_model(self.model_file, batch_size=1, use_pca=False, flat_hand_mean=True,
                                       num_betas=10, num_expression_coeffs=10, **kw)
        self.model.requires_grad_(False)
        self.parents = self.model.parents.cpu().numpy().astype(np.int64)
        self.chunk = chunk
        self.faces = np.asarray(self.model.faces, np.int64)
        self.lbs_weights = self.model.lbs_weights.cpu().numpy()

    def torch_params(self, params: dict, T: int) -> dict:
        """Every SMPL-X keyword as a (T, d) float tensor (missing ones zero; tensors kept as given)."""
        import torch

        out = {}
        for k, d in list(POSE_DIMS.items()) + [("transl", 3), ("betas", 10), ("expression", 10)]:
            v = params.get(k)
            if v is None:
                out[k] = torch.zeros((T, d))
            elif isinstance(v, torch.Tensor):
                out[k] = v.reshape(T, d)
            else:
                out[k] = torch.as_tensor(np.asarray(v, np.float32)).reshape(T, d)
        return out

    def forward_torch(self, params: dict, T: int):
        """Differentiable forward (tensors allowed in ``params``): (vertices (T,V,3), joints (T,J,3))."""
        o = self.model(**self.torch_params(params, T), return_verts=True)
        return o.vertices, o.joints

    def with_template(self, v_template: np.ndarray) -> "SmplxPoser":
        """A poser of the same model file with another template (a subject's), without rereading
        the file: a copy whose ``v_template`` buffer is replaced."""
        import copy

        import torch

        other = copy.copy(self)
        other.model = copy.deepcopy(self.model)
        other.model.v_template = torch.as_tensor(np.asarray(v_template, np.float32)).reshape(
            self.model.v_template.shape).to(self.model.v_template)
        other._subset = {}
        return other

    def subset_forward(self, params: dict, T: int, vertex_ids: np.ndarray):
        """Linear blend skinning of the vertices ``vertex_ids`` only (betas and expression zero),
        differentiable: the same maths as smplx's ``lbs`` (pose correctives, rigid transforms,
        skinning) restricted to a subset, ~V/|subset| times cheaper. Returns (T, |subset|, 3)."""
        import torch
        from smplx.lbs import batch_rigid_transform, batch_rodrigues

        key = tuple(np.asarray(vertex_ids).tolist())
        if key not in getattr(self, "_subset", {}):
            m = self.model
            ids = torch.as_tensor(np.asarray(vertex_ids, np.int64))
            V = m.v_template.shape[0]
            J = torch.einsum("jv,vc->jc", m.J_regressor, m.v_template)
            pd = m.posedirs.reshape(m.posedirs.shape[0], V, 3)[:, ids].reshape(m.posedirs.shape[0], -1)
            self._subset = {**getattr(self, "_subset", {}),
                            key: (ids, m.v_template[ids], J, pd, m.lbs_weights[ids])}
        ids, vt, J, pd, W = self._subset[key]
        p = self.torch_params(params, T)
        full = torch.cat([p[k] for k in POSE_KEYS], dim=1).reshape(T, -1, 3)
        rot = batch_rodrigues(full.reshape(-1, 3)).reshape(T, -1, 3, 3)
        eye = torch.eye(3, dtype=rot.dtype)
        v_posed = vt[None] + (torch.matmul((rot[:, 1:] - eye).reshape(T, -1), pd)).reshape(T, -1, 3)
        _, A = batch_rigid_transform(rot, J[None].expand(T, -1, -1), self.model.parents)
        Tm = torch.matmul(W, A.reshape(T, A.shape[1], 16)).reshape(T, -1, 4, 4)
        v = torch.einsum("tvij,tvj->tvi", Tm[..., :3, :3], v_posed) + Tm[..., :3, 3]
        return v + p["transl"][:, None]

    def pose(self, params: dict, frames=None, need_vertices: bool = True):
        """Pose frames ``frames`` (indices; default all) of ``params`` (arrays (T, d)).
        Returns (vertices (n,V,3) or None, joints (n,J,3)) as float64 numpy."""
        import torch

        T = int(np.asarray(params["transl"]).shape[0])
        idx = np.arange(T) if frames is None else np.asarray(frames, np.int64).reshape(-1)
        verts, joints = [], []
        with torch.no_grad():
            for s in range(0, len(idx), self.chunk):
                sel = idx[s:s + self.chunk]
                sub = {k: np.asarray(v)[sel] for k, v in params.items() if v is not None}
                v, j = self.forward_torch(sub, len(sel))
                joints.append(j.numpy().astype(np.float64))
                if need_vertices:
                    verts.append(v.numpy().astype(np.float64))
        J = np.concatenate(joints) if joints else np.zeros((0, 0, 3))
        return (np.concatenate(verts) if need_vertices and verts else None), J

    def pelvis_rest(self, params: dict) -> np.ndarray:
        """``J_0`` of this body: pelvis world position minus transl (pose-independent), from frame 0."""
        p0 = {k: np.asarray(v)[:1] for k, v in params.items() if v is not None}
        _, j = self.pose(p0, need_vertices=False)
        return j[0, PELVIS] - np.asarray(p0["transl"], np.float64)[0]
