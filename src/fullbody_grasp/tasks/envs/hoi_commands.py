"""The commands of the hand-object task (what mjlab / Isaac Lab call the command terms): per world,
the clip, its hand pose reference (x_bar, q_bar, c_bar in the object frame), its trajectory targets
(world frame) with the index of the current one, and where the object and the table start.

``HOICommands.resample(mask, clip=None, noise=True)`` draws them for the masked worlds: a clip of
the world's own object (``scene.object_index``; ``clip`` forces one per world), a hand pose
reference of that clip (``ref`` forces one), and the noise of supp. "Randomization" applied so
that the set stays consistent with its object:

* one rigid start jitter per world, ``T(x) = p_o + R_z(psi) (x - p_o) + u``, about the reference
  object position ``p_o``: yaw ``psi ~ U(+-object_yaw_noise_rad)``, shift ``u`` = the paper's
  hand-reference noise ``U(+-reference_noise_m)`` per axis plus ``U(+-object_pos_noise_m)`` in the
  horizontal plane. T moves the object, the table and every world-frame trajectory target
  (root and wrist) together; the hand pose reference is stored in the object frame, so it moves
  with the object by construction (object-relative quantities stay object-relative). The
  humanoid is not moved: its start relative to the object is what the noise randomises.
* ``U(+-target_noise_m)`` per target and axis on top (the paper's +-2 mm).
``noise=False`` gives the clip's own poses (evaluation). All draws use one seeded generator.
"""
from __future__ import annotations

from typing import Optional

import torch

from .. import hoi_terms as H
from ..rotations import quat_from_axis_angle, quat_mul, quat_rotate
from .hoi_refs import HOIReferences


