"""The batched Newton scene: humanoid + table + object in N worlds, torch in and out.

    scene = Scene(cfg, humanoid_dir, object_dir, num_worlds, device="cpu", hand_only=False)
    # object_dir: one object folder, or a list (a different object per block of worlds:
    # scene.object_index, scene.object_mass_w, scene.object_names)
    scene.reset(mask=None, root_pose=None, joint_q=None, joint_qd=None, object_pose=None,
                table_pose=None, root_vel=None, object_vel=None)
    scene.step(actions)          # one policy step = sim_hz / policy_hz physics substeps
    s = scene.state()            # dict of torch tensors, leading dim = worlds (see ``state``)
    scene.set_object_pinned(True)        # HOI stage 1: object kinematic (held where it is)
    scene.nan_count, scene.last_reset_by_guard, scene.overflow_count

Shapes: ``W`` worlds, ``A`` actuated DoF (3 per body joint, order = ``scene.dof_names``), ``B``
humanoid bodies (order = ``scene.body_names``), ``H`` right-hand bodies (``scene.hand_body_names``).
Poses are ``(x, y, z, qx, qy, qz, qw)`` in the world frame (Newton's quaternion order, z up).
``root_pose`` (W, 7), ``joint_q``/``joint_qd``/``actions`` (W, A), ``object_pose`` (W, 7) of the
object's mesh frame, ``table_pose`` (W, 7) of the table *top centre*; ``root_vel``/``object_vel``
(W, 6) = (linear, angular) world frame. Inputs for ``reset`` may be (W, ...) or (M, ...) with M =
number of masked worlds; ``mask`` is a bool (W,) tensor (None = all worlds).

Physics choices:
* ``SolverMuJoCo`` (mujoco_warp) on the warp CPU device or CUDA, same code: implicit-in-velocity
  integration keeps stiff PD stable at 120 Hz (NOTES.md: Featherstone/semi-implicit went NaN).
* Actions are residuals (``pd.py``): the PD targets are set once per policy step and held over
  the substeps; MuJoCo's position actuators apply tau = kp (theta_hat - theta) - kd theta_dot.
* Contact forces come from ``SensorContact`` on the last substep (the state the policy sees):
  hand-body x {object, table} pairs, object-table, and the net force on every humanoid body.
* NaN guard: after each policy step a world whose joint state is non-finite or faster than
  ``cfg.sim.max_joint_speed`` is put back to its last reset state (MuJoCo warm-start cleared for
  that world only) and counted; other worlds are untouched, so NaN never reaches the caller.
  ``last_reset_by_guard`` (W,) tells the env which episodes to terminate.
* On CUDA the substep loop (+ sensor update) is captured once as a CUDA graph and replayed.
* Friction: elliptic cone with ``cfg.sim.impratio`` > 1 (friction constraints stiffer than the
  normal ones), so a grasped object does not creep out of a PD-closed hand (tests/test_sim_grasp.py).
* Contact buffers: ``nconmax`` per world from the config, ``njmax`` at least 4 rows per contact
  (a pyramidal cone with condim 3 needs 4, the elliptic one 3) plus one limit row per DoF;
  MuJoCo's per-world overflow bitmask is accumulated on the device, and ``check_overflow()``
  warns and counts worlds that overflowed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import torch

from ..log import get_logger
from . import pd
from .builder import build_model

log = get_logger("sim.scene")


def _accumulate_kernel():
    import warp as wp

    @wp.kernel
    def acc(src: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.int32)):
        i = wp.tid()
        dst[i] = dst[i] | src[i]

    return acc


_ACC = None


class Scene:
    def __init__(self, cfg, humanoid_dir, object_dir, num_worlds: int, device: str = "cpu",
                 hand_only: bool = False, use_graph: Optional[bool] = None):
        import newton
        import warp as wp
        from newton.sensors import SensorContact

        global _ACC
        wp.config.quiet = True
        self.cfg, self.W, self.hand_only = cfg, int(num_worlds), hand_only
        if cfg.sim.sim_hz % cfg.sim.policy_hz:
            raise ValueError(f"cfg.sim.sim_hz={cfg.sim.sim_hz} must be a multiple of policy_hz={cfg.sim.policy_hz}")
        self.substeps = cfg.sim.sim_hz // cfg.sim.policy_hz
        self.dt = 1.0 / cfg.sim.sim_hz
        self.wp_device = wp.get_device(device)
        self.device = torch.device("cuda", self.wp_device.ordinal) if self.wp_device.is_cuda else torch.device("cpu")
        self.model, self.info, self.counts = build_model(cfg, humanoid_dir, object_dir, self.W, device, hand_only)
        m, info, W = self.model, self.info, self.W
        self.B_local = self.counts["bodies"]
        self.C, self.D = self.counts["coords"], self.counts["dofs"]

        n_act = len(info.act_dof_names)
        self.nconmax = int(cfg.sim.nconmax)
        self.njmax = max(int(cfg.sim.njmax), 4 * self.nconmax + self.D)
        with wp.ScopedDevice(self.wp_device):
            self.solver = newton.solvers.SolverMuJoCo(
                m, njmax=self.njmax, nconmax=self.nconmax, iterations=cfg.sim.solver_iterations,
                ls_iterations=cfg.sim.ls_iterations, cone=cfg.sim.cone, impratio=cfg.sim.impratio,
                tolerance=cfg.sim.tolerance, ls_tolerance=cfg.sim.ls_tolerance,
                integrator=cfg.sim.integrator,
                enable_multiccd=cfg.sim.enable_multiccd)
            self.state_0, self.state_1 = m.state(), m.state()
            self.control = m.control()
            # the pipeline only provides the Contacts buffer SensorContact reads (MuJoCo computes the
            # contacts): its triangle-pair buffers are never used, and sized automatically they took
            # 4.1 GB at 4096 worlds on an H200 (61M pairs); 1e6 is newton's minimum (67 MB)
            self.pipeline = newton.CollisionPipeline(m, rigid_contact_max=self.solver.get_max_contact_count(),
                                                     soft_contact_max=0, max_triangle_pairs=1_000_000)
            self.contacts = self.pipeline.contacts()
            glob = lambda local: [w * self.B_local + b for w in range(W) for b in local]  # noqa: E731
            self.sensor_h = SensorContact(m, sensing_bodies=glob(info.humanoid_bodies),
                                          counterpart_bodies=glob([info.table_body, info.object_body]),
                                          request_contact_attributes=False)
            self.sensor_o = SensorContact(m, sensing_bodies=glob([info.object_body, info.table_body]),
                                          counterpart_bodies=glob([info.table_body]),
                                          request_contact_attributes=False)
            kinds = set(self.sensor_h.solver_observable_kinds) | {self.solver.ObservableKind.OVERFLOW}
            self.obs_last = self.solver.observables(kinds, contacts=self.contacts)
            self.obs_mid = self.solver.observables({self.solver.ObservableKind.OVERFLOW})
            self.overflow_acc = wp.zeros(W, dtype=wp.int32)
        # MuJoCo Warp's overflow bits: buffer overflows (contacts/constraints dropped) vs solver
        # accuracy limits (iteration caps reached); only the former are errors. The latter are
        # counted, not printed (printing is a compile-time flag of the kernels).
        import mujoco_warp as mjw

        OT = mjw.OverflowType
        self._accuracy_bits = int(OT.ITERATIONS | OT.LS_ITERATIONS | OT.CCD | OT.EPA_HORIZON)
        self.solver.mjw_model.opt.warn_overflow = int(self.solver.mjw_model.opt.warn_overflow) & ~self._accuracy_bits
        if _ACC is None:
            _ACC = _accumulate_kernel()

        # --- per-world torch views (zero-copy) -------------------------------------------------
        t = wp.to_torch
        self.jq = t(self.state_0.joint_q).view(W, self.C)
        self.jqd = t(self.state_0.joint_qd).view(W, self.D)
        self.body_q = t(self.state_0.body_q).view(W, self.B_local, 7)
        self.body_qd = t(self.state_0.body_qd).view(W, self.B_local, 6)
        self.target_q = t(self.control.joint_target_q).view(W, self.C)
        self.joint_X_p = t(m.joint_X_p).view(W, self.counts["joints"], 7)
        qs = m.joint_q_start.numpy()
        ds = m.joint_qd_start.numpy()
        jt = m.joint_type.numpy()
        act_q, act_d = [], []
        for j in info.humanoid_joints:
            if int(jt[j]) == int(newton.JointType.FREE):
                continue
            act_q += list(range(qs[j], qs[j + 1]))
            act_d += list(range(ds[j], ds[j + 1]))
        assert len(act_q) == n_act and len(act_d) == n_act, "actuated coords must be hinges (1 coord per DoF)"
        dev = self.device
        self.act_q = torch.tensor(act_q, device=dev)
        self.act_d = torch.tensor(act_d, device=dev)
        self.root_q = int(qs[info.humanoid_joints[0]]) if info.floating else None
        self.obj_q, self.obj_d = int(qs[info.object_joint]), int(ds[info.object_joint])
        self.hum_b = torch.tensor(info.humanoid_bodies, device=dev)
        self.hand_rows = torch.tensor([info.humanoid_bodies.index(b) for b in info.hand_bodies], device=dev)
        lower = t(m.joint_limit_lower).view(W, self.D)[0, self.act_d]
        upper = t(m.joint_limit_upper).view(W, self.D)[0, self.act_d]
        self.limit_lower, self.limit_upper = lower.clone(), upper.clone()
        self.limit_centre = 0.5 * (lower + upper)
        self.is_hand = torch.tensor(info.act_is_hand, device=dev, dtype=torch.bool)
        ks_b, ks_h = cfg.humanoid.action_scale_body, cfg.humanoid.action_scale_hand
        self.k_s = torch.where(self.is_hand, torch.tensor(ks_h, device=dev), torch.tensor(ks_b, device=dev))
        self.kp = t(m.joint_target_ke).view(W, self.D)[0, self.act_d].clone()
        self.kd = t(m.joint_target_kd).view(W, self.D)[0, self.act_d].clone()
        # sensor columns
        cols = self.sensor_h.counterpart_indices[0]
        self.col_table = cols.index(info.table_body)
        self.col_object = cols.index(info.object_body)
        self.f_h_total = t(self.sensor_h.total_force).view(W, len(info.humanoid_bodies), 3)
        self.f_h_pair = t(self.sensor_h.force_matrix).view(W, len(info.humanoid_bodies), -1, 3)
        self.f_o_total = t(self.sensor_o.total_force).view(W, 2, 3)
        self.f_o_pair = t(self.sensor_o.force_matrix).view(W, 2, -1, 3)
        self.overflow_t = t(self.overflow_acc)

        # defaults and the per-world snapshot the NaN guard restores
        self.default_q = t(m.joint_q).view(W, self.C).clone()
        self.default_qd = torch.zeros(W, self.D, device=dev)
        self.default_table_X = self.joint_X_p[:, info.table_joint].clone()
        self.snap_q = self.default_q.clone()
        self.snap_qd = self.default_qd.clone()
        self._nan_count = torch.zeros((), dtype=torch.int64, device=dev)
        self.last_reset_by_guard = torch.zeros(W, dtype=torch.bool, device=dev)
        self._world_mask_wp = wp.zeros(W + 1, dtype=wp.bool, device=self.wp_device)
        self._world_mask_t = t(self._world_mask_wp)
        art_world = m.articulation_world.numpy()
        self._art_world = torch.tensor(art_world, device=dev, dtype=torch.long)
        self._art_mask_wp = wp.zeros(len(art_world), dtype=wp.bool, device=self.wp_device)
        self._art_mask_t = t(self._art_mask_wp)
        # several objects (build_model with a list of object folders): which one each world holds
        self.object_index = torch.tensor(info.object_of_world or [0] * W, dtype=torch.long, device=dev)
        self.object_mass_w = torch.tensor(info.object_masses or [info.object_mass] * W, dtype=torch.float32,
                                          device=dev)
        self.object_names = [Path(d).name for d in (info.object_dirs or [object_dir])]
        self.pinned = False
        self.steps = 0
        self.jq.copy_(self.default_q)
        self._fk(None)
        self.target_q.copy_(self.jq)

        self.use_graph = self.wp_device.is_cuda if use_graph is None else use_graph
        self.graph = None
        if self.use_graph:
            self._capture()
        wp.synchronize_device(self.wp_device)
        log.info("scene: %d worlds on %s, %d substeps of %.4f s, njmax %d, nconmax %d, graph %s",
                 W, device, self.substeps, self.dt, self.njmax, self.nconmax, self.graph is not None)

    # ------------------------------------------------------------------------------------------
    @property
    def num_actions(self) -> int:
        return int(self.act_q.numel())

    @property
    def dof_names(self) -> list:
        return list(self.info.act_dof_names)

    @property
    def body_names(self) -> list:
        return list(self.info.body_names)

    @property
    def mjcf(self) -> Path:
        """The MJCF the humanoid was built from (for a hand-only scene: the extracted hand, whose
        welded forearm anchor carries the wrist)."""
        return Path(self.info.mjcf)

    @property
    def hand_body_names(self) -> list:
        return [self.info.body_names[self.info.humanoid_bodies.index(b)] for b in self.info.hand_bodies]

    @property
    def object_mass(self) -> float:
        """The first object's mass (kg); ``object_mass_w`` (W,) holds each world's."""
        return self.info.object_mass

    @property
    def nan_count(self) -> int:
        """Worlds reset by the NaN guard since construction (syncs the device)."""
        return int(self._nan_count.item())

    @property
    def overflow_count(self) -> int:
        """Worlds whose contact/constraint buffers overflowed since the last clear (syncs)."""
        return int(((self.overflow_t & ~self._accuracy_bits) != 0).sum().item())

    @property
    def iteration_limit_count(self) -> int:
        """Worlds where a solver/line-search/CCD iteration cap was reached (accuracy, not an error)."""
        return int(((self.overflow_t & self._accuracy_bits) != 0).sum().item())

    def check_overflow(self, clear: bool = False) -> int:
        """Warn (and return the count) when any world dropped contacts or constraint rows."""
        n = self.overflow_count
        if n:
            bits = sorted(set((self.overflow_t[self.overflow_t != 0] & ~self._accuracy_bits).tolist()) - {0})
            log.warning("contact/constraint buffers overflowed in %d of %d worlds (MuJoCo Warp OverflowType "
                        "bits %s): raise sim.nconmax / sim.njmax", n, self.W, bits)
        if clear:
            self.overflow_t.zero_()
        return n

    # ------------------------------------------------------------------------------------------
    def _substeps(self):
        import warp as wp

        s0, s1 = self.state_0, self.state_1
        for k in range(self.substeps):
            last = k == self.substeps - 1
            obs = self.obs_last if last else self.obs_mid
            self.solver.step(s0, s1, self.control, self.contacts, self.dt, observables=obs)
            wp.launch(_ACC, dim=self.W, inputs=[obs.overflow, self.overflow_acc], device=self.wp_device)
            s0, s1 = s1, s0
        if s0 is not self.state_0:        # odd substep count: bring the result home
            self.state_0.assign(s0)
        self.sensor_h.update(self.state_0, self.contacts, observables=self.obs_last)
        self.sensor_o.update(self.state_0, self.contacts, observables=self.obs_last)

    def _capture(self):
        import warp as wp

        saved = [t.clone() for t in (self.jq, self.jqd, self.body_q, self.body_qd)]
        with wp.ScopedDevice(self.wp_device):
            self._substeps()            # compile + allocate outside the capture
            wp.synchronize_device(self.wp_device)
            try:
                # force_module_load=False: the warm-up above loaded every module the step uses; warp's
                # default would first compile every imported warp module (all of newton's, most
                # unused) for this device, serially: minutes of a cold start (issue 22)
                with wp.ScopedCapture(force_module_load=False) as cap:
                    self._substeps()
                self.graph = cap.graph
            except Exception as e:  # capture is an optimisation: fall back to plain launches
                log.warning("CUDA graph capture failed (%s); stepping without a graph", e)
                self.graph = None
        for dst, src in zip((self.jq, self.jqd, self.body_q, self.body_qd), saved):
            dst.copy_(src)
        self.overflow_t.zero_()
        self.solver.reset(self.state_0, flags=0)

    def _torch_stream(self):
        """Run warp launches on torch's current stream (CUDA), so torch writes and warp reads of
        the shared zero-copy arrays stay ordered without a host sync."""
        import contextlib

        import warp as wp

        if not self.wp_device.is_cuda:
            return contextlib.nullcontext()
        return wp.ScopedStream(wp.stream_from_torch(torch.cuda.current_stream(self.device)))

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
    def step(self, actions: torch.Tensor) -> None:
        """One policy step: PD targets from residual ``actions`` (W, A), then the physics substeps."""
        import warp as wp

        if actions.shape != (self.W, self.num_actions):
            raise ValueError(f"actions must be ({self.W}, {self.num_actions}), got {tuple(actions.shape)}")
        a = actions.to(self.device, torch.float32)
        theta = self.jq[:, self.act_q]
        self.target_q[:, self.act_q] = pd.theta_hat(theta, self.limit_centre, self.is_hand, self.k_s, a)
        if self.pinned:   # the kinematic object holds the pose it was reset to
            self.jq[:, self.obj_q:self.obj_q + 7] = self.snap_q[:, self.obj_q:self.obj_q + 7]
            self.jqd[:, self.obj_d:self.obj_d + 6] = 0.0
        if self.graph is not None:
            ws = wp.get_stream(self.wp_device)
            ts = wp.stream_from_torch(torch.cuda.current_stream(self.device))
            ws.wait_stream(ts)
            wp.capture_launch(self.graph, stream=ws)
            ts.wait_stream(ws)
        else:
            with wp.ScopedDevice(self.wp_device), self._torch_stream():
                self._substeps()
        self.steps += 1
        self._nan_guard()

    def _nan_guard(self):
        q, qd = self.jq, self.jqd
        bad = ~(torch.isfinite(q).all(1) & torch.isfinite(qd).all(1))
        bad |= ~(qd.abs().amax(1) <= self.cfg.sim.max_joint_speed)
        self.last_reset_by_guard.copy_(bad)   # in place: a tensor made under inference_mode would break a later reset
        if not self.device.type == "cuda" and not bool(bad.any()):
            return
        self._nan_count += bad.sum()
        q.copy_(torch.where(bad[:, None], self.snap_q, q))
        qd.copy_(torch.where(bad[:, None], self.snap_qd, qd))
        self.target_q.copy_(torch.where(bad[:, None], self.snap_q, self.target_q))
        for f in (self.f_h_total, self.f_h_pair, self.f_o_total, self.f_o_pair):   # where, not mul: NaN * 0
            f.copy_(torch.where(bad.view(-1, *([1] * (f.dim() - 1))), torch.zeros((), device=f.device), f))
        self._solver_reset(bad)
        self._fk(bad)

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

    # ------------------------------------------------------------------------------------------
    def state(self) -> dict:
        """Torch tensors (views or fresh copies; treat as read-only), leading dim W.

        root_pos (W,3), root_quat (W,4), root_lin_vel/root_ang_vel (W,3) [COM velocity, world];
        joint_q/joint_qd (W,A); body_pos (W,B,3), body_quat (W,B,4), body_lin_vel/body_ang_vel
        (W,B,3); object_pos/quat/lin_vel/ang_vel; table_pos/table_quat (top centre);
        contact_body (W,B,3) net contact force on every humanoid body; contact_hand_object,
        contact_hand_table (W,H,3) per right-hand body; contact_object_table (W,3) force on the
        object from the table; contact_object, contact_table (W,3) net; reset_by_guard (W,).
        """
        bq, bqd = self.body_q, self.body_qd
        hb, ob = self.hum_b, self.info.object_body
        root = self.info.humanoid_bodies[0]
        tX = self.joint_X_p[:, self.info.table_joint]
        hz = self.info.table_half_extents[2]
        up = _quat_rotate(tX[:, 3:7], torch.tensor([0.0, 0.0, hz], device=self.device).expand(self.W, 3))
        return {
            "root_pos": bq[:, root, :3], "root_quat": bq[:, root, 3:7],
            "root_lin_vel": bqd[:, root, :3], "root_ang_vel": bqd[:, root, 3:6],
            "joint_q": self.jq[:, self.act_q], "joint_qd": self.jqd[:, self.act_d],
            "body_pos": bq[:, hb, :3], "body_quat": bq[:, hb, 3:7],
            "body_lin_vel": bqd[:, hb, :3], "body_ang_vel": bqd[:, hb, 3:6],
            "object_pos": bq[:, ob, :3], "object_quat": bq[:, ob, 3:7],
            "object_lin_vel": bqd[:, ob, :3], "object_ang_vel": bqd[:, ob, 3:6],
            "table_pos": tX[:, :3] + up, "table_quat": tX[:, 3:7],
            "contact_body": self.f_h_total,
            "contact_hand_object": self.f_h_pair[:, self.hand_rows, self.col_object],
            "contact_hand_table": self.f_h_pair[:, self.hand_rows, self.col_table],
            "contact_object_table": self.f_o_pair[:, 0, 0],
            "contact_object": self.f_o_total[:, 0], "contact_table": self.f_o_total[:, 1],
            "reset_by_guard": self.last_reset_by_guard.clone(),
        }


def _quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate v (N,3) by unit quaternions q (N,4) in (x, y, z, w) order."""
    u, w = q[:, :3], q[:, 3:4]
    return v + 2.0 * torch.cross(u, torch.cross(u, v, dim=1) + w * v, dim=1)
