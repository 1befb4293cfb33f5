"""The NaN guard of the batched ``Scene`` (a part of it, see ``scene.py``), and the replay of its incidents.

After each policy step a world whose joint state is non-finite or faster than ``cfg.sim.max_joint_speed`` is
put back to its last reset state (MuJoCo's warm start cleared for that world only) and counted; other worlds are
untouched, so NaN never reaches the caller; ``last_reset_by_guard`` (W,) tells the env which episodes end.

Incidents: with ``scene.incident_dir`` set (``Scene(..., incident_dir=...)`` or the environment variable
``FBG_NAN_INCIDENTS``; off by default, since on CUDA it costs a host sync per step), every step in which the
guard resets worlds writes ``<incident_dir>/nan_step<step>_<n>.npz`` with, for those worlds only, the state
before the step (joint q/qd, the reset snapshot, the table placement), the step's actions, and the bad state
after it. ``replay_incident(scene, path)`` puts a scene built like the original (same config, humanoid and
objects) back into that state and steps it with the same actions.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

import numpy as np
import torch

from ..log import get_logger

log = get_logger("sim.scene")
INCIDENT_ENV = "FBG_NAN_INCIDENTS"


class NaNGuard:
    """``Scene``'s NaN guard and incident recorder (a mixin: the state lives on the scene)."""

    incident_dir: Optional[Path] = None

    def _guard_setup(self, incident_dir) -> None:
        d = incident_dir if incident_dir is not None else os.environ.get(INCIDENT_ENV) or None
        self.incident_dir = Path(d) if d is not None else None
        self._incidents = 0
        self._pre_step: Optional[tuple] = None

    def _remember_pre_step(self, actions: torch.Tensor) -> None:
        """Keep the state the step starts from (only while incidents are recorded)."""
        if self.incident_dir is not None:
            self._pre_step = (self.jq.clone(), self.jqd.clone(), actions.clone())

    @property
    def nan_count(self) -> int:
        """Worlds reset by the NaN guard since construction (syncs the device)."""
        return int(self._nan_count.item())

    def _nan_guard(self):
        q, qd = self.jq, self.jqd
        bad = ~(torch.isfinite(q).all(1) & torch.isfinite(qd).all(1))
        bad |= ~(qd.abs().amax(1) <= self.cfg.sim.max_joint_speed)
        self.last_reset_by_guard.copy_(bad)   # in place: a tensor made under inference_mode would break a later reset
        if not self.device.type == "cuda" and not bool(bad.any()):
            return
        if self.incident_dir is not None and bool(bad.any()):
            self._save_incident(bad)
        self._nan_count += bad.sum()
        q.copy_(torch.where(bad[:, None], self.snap_q, q))
        qd.copy_(torch.where(bad[:, None], self.snap_qd, qd))
        self.target_q.copy_(torch.where(bad[:, None], self.snap_q, self.target_q))
        for f in (self.f_h_total, self.f_h_pair, self.f_o_total, self.f_o_pair):   # where, not mul: NaN * 0
            f.copy_(torch.where(bad.view(-1, *([1] * (f.dim() - 1))), torch.zeros((), device=f.device), f))
        self._solver_reset(bad)
        self._fk(bad)

    def _save_incident(self, bad: torch.Tensor) -> Path:
        """Write the npz of this step's reset worlds (before the guard restores them)."""
        w = bad.nonzero().squeeze(1)
        if self._pre_step is None:
            raise RuntimeError("NaN guard: no pre-step state kept (incident_dir was set between steps)")
        pre_q, pre_qd, actions = (x[w].cpu().numpy() for x in self._pre_step)
        finite = torch.isfinite(self.jq[w]).all(1) & torch.isfinite(self.jqd[w]).all(1)
        self.incident_dir.mkdir(parents=True, exist_ok=True)
        path = self.incident_dir / f"nan_step{self.steps:06d}_{self._incidents:03d}.npz"
        np.savez_compressed(
            path, world=w.cpu().numpy(), step=self.steps, num_worlds=self.W, pinned=self.pinned,
            pre_joint_q=pre_q, pre_joint_qd=pre_qd, actions=actions,
            snap_q=self.snap_q[w].cpu().numpy(), snap_qd=self.snap_qd[w].cpu().numpy(),
            table_X=self.joint_X_p[w, self.info.table_joint].cpu().numpy(),
            post_joint_q=self.jq[w].cpu().numpy(), post_joint_qd=self.jqd[w].cpu().numpy(),
            reason=np.array(["speed" if f else "nonfinite" for f in finite.tolist()]),
            object_index=self.object_index[w].cpu().numpy(), object_names=np.array(self.object_names),
            max_joint_speed=float(self.cfg.sim.max_joint_speed), dof_names=np.array(self.dof_names))
        self._incidents += 1
        log.warning("NaN guard reset world(s) %s at step %d; state saved to %s (replay: "
                    "fullbody_grasp.sim.nan_guard.replay_incident)", w.tolist(), self.steps, path)
        return path


def replay_incident(scene, path) -> dict:
    """Put the incident's worlds of ``scene`` (built as the original: same config, humanoid, objects and world
    count) back into the state before the incident step and step all worlds once with its actions (the other
    worlds with zero actions). Returns {"worlds", "reset_by_guard" (per incident world), "reproduced" (all reset
    again), "joint_q", "joint_qd" (the state after the step, before the guard restored it: NaN where it went bad)}."""
    path = Path(path)
    d = np.load(path, allow_pickle=False)
    w = torch.as_tensor(d["world"], dtype=torch.long, device=scene.device)
    if int(d["num_worlds"]) != scene.W or list(d["dof_names"]) != scene.dof_names:
        raise ValueError(f"{path}: recorded on {int(d['num_worlds'])} worlds with {len(d['dof_names'])} DoF; this scene "
                         f"has {scene.W} worlds and {scene.num_actions} DoF: build the scene as the original run did")
    if list(d["object_names"]) != scene.object_names:
        raise ValueError(f"{path}: objects {list(d['object_names'])}, the scene holds {scene.object_names}")
    if bool(d["pinned"]) != scene.pinned:
        scene.set_object_pinned(bool(d["pinned"]))
    mask = torch.zeros(scene.W, dtype=torch.bool, device=scene.device)
    mask[w] = True
    as_t = lambda k: torch.as_tensor(d[k], dtype=torch.float32, device=scene.device)  # noqa: E731
    scene.joint_X_p[w, scene.info.table_joint] = as_t("table_X")
    scene.snap_q[w], scene.snap_qd[w] = as_t("snap_q"), as_t("snap_qd")
    scene.jq[w], scene.jqd[w] = as_t("pre_joint_q"), as_t("pre_joint_qd")
    scene.target_q[w] = as_t("pre_joint_q")
    scene._solver_reset(mask)
    scene._fk(mask)
    actions = torch.zeros(scene.W, scene.num_actions, device=scene.device)
    actions[w] = as_t("actions")
    seen = {}
    guard = scene._nan_guard

    def spy():   # the state the guard sees, before it restores the worlds
        seen["q"], seen["qd"] = scene.jq[w].clone(), scene.jqd[w].clone()
        guard()

    scene._nan_guard = spy
    try:
        scene.step(actions)
    finally:
        del scene._nan_guard
    again = scene.last_reset_by_guard[w]
    return {"worlds": w.tolist(), "reset_by_guard": again.tolist(), "reproduced": bool(again.all()),
            "joint_q": seen["q"].cpu().numpy(), "joint_qd": seen["qd"].cpu().numpy()}