class HOICommands:
    """Per-world references and targets of the HOI env (all (W, ...) tensors, allocated once)."""

    def __init__(self, refs: HOIReferences, hoi_cfg, object_index: torch.Tensor, table_half, generator, device):
        self.refs, self.h, self.gen, self.device = refs, hoi_cfg, generator, torch.device(device)
        W = int(object_index.numel())
        self.W, self.object_index = W, object_index.to(self.device)
        J, K = refs.ref_x.shape[2], refs.root_target.shape[1]
        self.J, self.K = J, K
        # clips of each scene object, padded: clip_table[o, :clip_count[o]]
        n_obj = int(self.object_index.max().item()) + 1
        per = [(refs.clip_object == o).nonzero().squeeze(-1) for o in range(n_obj)]
        empty = [o for o, p in enumerate(per) if p.numel() == 0 and bool((self.object_index == o).any())]
        if empty:
            raise ValueError(f"scene objects {[refs.object_names[o] for o in empty]} have no HOI clip: "
                             "every object of the scene needs a usable train clip")
        n = max(1, max(p.numel() for p in per))
        self.clip_table = torch.stack([torch.cat([p, p.new_zeros(n - p.numel())]) if p.numel() else
                                       torch.zeros(n, dtype=torch.long, device=self.device) for p in per])
        self.clip_count = torch.tensor([p.numel() for p in per], device=self.device)
        z = lambda *s: torch.zeros(*s, device=self.device)  # noqa: E731
        self.clip = torch.zeros(W, dtype=torch.long, device=self.device)
        self.ref = torch.zeros(W, dtype=torch.long, device=self.device)
        self.x_bar, self.q_bar, self.c_bar = z(W, J, 3), z(W, J, 4), z(W, J)
        self.root_traj, self.wrist_traj = z(W, K, 3), z(W, K, 3)
        self.n_tgt = torch.ones(W, dtype=torch.long, device=self.device)
        self.tgt_idx = torch.zeros(W, dtype=torch.long, device=self.device)
        self.object_pose, self.table_pose = z(W, 7), z(W, 7)
        self.table_half = torch.as_tensor(table_half, dtype=torch.float32, device=self.device)
        self.table_centre, self.table_quat = z(W, 3), z(W, 4)
        self._up = torch.tensor([0.0, 0.0, 1.0], device=self.device).expand(W, 3)
        self._table_down = (-self._up * self.table_half[2]).contiguous()   # top centre -> box centre

    def _rand(self, *shape):
        return torch.rand(*shape, generator=self.gen, device=self.device)

    def _uniform(self, shape, scale: float):
        return (2 * self._rand(*shape) - 1) * float(scale)

    # ---- sampling ---------------------------------------------------------------------------
    def sample_clips(self) -> torch.Tensor:
        """A random clip of each world's own object (W,)."""
        o = self.object_index
        k = (self._rand(self.W) * self.clip_count[o]).long().clamp(max=self.clip_count[o] - 1)
        return self.clip_table[o, k]

    def resample(self, mask: torch.Tensor, clip: Optional[torch.Tensor] = None, noise: bool = True,
                 ref: Optional[torch.Tensor] = None, object_pose: Optional[torch.Tensor] = None,
                 table_pose: Optional[torch.Tensor] = None) -> None:
        """New commands for the worlds in ``mask`` (bool (W,)); ``clip``/``ref`` (W,) force the clip
        and the hand pose reference, ``object_pose``/``table_pose`` (W, 7) the start poses (e.g.
        evaluation's; the jitter is then not applied to them). Full-width draws, masked writes."""
        R, W, h = self.refs, self.W, self.h
        if clip is None:
            c = self.sample_clips()
        else:
            c = torch.as_tensor(clip, dtype=torch.long, device=self.device).reshape(W)
            bad = mask & (R.clip_object[c] != self.object_index)
            if bool(bad.any()):
                w = int(bad.nonzero()[0])
                raise ValueError(f"world {w} holds object '{R.object_names[int(self.object_index[w])]}' but clip "
                                 f"{R.names[int(c[w])]} is of '{R.object_names[int(R.clip_object[c[w]])]}'")
        if ref is None:
            r = (self._rand(W) * R.n_refs[c]).long().clamp(max=R.n_refs[c] - 1)
        else:
            r = torch.minimum(torch.as_tensor(ref, dtype=torch.long, device=self.device).reshape(W), R.n_refs[c] - 1)
        op = R.ref_object_pose[c, r]
        tab = R.table_pose[c]
        rt, wt = R.root_target[c], R.wrist_target[c]
        if noise:
            yaw = self._uniform((W,), h.object_yaw_noise_rad)
            u = self._uniform((W, 3), h.reference_noise_m)
            u[:, :2] += self._uniform((W, 2), h.object_pos_noise_m)
            qy = quat_from_axis_angle(self._up, yaw)
            p0 = op[:, :3]

            def move(x):                     # T(x) for points (W, 3) or (W, K, 3)
                if x.dim() == 3:
                    q = qy.unsqueeze(1).expand(-1, x.shape[1], 4)
                    return p0.unsqueeze(1) + quat_rotate(q, x - p0.unsqueeze(1)) + u.unsqueeze(1)
                return p0 + quat_rotate(qy, x - p0) + u

            op = torch.cat([p0 + u, quat_mul(qy, op[:, 3:7])], -1)
            tab = torch.cat([move(tab[:, :3]), quat_mul(qy, tab[:, 3:7])], -1)
            rt = move(rt) + self._uniform((W, self.K, 3), h.target_noise_m)
            wt = move(wt) + self._uniform((W, self.K, 3), h.target_noise_m)
        if object_pose is not None:
            op = torch.as_tensor(object_pose, dtype=torch.float32, device=self.device).reshape(W, 7)
        if table_pose is not None:
            tab = torch.as_tensor(table_pose, dtype=torch.float32, device=self.device).reshape(W, 7)
        m1, m2 = mask.view(-1, 1), mask.view(-1, 1, 1)
        self.clip.copy_(torch.where(mask, c, self.clip))
        self.ref.copy_(torch.where(mask, r, self.ref))
        self.x_bar.copy_(torch.where(m2, R.ref_x[c, r], self.x_bar))
        self.q_bar.copy_(torch.where(m2, R.ref_q[c, r], self.q_bar))
        self.c_bar.copy_(torch.where(m1, R.ref_c[c, r], self.c_bar))
        self.root_traj.copy_(torch.where(m2, rt, self.root_traj))
        self.wrist_traj.copy_(torch.where(m2, wt, self.wrist_traj))
        self.n_tgt.copy_(torch.where(mask, R.n_targets[c], self.n_tgt))
        self.tgt_idx.masked_fill_(mask, 0)
        self.object_pose.copy_(torch.where(m1, op, self.object_pose))
        self.table_pose.copy_(torch.where(m1, tab, self.table_pose))
        tq = self.table_pose[:, 3:7] / self.table_pose[:, 3:7].norm(dim=-1, keepdim=True)
        self.table_quat.copy_(tq)
        self.table_centre.copy_(self.table_pose[:, :3] + quat_rotate(tq, self._table_down))

    # ---- per step -----------------------------------------------------------------------------
    def targets(self):
        """(root target, wrist target) (W, 3) each: the current trajectory target, world frame."""
        return H.current_targets(self.root_traj, self.tgt_idx), H.current_targets(self.wrist_traj, self.tgt_idx)

    def advance(self, wrist: torch.Tensor, reach_radius: float) -> None:
        """Next target where the wrist is within ``reach_radius`` of the current one."""
        _, tw = self.targets()
        self.tgt_idx.copy_(H.advance_targets(self.tgt_idx, tw, wrist, self.n_tgt, reach_radius))
