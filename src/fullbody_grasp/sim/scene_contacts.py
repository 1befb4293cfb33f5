"""Contact sensing of the batched ``Scene`` (a part of it, see ``scene.py``): the collision pipeline's contact
buffer, the ``SensorContact`` pairs (hand bodies x {object, table}, object x {table, floor}, the net force on every
humanoid body) as zero-copy torch views, and MuJoCo Warp's per-world overflow bits, accumulated on the device.
"""
from __future__ import annotations

import numpy as np

from ..log import get_logger

log = get_logger("sim.scene")


def _accumulate_kernel():
    import warp as wp

    @wp.kernel
    def acc(src: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.int32)):
        i = wp.tid()
        dst[i] = dst[i] | src[i]

    return acc


_ACC = None


def accumulate_kernel():
    """The overflow-accumulating kernel (built once per process)."""
    global _ACC
    if _ACC is None:
        _ACC = _accumulate_kernel()
    return _ACC


class SceneContacts:
    """``Scene``'s contact sensors and overflow counters (a mixin: the state lives on the scene)."""

    def _build_contacts(self, m, info, W: int) -> None:
        """The contact buffer, both sensors, the observables and the overflow accumulator (inside the
        scene's ``wp.ScopedDevice``, after the solver)."""
        import newton
        import warp as wp
        from newton.sensors import SensorContact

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
        # object and table vs the floor (the global ground plane) and the table box: "dropped to the
        # table or the ground" is read from these contacts (eval.hold, eval.rollout.sim_success)
        shape_body = m.shape_body.numpy()
        table_bodies = set(glob([info.table_body]))
        self._floor_shape = int(np.flatnonzero(shape_body == -1)[0])
        table_shapes = [int(s) for s in np.flatnonzero(np.isin(shape_body, list(table_bodies)))]
        self.sensor_o = SensorContact(m, sensing_bodies=glob([info.object_body, info.table_body]),
                                      counterpart_shapes=[self._floor_shape] + table_shapes,
                                      request_contact_attributes=False)
        kinds = set(self.sensor_h.solver_observable_kinds) | {self.solver.ObservableKind.OVERFLOW}
        self.obs_last = self.solver.observables(kinds, contacts=self.contacts)
        self.obs_mid = self.solver.observables({self.solver.ObservableKind.OVERFLOW})
        self.overflow_acc = wp.zeros(W, dtype=wp.int32)

    def _overflow_setup(self) -> None:
        # MuJoCo Warp's overflow bits: buffer overflows (contacts/constraints dropped) vs solver
        # accuracy limits (iteration caps reached); only the former are errors. The latter are
        # counted, not printed (printing is a compile-time flag of the kernels).
        import mujoco_warp as mjw

        OT = mjw.OverflowType
        self._accuracy_bits = int(OT.ITERATIONS | OT.LS_ITERATIONS | OT.CCD | OT.EPA_HORIZON)
        self.solver.mjw_model.opt.warn_overflow = int(self.solver.mjw_model.opt.warn_overflow) & ~self._accuracy_bits
        self._acc = accumulate_kernel()

    def _contact_views(self, W: int, info, t) -> None:
        """Zero-copy torch views of the sensors' forces and the overflow accumulator."""
        cols = self.sensor_h.counterpart_indices[0]
        self.col_table = cols.index(info.table_body)
        self.col_object = cols.index(info.object_body)
        self.f_h_total = t(self.sensor_h.total_force).view(W, len(info.humanoid_bodies), 3)
        self.f_h_pair = t(self.sensor_h.force_matrix).view(W, len(info.humanoid_bodies), -1, 3)
        self.f_o_total = t(self.sensor_o.total_force).view(W, 2, 3)
        self.f_o_pair = t(self.sensor_o.force_matrix).view(W, 2, -1, 3)
        ocols = self.sensor_o.counterpart_indices[0]     # world 0's object row: [floor, table box]
        self.col_o_floor = ocols.index(self._floor_shape)
        self.col_o_table = 1 - self.col_o_floor
        self.overflow_t = t(self.overflow_acc)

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
