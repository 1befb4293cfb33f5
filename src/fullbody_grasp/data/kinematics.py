"""Small kinematics toolbox for the synthetic generator: rotations, SMPL-X joint forward
kinematics (exact: posed SMPL-X joints depend only on the rest joints and the rotations), the
SMPL-X vertex forward pass (smplx's own ``lbs``), quaternion slerp of poses, and a
gradient-based arm IK.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from ..bodymodel.model import create_body_model
from .grab import resolve_model_file


def rot(axis: str, angle) -> np.ndarray:
    """(…, 3, 3) rotation about a coordinate axis."""
    a = np.asarray(angle, float)
    return Rotation.from_euler(axis, a.reshape(-1, 1) if a.ndim else a).as_matrix()


def aa_to_mat_t(aa: torch.Tensor) -> torch.Tensor:
    """Rodrigues, (…, 3) -> (…, 3, 3), differentiable and safe at zero."""
    theta = torch.sqrt((aa * aa).sum(-1, keepdim=True) + 1e-12)
    k = aa / theta
    K = torch.zeros(aa.shape[:-1] + (3, 3), dtype=aa.dtype)
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K = K - K.transpose(-1, -2)
    s, c = torch.sin(theta)[..., None], torch.cos(theta)[..., None]
    eye = torch.eye(3, dtype=aa.dtype).expand(K.shape)
    return eye + s * K + (1 - c) * (K @ K)


def fk_joints(local_R: torch.Tensor, J_rest: torch.Tensor, parents, transl: torch.Tensor):
    """SMPL-X kinematic chain. local_R (B, J, 3, 3) with joint 0 = global_orient, J_rest (J, 3),
    transl (B, 3). Returns global rotations (B, J, 3, 3) and joint positions (B, J, 3), as smplx:
    joint_j = G_parent (J_j - J_parent) + ..., pelvis = J_0 + transl."""
    B, nj = local_R.shape[:2]
    Rg, pos = [local_R[:, 0]], [J_rest[0].expand(B, 3) + transl]
    for j in range(1, nj):
        p = parents[j]
        Rg.append(Rg[p] @ local_R[:, j])
        pos.append(pos[p] + (Rg[p] @ (J_rest[j] - J_rest[p])[:, None])[..., 0])
    return torch.stack(Rg, 1), torch.stack(pos, 1)


@lru_cache(maxsize=2)
def load_smplx_buffers(model_file: str) -> dict:
    """The arrays smplx's ``lbs`` needs, read once through the project's constructor
    (``bodymodel.model.create_body_model``: absolute hands, flat hand mean)."""
    m = create_body_model(model_file, batch_size=1, use_pca=False, flat_hand_mean=True,
                          num_betas=10, num_expression_coeffs=10)
    return {"v_template": m.v_template.detach().clone(), "shapedirs": m.shapedirs.detach().clone(),
            "expr_dirs": m.expr_dirs.detach().clone(), "posedirs": m.posedirs.detach().clone(),
            "J_regressor": m.J_regressor.detach().clone(), "parents": m.parents.detach().clone(),
            "weights": m.lbs_weights.detach().clone(), "faces": np.asarray(m.faces, np.int64)}


def smplx_vertices(buf: dict, vtemp: np.ndarray, fullpose: np.ndarray, chunk: int = 256) -> np.ndarray:
    """SMPL-X vertices (T, V, 3) for absolute fullposes (T, 165) on template ``vtemp`` (betas 0),
    *without* the root translation (add transl). smplx's ``lbs``, chunked over frames."""
    from smplx.lbs import lbs

    vt = torch.as_tensor(vtemp, dtype=torch.float32)
    dirs = torch.cat([buf["shapedirs"], buf["expr_dirs"]], -1)
    out = []
    with torch.no_grad():
        for i in range(0, len(fullpose), chunk):
            fp = torch.as_tensor(fullpose[i:i + chunk], dtype=torch.float32)
            v, _ = lbs(torch.zeros(len(fp), dirs.shape[-1]), fp, vt, dirs, buf["posedirs"],
                       buf["J_regressor"], buf["parents"], buf["weights"], pose2rot=True)
            out.append(v.numpy())
    return np.concatenate(out)


def slerp_poses(key_times, key_poses, times) -> np.ndarray:
    """Interpolate per-joint axis-angle poses (K, J*3) at ``times`` by quaternion slerp,
    piecewise between keyframes (clamped outside)."""
    kt = np.asarray(key_times, float)
    kp = np.asarray(key_poses, float).reshape(len(kt), -1, 3)
    t = np.clip(np.asarray(times, float), kt[0], kt[-1])
    seg = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(kt) - 2)
    u = (t - kt[seg]) / np.maximum(kt[seg + 1] - kt[seg], 1e-9)
    q0 = Rotation.from_rotvec(kp[seg].reshape(-1, 3)).as_quat().reshape(len(t), -1, 4)
    q1 = Rotation.from_rotvec(kp[seg + 1].reshape(-1, 3)).as_quat().reshape(len(t), -1, 4)
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot).clip(max=1.0)
    om = np.arccos(dot)
    so = np.sin(om)
    small = so < 1e-6
    w0 = np.where(small, 1 - u[:, None, None], np.sin((1 - u[:, None, None]) * om) / np.where(small, 1, so))
    w1 = np.where(small, u[:, None, None], np.sin(u[:, None, None] * om) / np.where(small, 1, so))
    q = w0 * q0 + w1 * q1
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return Rotation.from_quat(q.reshape(-1, 4)).as_rotvec().reshape(len(t), -1)


