"""Reference motions for the skill priors: reference-state initialisation and demo (s, s') pairs.

Pipeline: the preprocessed training clips (120 Hz windows that overlap, ``data.load_clips``) are
merged back into contiguous *segments* per source sequence (``segments_from_clips``: no frame is
counted twice), subsampled to the policy rate (30 Hz = every 4th capture frame), converted to
simulator coordinates (root pose + hinge angles, ``humanoid.mapping``), and stacked into one
``MotionLib`` on the training device.

``MotionLib`` keeps, per policy-rate frame: root pose, hinge angles, their finite-difference
velocities (central differences inside a segment, one-sided at its ends, hinge differences the
short way round: the velocity the simulator is reset with), and the world pose of every body
from the MJCF's forward kinematics (``kinematics.ChainFK``, the same body frames the simulator
reports). Frames are sampled only
where a previous and a next frame exist in the same segment, so every sample has a feature with
its velocity (needs f-1) and a successor (f+1) for the discriminator's transition pair.
Everything is batched torch on one device; sampling uses a seeded ``torch.Generator``.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import torch

from ..rotations import quat_conj, quat_mul
from .kinematics import ChainFK

SEGMENT_KEYS = ("transl", "global_orient", "body_pose", "right_hand_pose", "left_hand_pose", "joints",
                "root_rot", "wrist_rot")


def segments_from_clips(clips, step: int, keys=SEGMENT_KEYS, min_frames: int = 3) -> list[dict]:
    """Merge overlapping clip windows of the same (subject, sequence) into contiguous segments and
    keep every ``step``-th capture frame. Returns dicts of per-frame arrays plus ``name``."""
    groups: dict = defaultdict(list)
    for c in clips:
        groups[(c.subject, c.sequence)].append(c)
    out = []
    for (subj, seq), cs in sorted(groups.items()):
        lo = min(c.source_start for c in cs)
        hi = max(c.source_end for c in cs)
        have = np.zeros(hi - lo, bool)
        arrays = {}
        for c in cs:
            s, e = c.source_start - lo, c.source_end - lo
            for k in keys:
                v = np.asarray(getattr(c, k))
                if k not in arrays:
                    arrays[k] = np.zeros((hi - lo,) + v.shape[1:], v.dtype)
                arrays[k][s:e] = v
            have[s:e] = True
        # contiguous covered runs, each subsampled from its own first frame
        edges = np.flatnonzero(np.diff(np.concatenate([[0], have.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            seg = {k: v[a:b:step] for k, v in arrays.items()}
            if len(seg[keys[0]]) >= min_frames:
                seg["name"] = f"{subj}/{seq}@{lo + a}"
                out.append(seg)
    return out


def finite_difference(x: torch.Tensor, dt: float, step=None) -> torch.Tensor:
    """Velocity of a (T, ...) sequence: central differences inside, one-sided at both ends; ``step``
    maps each raw difference (later - earlier) before the division (default: as it is)."""
    if x.shape[0] < 2:
        return torch.zeros_like(x)
    step = step or (lambda d: d)
    v = torch.empty_like(x)
    v[1:-1] = step(x[2:] - x[:-2]) / (2 * dt)
    v[0] = step(x[1] - x[0]) / dt
    v[-1] = step(x[-1] - x[-2]) / dt
    return v


def _short_way(d: torch.Tensor) -> torch.Tensor:
    """An angle difference wrapped into [-pi, pi), only where it is longer than pi (every other
    difference stays bit-identical)."""
    return torch.where(d.abs() > torch.pi, torch.remainder(d + torch.pi, 2 * torch.pi) - torch.pi, d)


def hinge_rates(angles: torch.Tensor, dt: float) -> torch.Tensor:
    """Rates of a (T, A) hinge-angle sequence: ``finite_difference`` with each difference taken the
    short way round. An angle that crosses +-pi between two frames (3.135 -> -3.141 rad on the
    references' first wrist hinge) turns 0.007 rad, not 6.28, so the simulator is not reset with a
    spurious ~94 rad/s at such a frame."""
    return finite_difference(angles, dt, _short_way)


def angular_velocity(quat: torch.Tensor, dt: float) -> torch.Tensor:
    """World angular velocity (T, 3) of a (T, 4) xyzw quaternion sequence, by the same stencil as
    ``finite_difference``: omega = axis-angle(q_b q_a^-1) / (t_b - t_a)."""
    T = quat.shape[0]
    if T < 2:
        return torch.zeros(T, 3, dtype=quat.dtype, device=quat.device)
    a = torch.cat([quat[:1], quat[:-2], quat[-2:-1]])
    b = torch.cat([quat[1:2], quat[2:], quat[-1:]])
    span = torch.full((T, 1), 2 * dt, dtype=quat.dtype, device=quat.device)
    span[0] = span[-1] = dt
    d = quat_mul(b, quat_conj(a))
    d = torch.where(d[:, 3:4] < 0, -d, d)          # shortest arc
    s = d[:, :3].norm(dim=-1, keepdim=True)
    angle = 2 * torch.atan2(s, d[:, 3:4])
    axis = d[:, :3] / s.clamp_min(1e-12)
    return axis * angle / span


def hinge_columns(mapping, hinge_names: list[str]) -> np.ndarray:
    """Columns of ``mapping.smplx_to_qpos``'s output (7 root values, then ``mapping.joint_names``)
    that hold the hinges ``hinge_names``, in that order."""
    missing = [h for h in hinge_names if h not in mapping.joint_names]
    if missing:
        raise ValueError(f"hinges {missing[:4]} are not in the humanoid summary's joint_names "
                         "(rebuild the humanoid: results/<p>/humanoid/)")
    return 7 + np.asarray([mapping.joint_names.index(h) for h in hinge_names], np.int64)


def sim_segments(segments: list[dict], mapping, hinge_names: list[str]) -> list["Segment"]:
    """SMPL-X segments -> simulator coordinates with ``humanoid.mapping.PoseMapping``: root pose
    (pelvis position, xyzw quaternion) and the hinge angles in ``hinge_names`` order (the scene's)."""
    cols = hinge_columns(mapping, hinge_names)
    out = []
    for s in segments:
        q = mapping.smplx_to_qpos(s["global_orient"], s["body_pose"], s["right_hand_pose"], s["transl"],
                                  quat_order="xyzw")
        out.append(Segment(s["name"], q[:, :3].astype(np.float32), q[:, 3:7].astype(np.float32),
                           q[:, cols].astype(np.float32)))
    return out


@dataclass
class Segment:
    """One reference segment in simulator coordinates at the policy rate."""
    name: str
    root_pos: np.ndarray    # (T, 3) world
    root_quat: np.ndarray   # (T, 4) xyzw world
    joint_q: np.ndarray     # (T, A) hinge angles in ``dof_names`` order


class MotionLib:
    def __init__(self, segments: list[Segment], fk: ChainFK, dt: float, device="cpu", seed: int = 0,
                 min_frames: int = 3):
        segments = [s for s in segments if len(s.joint_q) >= max(min_frames, 3)]
        if not segments:
            raise ValueError("MotionLib: no reference segment with >= 3 frames (is the train split empty? "
                             "rerun the preprocess stage)")
        self.device, self.dt = torch.device(device), float(dt)
        self.names = [s.name for s in segments]
        f = dict(dtype=torch.float32, device=self.device)
        lens = [len(s.joint_q) for s in segments]
        starts = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
        self.seg_start = torch.tensor(starts, device=self.device)
        self.seg_len = torch.tensor(lens, device=self.device)
        self.num_frames = int(sum(lens))
        rp, rq, jq, rv, rw, jqd = [], [], [], [], [], []
        for s in segments:
            p = torch.as_tensor(s.root_pos, **f)
            q = torch.as_tensor(s.root_quat, **f)
            q = q / q.norm(dim=-1, keepdim=True)
            j = torch.as_tensor(s.joint_q, **f)
            rp.append(p), rq.append(q), jq.append(j)
            rv.append(finite_difference(p, dt)), rw.append(angular_velocity(q, dt)), jqd.append(hinge_rates(j, dt))
        self.root_pos, self.root_quat, self.joint_q = torch.cat(rp), torch.cat(rq), torch.cat(jq)
        self.root_vel = torch.cat([torch.cat(rv), torch.cat(rw)], -1)       # (N, 6) linear, angular
        self.joint_qd = torch.cat(jqd)
        # frame -> its segment, and the frames that have a predecessor and a successor
        self.frame_seg = torch.repeat_interleave(torch.arange(len(lens), device=self.device), self.seg_len)
        local = torch.arange(self.num_frames, device=self.device) - self.seg_start[self.frame_seg]
        self.valid = ((local >= 1) & (local <= self.seg_len[self.frame_seg] - 2)).nonzero().squeeze(-1)
        fk = fk.to(self.device)
        pos, quat = [], []
        for i in range(0, self.num_frames, 4096):
            sl = slice(i, i + 4096)
            p, q = fk.fk(self.root_pos[sl], self.root_quat[sl], self.joint_q[sl])
            pos.append(p), quat.append(q)
        self.body_pos, self.body_quat = torch.cat(pos), torch.cat(quat)    # (N, B, 3), (N, B, 4)
        self.body_names = list(fk.body_names)
        self.gen = torch.Generator(device=self.device).manual_seed(int(seed))

    def sample_frames(self, n: int) -> torch.Tensor:
        """``n`` frame indices drawn uniformly over all frames that have a predecessor and a successor."""
        k = torch.randint(0, self.valid.numel(), (n,), generator=self.gen, device=self.device)
        return self.valid[k]

    def offset(self, frames: torch.Tensor, k: int | torch.Tensor) -> torch.Tensor:
        """The frame ``k`` steps after ``frames``, clamped to the last frame of the same segment."""
        seg = self.frame_seg[frames]
        last = self.seg_start[seg] + self.seg_len[seg] - 1
        return torch.minimum(frames + k, last)

    def state(self, frames: torch.Tensor) -> dict:
        """Simulator reset state of ``frames``: root pose (.,7) xyz + xyzw, root velocity (.,6), hinges, rates."""
        return {"root_pose": torch.cat([self.root_pos[frames], self.root_quat[frames]], -1),
                "root_vel": self.root_vel[frames], "joint_q": self.joint_q[frames], "joint_qd": self.joint_qd[frames]}

    def bodies(self, frames: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """World body positions (., B, 3) and quaternions (., B, 4) of ``frames``."""
        return self.body_pos[frames], self.body_quat[frames]
