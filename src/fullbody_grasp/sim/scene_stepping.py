"""Stepping of the batched ``Scene`` (a part of it, see ``scene.py``): one policy step = PD targets from the
residual actions, then ``sim_hz / policy_hz`` MuJoCo substeps and the sensor update; on CUDA the substep loop is
captured once as a CUDA graph and replayed; warp runs on torch's current stream (no host sync).
"""
from __future__ import annotations

import torch

from ..log import get_logger
from . import pd

log = get_logger("sim.scene")


class SceneStepping:
    """``Scene.step`` and its CUDA graph (a mixin: the state lives on the scene)."""

    def _substeps(self):
        import warp as wp

        s0, s1 = self.state_0, self.state_1
        for k in range(self.substeps):
            last = k == self.substeps - 1
            obs = self.obs_last if last else self.obs_mid
            self.solver.step(s0, s1, self.control, self.contacts, self.dt, observables=obs)
            wp.launch(self._acc, dim=self.W, inputs=[obs.overflow, self.overflow_acc], device=self.wp_device)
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

    def step(self, actions: torch.Tensor) -> None:
        """One policy step: PD targets from residual ``actions`` (W, A), then the physics substeps."""
        import warp as wp

        if actions.shape != (self.W, self.num_actions):
            raise ValueError(f"actions must be ({self.W}, {self.num_actions}), got {tuple(actions.shape)}")
        a = actions.to(self.device, torch.float32)
        self._remember_pre_step(a)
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
