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
  hand-body x {object, table} pairs, object x {table, floor}, and the net force on every humanoid body.
* NaN guard: after each policy step a world whose joint state is non-finite or faster than
  ``cfg.sim.max_joint_speed`` is put back to its last reset state (MuJoCo warm-start cleared for
  that world only) and counted; other worlds are untouched, so NaN never reaches the caller.
  ``last_reset_by_guard`` (W,) tells the env which episodes to terminate. With ``incident_dir`` (or
  ``FBG_NAN_INCIDENTS``) each incident's worlds are saved to a small ``.npz`` for
  ``nan_guard.replay_incident``.
* On CUDA the substep loop (+ sensor update) is captured once as a CUDA graph and replayed.
* Friction: elliptic cone with ``cfg.sim.impratio`` > 1 (friction constraints stiffer than the
  normal ones), so a grasped object does not creep out of a PD-closed hand (tests/sim/test_sim_grasp.py).
* Contact buffers: ``nconmax`` per world from the config, ``njmax`` at least ``sim.njmax_rows_per_contact`` (4) rows per contact
  (a pyramidal cone with condim 3 needs 4, the elliptic one 3) plus one limit row per DoF (0: njmax as given);
  MuJoCo's per-world overflow bitmask is accumulated on the device, and ``check_overflow()``
  warns and counts worlds that overflowed.

Parts (mixins, each a module): ``scene_contacts`` (contact buffer, sensors, overflow counters),
``scene_stepping`` (``step``, the CUDA graph), ``nan_guard`` (the guard, its incident files and their
replay), ``scene_reset`` (masked ``reset``, ``set_object_pinned``); this module builds the scene.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import torch

from ..log import configure_warp, get_logger
from .builder import build_model
from .nan_guard import NaNGuard
from .scene_contacts import SceneContacts
from .scene_reset import SceneResets, _quat_rotate
from .scene_stepping import SceneStepping

log = get_logger("sim.scene")


class Scene(SceneContacts, SceneStepping, NaNGuard, SceneResets):
    """The scene: built here (model, solver, torch views, defaults); its parts are mixins of their own modules:
    ``scene_contacts`` (sensors, overflow), ``scene_stepping`` (step, CUDA graph), ``nan_guard`` (guard, incidents),
    ``scene_reset`` (masked resets, pinning)."""

    def __init__(self, cfg, humanoid_dir, object_dir, num_worlds: int, device: str = "cpu",
                 hand_only: bool = False, use_graph: Optional[bool] = None, incident_dir=None):
        import newton
        import warp as wp

        configure_warp()                 # warp's per-module load lines only with FBG_DEBUG=1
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
        self.njmax = max(int(cfg.sim.njmax), int(cfg.sim.njmax_rows_per_contact) * self.nconmax + self.D)
        with wp.ScopedDevice(self.wp_device):
            self.solver = newton.solvers.SolverMuJoCo(
                m, njmax=self.njmax, nconmax=self.nconmax, iterations=cfg.sim.solver_iterations,
                ls_iterations=cfg.sim.ls_iterations, cone=cfg.sim.cone, impratio=cfg.sim.impratio,
                tolerance=cfg.sim.tolerance, ls_tolerance=cfg.sim.ls_tolerance,
                integrator=cfg.sim.integrator,
                enable_multiccd=cfg.sim.enable_multiccd)
            self.state_0, self.state_1 = m.state(), m.state()
            self.control = m.control()
            self._build_contacts(m, info, W)
        self._overflow_setup()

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
        self._contact_views(W, info, t)

        # defaults and the per-world snapshot the NaN guard restores
        self.default_q = t(m.joint_q).view(W, self.C).clone()
        self.default_qd = torch.zeros(W, self.D, device=dev)
        self.default_table_X = self.joint_X_p[:, info.table_joint].clone()
        self.snap_q = self.default_q.clone()
        self.snap_qd = self.default_qd.clone()
        self._nan_count = torch.zeros((), dtype=torch.int64, device=dev)
        self._guard_setup(incident_dir)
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

    # ------------------------------------------------------------------------------------------
    def state(self) -> dict:
        """Torch tensors (views or fresh copies; treat as read-only), leading dim W.

        root_pos (W,3), root_quat (W,4), root_lin_vel/root_ang_vel (W,3) [COM velocity, world];
        joint_q/joint_qd (W,A); body_pos (W,B,3), body_quat (W,B,4), body_lin_vel/body_ang_vel
        (W,B,3); object_pos/quat/lin_vel/ang_vel; table_pos/table_quat (top centre);
        contact_body (W,B,3) net contact force on every humanoid body; contact_hand_object,
        contact_hand_table (W,H,3) per right-hand body; contact_object_table (W,3) force on the
        object from the table, contact_object_floor (W,3) from the floor; contact_object,
        contact_table (W,3) net; reset_by_guard (W,).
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
            "contact_object_table": self.f_o_pair[:, 0, self.col_o_table],
            "contact_object_floor": self.f_o_pair[:, 0, self.col_o_floor],
            "contact_object": self.f_o_total[:, 0], "contact_table": self.f_o_total[:, 1],
            "reset_by_guard": self.last_reset_by_guard.clone(),
        }
