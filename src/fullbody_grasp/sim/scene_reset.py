"""Masked resets of the batched ``Scene`` (a part of it, see ``scene.py``): per-world poses, velocities and
table placement, with or without host synchronisation; forward kinematics and MuJoCo's warm start cleared for the
reset worlds only; pinning the object (HOI stage 1).
"""
from __future__ import annotations

from typing import Optional

import numpy as np
import torch


class SceneResets:
    """``Scene.reset`` / ``set_object_pinned`` (a mixin: the state lives on the scene)."""

    def _fk(self, world_mask: Optional[torch.Tensor]):
        import newton

        with self._torch_stream():
            if world_mask is None:
                newton.eval_fk(self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0)
                return
            self._art_mask_t.copy_(world_mask[self._art_world.clamp(min=0)] & (self._art_world >= 0))
            newton.eval_fk(self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0,
                           mask=self._art_mask_wp)

    def _solver_reset(self, world_mask: torch.Tensor):
        self._world_mask_t[: self.W].copy_(world_mask)
        self._world_mask_t[self.W] = False
        with self._torch_stream():
            self.solver.reset(self.state_0, world_mask=self._world_mask_wp, flags=0)

    # ------------------------------------------------------------------------------------------
    def _select(self, x, mask, idx, width):
        x = torch.as_tensor(x, dtype=torch.float32, device=self.device)
        if x.shape[-1] != width:
            raise ValueError(f"expected last dimension {width}, got shape {tuple(x.shape)}")
        if x.dim() == 1:
            x = x.expand(idx.numel(), width)
        elif x.shape[0] == self.W and idx.numel() != self.W:
            x = x[mask]
        if x.shape[0] != idx.numel():
            raise ValueError(f"got {x.shape[0]} rows for {idx.numel()} masked worlds")
        return x

    def reset(self, mask: Optional[torch.Tensor] = None, root_pose=None, joint_q=None, joint_qd=None,
              object_pose=None, table_pose=None, root_vel=None, object_vel=None) -> None:
        """Reset the masked worlds (None = all); unspecified quantities go to the model defaults.

        Inputs given per world (W rows) or once (1-D) take a path without host synchronisation
        (whole-batch ``torch.where``); inputs of M = masked-count rows select the masked rows first.
        """
        if mask is None:
            mask = torch.ones(self.W, dtype=torch.bool, device=self.device)
        mask = torch.as_tensor(mask, device=self.device).bool()
        given = dict(root_pose=root_pose, joint_q=joint_q, joint_qd=joint_qd, object_pose=object_pose,
                     table_pose=table_pose, root_vel=root_vel, object_vel=object_vel)
        if all(v is None or torch.as_tensor(v).dim() == 1 or torch.as_tensor(v).shape[0] == self.W
               for v in given.values()):
            self._reset_where(mask, **given)
            return
        idx = mask.nonzero().squeeze(1)
        q = self.default_q[idx].clone()
        qd = self.default_qd[idx].clone()
        self._fill(q, qd, lambda x, w: self._select(x, mask, idx, w), **given)
        if table_pose is not None:
            self.joint_X_p[idx, self.info.table_joint] = self._table_X(self._select(table_pose, mask, idx, 7))
        self.jq[idx] = q
        self.jqd[idx] = qd
        self.target_q[idx] = q
        self.snap_q[idx] = q
        self.snap_qd[idx] = qd
        for f in (self.f_h_total, self.f_h_pair, self.f_o_total, self.f_o_pair):
            f[idx] = 0.0
        self.last_reset_by_guard[idx] = False
        self._solver_reset(mask)
        self._fk(mask)

    def _fill(self, q, qd, sel, root_pose=None, joint_q=None, joint_qd=None, object_pose=None, table_pose=None,
              root_vel=None, object_vel=None) -> None:
        """Write the given quantities into joint-coordinate rows q / qd (``sel(x, width)`` shapes them)."""
        A = self.num_actions
        if root_pose is not None:
            if self.root_q is None:
                raise ValueError("hand_only scene has a fixed hand: root_pose is not settable")
            q[:, self.root_q:self.root_q + 7] = sel(root_pose, 7)
        if joint_q is not None:
            q[:, self.act_q] = sel(joint_q, A)
        if joint_qd is not None:
            qd[:, self.act_d] = sel(joint_qd, A)
        if root_vel is not None and self.root_q is not None:
            qd[:, 0:6] = sel(root_vel, 6)
        if object_pose is not None:
            q[:, self.obj_q:self.obj_q + 7] = sel(object_pose, 7)
        if object_vel is not None:
            qd[:, self.obj_d:self.obj_d + 6] = sel(object_vel, 6)
        for s in ([self.root_q] if self.root_q is not None else []) + [self.obj_q]:   # normalise quaternions
            qq = q[:, s + 3:s + 7]
            q[:, s + 3:s + 7] = qq / qq.norm(dim=1, keepdim=True).clamp_min(1e-12)

    def _table_X(self, tp: torch.Tensor) -> torch.Tensor:
        """Table-top-centre poses (n, 7) -> the weld joint's parent transforms (box centre below the top)."""
        hz = self.info.table_half_extents[2]
        quat = tp[:, 3:7] / tp[:, 3:7].norm(dim=1, keepdim=True)
        down = _quat_rotate(quat, torch.tensor([0.0, 0.0, -hz], device=self.device).expand(tp.shape[0], 3))
        return torch.cat([tp[:, :3] + down, quat], 1)

    def _full_rows(self, x, width):
        x = torch.as_tensor(x, dtype=torch.float32, device=self.device)
        if x.shape[-1] != width:
            raise ValueError(f"expected last dimension {width}, got shape {tuple(x.shape)}")
        return x.expand(self.W, width) if x.dim() == 1 else x

    def _reset_where(self, mask: torch.Tensor, table_pose=None, **given) -> None:
        """``reset`` without host synchronisation: whole-batch writes selected by ``mask``."""
        q = self.default_q.clone()
        qd = self.default_qd.clone()
        self._fill(q, qd, self._full_rows, **given)
        m = mask[:, None]
        if table_pose is not None:
            tj = self.info.table_joint
            self.joint_X_p[:, tj] = torch.where(m, self._table_X(self._full_rows(table_pose, 7)), self.joint_X_p[:, tj])
        self.jq.copy_(torch.where(m, q, self.jq))
        self.jqd.copy_(torch.where(m, qd, self.jqd))
        self.target_q.copy_(torch.where(m, q, self.target_q))
        self.snap_q.copy_(torch.where(m, q, self.snap_q))
        self.snap_qd.copy_(torch.where(m, qd, self.snap_qd))
        keep = ~mask
        for f in (self.f_h_total, self.f_h_pair, self.f_o_total, self.f_o_pair):   # where, not mul: NaN * 0
            f.copy_(torch.where(keep.view(-1, *([1] * (f.dim() - 1))), f, torch.zeros((), device=f.device)))
        self.last_reset_by_guard &= keep
        self._solver_reset(mask)
        self._fk(mask)

    def set_object_pinned(self, pinned: bool) -> None:
        """Pin (kinematic, HOI stage 1) or free (stage 2) the object in every world."""
        import newton

        flags = self.model.body_flags.numpy()
        obj = np.arange(self.W) * self.B_local + self.info.object_body
        flags[obj] = int(newton.BodyFlags.KINEMATIC if pinned else newton.BodyFlags.DYNAMIC)
        import warp as wp

        wp.synchronize_device(self.wp_device)
        self.model.body_flags.assign(flags)
        self.solver.notify_model_changed(newton.ModelFlags.BODY_PROPERTIES)
        wp.synchronize_device(self.wp_device)
        self.pinned = bool(pinned)
        if pinned:   # hold the current pose from now on
            self.snap_q[:, self.obj_q:self.obj_q + 7] = self.jq[:, self.obj_q:self.obj_q + 7]
        if self.graph is not None:
            self._capture()


def _quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate v (N,3) by unit quaternions q (N,4) in (x, y, z, w) order."""
    u, w = q[:, :3], q[:, 3:4]
    return v + 2.0 * torch.cross(u, torch.cross(u, v, dim=1) + w * v, dim=1)
