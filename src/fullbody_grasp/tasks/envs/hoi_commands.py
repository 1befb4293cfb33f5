"""The commands of the hand-object task (what mjlab / Isaac Lab call the command terms): per world,
the clip, its hand pose reference (x_bar, q_bar, c_bar in the object frame), its trajectory targets
(world frame) with the index of the current one, and where the object and the table start.

``HOICommands.resample(mask, clip=None, noise=True)`` draws them for the masked worlds: a clip of
the world's own object (``scene.object_index``; ``clip`` forces one per world), a hand pose
reference of that clip (``ref`` forces one), and the noise of supp. "Randomization" applied so
that the set stays consistent with its object:

* the paper's hand-pose reference noise: one shift ``U(+-reference_noise_m)`` per axis (+-30 mm)
  of the whole hand pose reference (joints and fingertips) *relative to the object*, in the
  object frame (issue 24: it used to shift the whole scene, so the reference never moved
  relative to the object);
* on top, one rigid start jitter per world, ``T(x) = p_o + R_z(psi) (x - p_o) + u``, about the
  start object position ``p_o``: yaw ``psi ~ U(+-object_yaw_noise_rad)``, shift ``u ~
  U(+-object_pos_noise_m)`` in the horizontal plane. T moves the object, the table and every
  world-frame trajectory target (root and wrist) together; the (noisy) hand pose reference is
  stored in the object frame, so it moves with the object. The humanoid is not moved: its start
  relative to the object is what the jitter randomises.
* ``U(+-target_noise_m)`` per target and axis on top (the paper's +-2 mm).
``noise=False`` gives the clip's own poses (evaluation). All draws use one seeded generator.

Trajectory-target schedule (``advance``; the same step function, ``hoi.target_schedule_step``,
counts TTR in ``eval.metrics.ttr_sequential``): the schedule starts at the first step at or after
the clip's first target frame in which the hand is in contact with the object (the phase
variable's "in contact" state, SPEC d.11: "target guidance is applied only after the object has
been grasped"); from then the current target is *reached* when the wrist is within
``reach_radius`` (12 cm) and *dropped* when it has been current for ``window_s`` (0.2 s) without
that; either way the next one becomes current. ``n_reached`` is N_success. Before the start the
first target is the current one (the trajectory reward pulls towards it), after the last the
last one.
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
        self.tip_bar = z(W, refs.ref_tips.shape[2] if refs.ref_tips is not None else 0, 3)   # fingertips, object frame
        self.hand_noise = z(W, 3)          # the hand-pose reference shift drawn at the last reset (object frame)
        L = lambda: torch.zeros(W, dtype=torch.long, device=self.device)  # noqa: E731
        self.frame, self.tgt_since, self.n_reached = L(), L(), L()
        self.tgt_started = torch.zeros(W, dtype=torch.bool, device=self.device)
        self.tgt_frames = torch.zeros(W, K, dtype=torch.long, device=self.device)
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
                 table_pose: Optional[torch.Tensor] = None, tpose: Optional[torch.Tensor] = None,
                 frame0: Optional[torch.Tensor] = None) -> None:
        """New commands for the worlds in ``mask`` (bool (W,)); ``clip``/``ref`` (W,) force the clip
        and the hand pose reference, ``object_pose``/``table_pose`` (W, 7) the start poses (e.g.
        evaluation's; the jitter is then not applied to them). ``tpose`` (W,) bool: these worlds
        start as evaluation does, the object at the clip's first frame (``refs.start_object_pose``)
        instead of at the hand reference's object pose. ``frame0`` (W,) the clip frame the episode
        starts at (the target schedule's clock). Full-width draws, masked writes."""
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
        if tpose is not None:
            if not R.has_tpose_start:
                raise ValueError("T-pose resets need HOIReferences.start_root_pose/start_object_pose "
                                 "(references_from_clips(start_state=...)); or set hoi.tpose_start_share: 0")
            op = torch.where(tpose.view(-1, 1), R.start_object_pose[c], op)
        tab = R.table_pose[c]
        rt, wt = R.root_target[c], R.wrist_target[c]
        x_bar, tip_bar = R.ref_x[c, r], (R.ref_tips[c, r] if R.ref_tips is not None else self.tip_bar)
        du = torch.zeros(W, 3, device=self.device)
        if noise:
            du = self._uniform((W, 3), h.reference_noise_m)        # hand reference vs the object (supp.)
            x_bar, tip_bar = x_bar + du.unsqueeze(1), tip_bar + du.unsqueeze(1)
            yaw = self._uniform((W,), h.object_yaw_noise_rad)
            u = torch.zeros(W, 3, device=self.device)
            u[:, :2] = self._uniform((W, 2), h.object_pos_noise_m)  # rigid scene jitter on top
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
        self.x_bar.copy_(torch.where(m2, x_bar, self.x_bar))
        self.tip_bar.copy_(torch.where(m2, tip_bar, self.tip_bar))
        self.hand_noise.copy_(torch.where(m1, du, self.hand_noise))
        self.q_bar.copy_(torch.where(m2, R.ref_q[c, r], self.q_bar))
        self.c_bar.copy_(torch.where(m1, R.ref_c[c, r], self.c_bar))
        self.root_traj.copy_(torch.where(m2, rt, self.root_traj))
        self.wrist_traj.copy_(torch.where(m2, wt, self.wrist_traj))
        self.n_tgt.copy_(torch.where(mask, R.n_targets[c], self.n_tgt))
        self.tgt_idx.masked_fill_(mask, 0)
        self.n_reached.masked_fill_(mask, 0)
        self.tgt_since.masked_fill_(mask, 0)
        self.tgt_started.masked_fill_(mask, False)
        self.tgt_frames.copy_(torch.where(m1, R.target_frames[c], self.tgt_frames))
        f0 = torch.zeros(W, dtype=torch.long, device=self.device) if frame0 is None else \
            torch.as_tensor(frame0, dtype=torch.long, device=self.device).reshape(W)
        self.frame.copy_(torch.where(mask, f0, self.frame))
        self.object_pose.copy_(torch.where(m1, op, self.object_pose))
        self.table_pose.copy_(torch.where(m1, tab, self.table_pose))
        tq = self.table_pose[:, 3:7] / self.table_pose[:, 3:7].norm(dim=-1, keepdim=True)
        self.table_quat.copy_(tq)
        self.table_centre.copy_(self.table_pose[:, :3] + quat_rotate(tq, self._table_down))

    # ---- per step -----------------------------------------------------------------------------
    def targets(self):
        """(root target, wrist target) (W, 3) each: the current trajectory target, world frame."""
        return H.current_targets(self.root_traj, self.tgt_idx), H.current_targets(self.wrist_traj, self.tgt_idx)

    def advance(self, wrist: torch.Tensor, in_contact: torch.Tensor, reach_radius: float, window_steps: int) -> None:
        """One policy step of the target schedule (module docstring): the clock moves to the new
        frame, the schedule starts where the hand is in contact (``in_contact`` (W,) bool, the
        phase variable's contact state) at or after the first target's frame, then the current
        target is reached (wrist within ``reach_radius``) or dropped after ``window_steps``."""
        self.frame.add_(1)
        _, tw = self.targets()
        start_now = in_contact & (self.frame >= self.tgt_frames[:, 0])
        idx, ok, since, started = H.target_schedule_step(
            self.tgt_idx, self.n_reached, self.tgt_since, self.tgt_started, torch.linalg.norm(tw - wrist, dim=-1),
            self.frame, start_now, self.n_tgt, reach_radius, window_steps)
        self.tgt_idx.copy_(idx)
        self.n_reached.copy_(ok)
        self.tgt_since.copy_(since)
        self.tgt_started.copy_(started)