def smoothstep(x):
    """Minimum-jerk ease 10x^3 - 15x^4 + 6x^5 on [0, 1]."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x * x)


def solve_arm_ik(base_pose: np.ndarray, J_rest: np.ndarray, parents, transl: np.ndarray,
                 target_pos: np.ndarray, target_R: np.ndarray, joints, end: int, reg: np.ndarray,
                 iters: int, lr: float, pos_scale: float, rot_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotate ``joints`` (SMPL-X ids) so joint ``end`` reaches ``target_pos`` (B, 3) with global
    rotation ``target_R`` (B, 3, 3). base_pose (B, 55*3) absolute axis-angle incl. the root;
    ``reg`` (len(joints), 3) is each joint's *mobility* per rest-frame axis: the change is
    ``dtheta = reg * u`` and Adam steps ``u`` (a preconditioning: a joint with mobility 0.05
    moves 20x slower than one with 1, so the IK prefers the arm to the spine, flexion to twist),
    minimising |p - p*|^2 / pos_scale^2 + |R - R*|_F^2 / rot_scale^2 + 1e-3 |u|^2. Returns the new poses (B, 165) and the final position errors (B,) in metres."""
    base = torch.as_tensor(base_pose, dtype=torch.float32).reshape(len(base_pose), -1, 3)
    Jt = torch.as_tensor(J_rest, dtype=torch.float32)
    tr = torch.as_tensor(transl, dtype=torch.float32)
    tp = torch.as_tensor(target_pos, dtype=torch.float32)
    tR = torch.as_tensor(target_R, dtype=torch.float32)
    mob = torch.as_tensor(np.asarray(reg, float).reshape(len(joints), 3), dtype=torch.float32)
    idx = list(joints)
    chain = sorted(set(_ancestors(parents, end)) | {end})     # root ... end, parents first
    if not set(idx) <= set(chain):
        raise ValueError(f"IK joints {idx} must lie on the chain to joint {end}: {chain}")
    pos_in_chain = {j: k for k, j in enumerate(chain)}
    cpar = [pos_in_chain[int(parents[j])] if k else -1 for k, j in enumerate(chain)]
    delta = torch.zeros(len(base), len(idx), 3, requires_grad=True)
    m1, m2 = torch.zeros_like(delta), torch.zeros_like(delta)    # Adam moments (hand-rolled: no optimiser import)
    b1, b2, eps = 0.9, 0.999, 1e-8
    sel = [chain.index(j) for j in idx]

    def forward():
        pose = base[:, chain].clone()
        pose[:, sel] = pose[:, sel] + mob * delta
        Rg, pos = fk_joints(aa_to_mat_t(pose), Jt[chain], cpar, tr)
        return pose, Rg[:, -1], pos[:, -1]

    for it in range(1, iters + 1):
        _, Rg, p = forward()
        loss = (((p - tp) ** 2).sum(-1) / pos_scale ** 2 + ((Rg - tR) ** 2).sum((-1, -2)) / rot_scale ** 2
                + 1e-3 * (delta ** 2).sum((-1, -2))).sum()
        g, = torch.autograd.grad(loss, delta)
        with torch.no_grad():
            m1.mul_(b1).add_((1 - b1) * g)
            m2.mul_(b2).add_((1 - b2) * g * g)
            delta -= lr * (m1 / (1 - b1 ** it)) / ((m2 / (1 - b2 ** it)).sqrt() + eps)
    with torch.no_grad():
        _, _, p = forward()
        out = base.clone()
        out[:, idx] = base[:, idx] + mob * delta
    return out.reshape(len(base), -1).numpy().astype(np.float64), (p - tp).norm(dim=-1).numpy()


def _ancestors(parents, j):
    out = []
    while int(parents[j]) >= 0:
        j = int(parents[j])
        out.append(j)
    return out


def model_file_of(model_dir) -> Path:
    return resolve_model_file(model_dir, "neutral")


def smplx_vertices_subset(buf: dict, vtemp: np.ndarray, fullpose: np.ndarray, vids: np.ndarray) -> np.ndarray:
    """The same LBS as smplx's ``lbs`` (betas 0, template ``vtemp``), evaluated only for the
    vertices ``vids``: (T, len(vids), 3) without the root translation. Pose correctives use the
    matching columns of ``posedirs``; tests check it against ``smplx_vertices``."""
    with torch.no_grad():
        vt = torch.as_tensor(vtemp, dtype=torch.float32)
        vids_t = torch.as_tensor(vids, dtype=torch.long)
        fp = torch.as_tensor(fullpose, dtype=torch.float32).reshape(len(fullpose), -1, 3)
        R = aa_to_mat_t(fp)                                           # (T, 55, 3, 3)
        J = buf["J_regressor"] @ vt                                   # (55, 3)
        par = [int(p) for p in buf["parents"]]
        Rg, pos = fk_joints(R, J, par, torch.zeros(len(fp), 3))
        feat = (R[:, 1:] - torch.eye(3)).reshape(len(fp), -1)        # (T, 486)
        cols = (3 * vids_t[:, None] + torch.arange(3)).reshape(-1)
        offs = (feat @ buf["posedirs"][:, cols]).reshape(len(fp), -1, 3)
        v_posed = vt[vids_t] + offs                                   # (T, n, 3)
        trans = pos - (Rg @ J[None, :, :, None])[..., 0]              # G_j = [Rg, pos - Rg J]
        W = buf["weights"][vids_t]                                    # (n, 55)
        Rv = torch.einsum("nj,tjab->tnab", W, Rg)
        tv = torch.einsum("nj,tja->tna", W, trans)
        return ((Rv @ v_posed[..., None])[..., 0] + tv).numpy()
