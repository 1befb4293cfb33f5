"""Policy rollouts for evaluation (Sec. 5.2, supp. "Metric details") and their scoring.

Protocol: every test clip gets one world; the humanoid starts in the T-pose (all hinges 0, the
SMPL-X rest pose) standing on the floor at the clip's first root position and heading, the object
and the table where the clip has them at its first frame; the policy then follows the clip's
trajectory targets for as many policy steps as the clip has frames (30 Hz). Every step records
the simulator state; ``to_sequences`` turns the recorded states into SMPL-X parameters
(``humanoid.mapping``), Gaussian-smooths them (``eval.smoothing``; the unsmoothed copy is scored
too, Tab. 4) and builds the ``EvalSequence`` that ``score.score_sequence`` scores like every
other row of Tab. 1. Measured in the simulator: success (the contact sensor reports the object
touching the hand and touching neither the table nor the floor, for 0.5 s consecutive) and GD of the simulated humanoid's collision geometry (``gd_sim``).

The environment is anything with two methods (``EvalEnv``): ``reset_eval(starts) -> obs`` puts
the worlds in the start states, ``step_eval(actions) -> obs`` advances one policy step without
auto-reset; both expose ``scene`` (a ``sim.Scene``) whose ``state()`` is recorded. The policy is
a callable ``obs -> actions``. ``SceneEvalEnv`` is that environment on a bare ``sim.Scene``
(actions = the scene's residual joint actions, obs = ``scene.state()``): the evaluation of
kinematic holds and the tests use it; the HOI policy's adapter (``stages/evaluate.py``) wraps the
hand-object environment the same way.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Protocol

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from . import metrics as M
from .hold import _dof_order, hold_actions, object_lowest_z
from .score import EvalSequence
from .sequence import eval_sequence, smplx_forward
from .smoothing import smooth_smplx_params
from ..humanoid.render import geom_mesh
from ..sim.grasp_rig import creep_stats

# the start state lives in tasks.start_state (training resets call the same function, issue 24)
from ..tasks.start_state import Y_UP_TO_Z_UP, tpose_start_state, upright_heading  # noqa: E402,F401


@dataclass
class EvalStart:
    """The initial state of one evaluation world (Newton's x, y, z, qx, qy, qz, qw poses)."""
    clip: object                 # data.preprocess_io.Clip at the policy rate
    root_pose: np.ndarray        # (7,)
    object_pose: np.ndarray      # (7,) object mesh frame
    table_pose: np.ndarray       # (7,) table top centre
    n_steps: int                 # policy steps (= clip frames - 1)


class EvalEnv(Protocol):
    scene: object

    def reset_eval(self, starts: list) -> object: ...

    def step_eval(self, actions: torch.Tensor) -> object: ...


def tpose_start(clip, model, mapping, table_top_local, ground_z: float = 0.0) -> EvalStart:
    """The T-pose at the clip's first root position and heading, lowest vertex on the floor
    (``tasks.start_state.tpose_start_state``, the function training's T-pose resets use)."""
    st = tpose_start_state(clip, model, mapping, table_top_local, ground_z)
    return EvalStart(clip, st["root_pose"], st["object_pose"], st["table_pose"], st["n_steps"])


class SceneEvalEnv:
    """``EvalEnv`` on a bare ``sim.Scene``: actions are the scene's residual joint actions."""

    def __init__(self, scene):
        self.scene = scene

    def reset_eval(self, starts: list) -> dict:
        t = lambda a: torch.as_tensor(np.stack(a), dtype=torch.float32, device=self.scene.device)  # noqa: E731
        self.scene.reset(root_pose=t([s.root_pose for s in starts]),
                         joint_q=torch.zeros(len(starts), self.scene.num_actions, device=self.scene.device),
                         object_pose=t([s.object_pose for s in starts]), table_pose=t([s.table_pose for s in starts]))
        return self.scene.state()

    def step_eval(self, actions: torch.Tensor) -> dict:
        self.scene.step(actions)
        return self.scene.state()


def hold_tpose_policy(scene) -> Callable:
    """A policy that holds the T-pose with PD (targets = 0): the stand-in where no trained
    policy is given (tests; ``evaluate --policy tpose``), never reported as ours."""
    zero = torch.zeros(scene.W, scene.num_actions, device=scene.device)
    return lambda obs: hold_actions(zero, scene.state()["joint_q"], scene.limit_centre, scene.is_hand, scene.k_s)


RECORD_KEYS = ("root_pos", "root_quat", "joint_q", "body_pos", "body_quat", "object_pos", "object_quat",
               "table_pos", "table_quat")


def _record(scene) -> dict:
    s = scene.state()
    out = {k: s[k].detach().cpu().numpy().astype(np.float32).copy() for k in RECORD_KEYS}
    out["hand_contact"] = (s["contact_hand_object"].norm(dim=-1) > 0).any(dim=1).cpu().numpy()
    out["hand_object_force"] = s["contact_hand_object"].detach().cpu().numpy().astype(np.float32).copy()  # (W,H,3)
    # the object on the table or on the floor (contact sensor; eval.metrics.held_from_contacts)
    out["support_contact"] = ((s["contact_object_table"].norm(dim=-1) > 0)
                              | (s["contact_object_floor"].norm(dim=-1) > 0)).cpu().numpy()
    return out


def rollout(env, policy: Callable, starts: list) -> dict:
    """Run every world for the longest start's ``n_steps``; returns {key: (W, T, ...)} with
    T = n_steps + 1 states (the start first) plus ``n_frames`` (W,) each world's own length."""
    if len(starts) != env.scene.W:
        raise ValueError(f"{len(starts)} starts for a scene of {env.scene.W} worlds")
    obs = env.reset_eval(starts)
    recs = [_record(env.scene)]
    n_frames = np.array([s.n_steps + 1 for s in starts])
    with torch.no_grad():
        for t in range(1, int(n_frames.max())):
            obs = env.step_eval(policy(obs))
            recs.append(_record(env.scene))
            done = getattr(env, "done_mask", None)    # terminated and auto-reset: frame t is a new episode
            if done is not None:
                d = done.detach().cpu().numpy().astype(bool)
                n_frames = np.where(d & (n_frames > t), t, n_frames)
    out = {k: np.stack([r[k] for r in recs], axis=1) for k in recs[0]}
    out["n_frames"] = n_frames
    out["nan_resets"] = np.int64(env.scene.nan_count)
    sc = env.scene   # contact/constraint buffer overflow per world over the rollout (never silent)
    out["contact_overflow"] = ((sc.overflow_t & ~sc._accuracy_bits) != 0).cpu().numpy()
    return out


def geometry_points(summary: dict, humanoid_dir: Path) -> list:
    """Per humanoid body (summary order) the vertices of its collision geometry in the body frame."""
    return [np.asarray(geom_mesh(b, Path(humanoid_dir) / "meshes").vertices, float) for b in summary["bodies"]]


def sim_lowest_z(body_pos: np.ndarray, body_quat: np.ndarray, points: list, body_rows: list) -> np.ndarray:
    """(T,) lowest point of the simulated humanoid's collision geometry; ``body_rows[i]`` is the
    row in ``body_pos`` (T, B, 3) of summary body i."""
    low = np.full(body_pos.shape[0], np.inf)
    for pts, r in zip(points, body_rows):
        R = Rotation.from_quat(body_quat[:, r].astype(float)).as_matrix()        # (T,3,3), x y z w
        z = np.einsum("tj,nj->tn", R[:, 2], pts) + body_pos[:, r, 2:3]
        low = np.minimum(low, z.min(axis=1))
    return low


def table_footprint(table_pos: np.ndarray, table_quat: np.ndarray, extents) -> dict:
    """{xmin, xmax, ymin, ymax, top} of the table box (its xy footprint as an axis-aligned box
    around the rotated corners; the top face height) from the table-top pose."""
    hx, hy = 0.5 * float(extents[0]), 0.5 * float(extents[1])
    corners = Rotation.from_quat(np.asarray(table_quat, float)).apply([[sx * hx, sy * hy, 0.0]
                                                                       for sx in (-1, 1) for sy in (-1, 1)])
    xy = corners[:, :2] + np.asarray(table_pos, float)[:2]
    return {"xmin": xy[:, 0].min(), "xmax": xy[:, 0].max(), "ymin": xy[:, 1].min(), "ymax": xy[:, 1].max(),
            "top": float(table_pos[2])}


def sim_success(rec: dict, w: int, ev, fps: float) -> tuple[bool, np.ndarray]:
    """Success of world ``w``: the object held for ``ev.success_hold_seconds`` consecutive policy
    steps, held = the contact sensor reports hand-object contact and no object-table or
    object-floor contact (``metrics.held_from_contacts``); returns (success, held (T,))."""
    n = int(rec["n_frames"][w])
    held = M.held_from_contacts(rec["hand_contact"][w, :n], rec["support_contact"][w, :n])
    return bool(M.grasp_success(held, fps, ev.success_hold_seconds)), held


def to_sequences(rec: dict, starts: list, mapping, scene_dof_names: list, model, hand, object_mesh: tuple,
                 object_vertices_sim: np.ndarray, table_extents, ev, fps: float, geometry: Optional[tuple] = None,
                 smooth: bool = True, params_out: Optional[list] = None,
                 wrist_row: Optional[int] = None) -> tuple[list, list]:
    """The ``EvalSequence`` of each world (smoothed when ``smooth``) and its SMPL-X joints
    (T, 55, 3) for figures; ``params_out``, when given, receives each world's SMPL-X parameters
    (the dict that was scored) for the exports (``report.export``). ``geometry`` = (points per summary body, row of each in body_pos)
    for ``gd_sim``; ``object_mesh`` = full-resolution (vertices, faces) for the metrics,
    ``object_vertices_sim`` the simulated object's mesh for the success test. ``wrist_row``: the
    simulated right wrist's row in ``body_pos``; TTR is then measured on the simulated wrist (as the
    paper does), not on the (smoothed) SMPL-X joint, so smoothing cannot move a wrist into a target."""
    order = _dof_order(scene_dof_names, mapping.joint_names)
    seqs, joints = [], []
    for w, st in enumerate(starts):
        n = int(rec["n_frames"][w])
        hinges = np.zeros((n, mapping.n_hinges))
        hinges[:, order] = rec["joint_q"][w, :n]
        qpos = np.concatenate([rec["root_pos"][w, :n], rec["root_quat"][w, :n], hinges], axis=1)
        params = mapping.qpos_to_smplx(qpos, quat_order="xyzw")
        if smooth:
            params = smooth_smplx_params(params, ev.smoothing_sigma_frames)
        if params_out is not None:
            params_out.append(params)
        ok, _ = sim_success(rec, w, ev, fps)
        low = None if geometry is None else sim_lowest_z(rec["body_pos"][w, :n], rec["body_quat"][w, :n], *geometry)
        c = st.clip
        tf = np.asarray(c.target_frames)   # all targets: those due after a cut-off end count as failed
        keep = np.ones(len(tf), bool)
        seq = eval_sequence(c.name, model, params, hand, c.object_name, *object_mesh,
                            rec["object_pos"][w, :n].astype(float),
                            Rotation.from_quat(rec["object_quat"][w, :n].astype(float)).as_rotvec(), fps,
                            success={"approaching": ok, "manipulation": ok}, sim_lowest_z=low,
                            targets=np.asarray(c.wrist_target_pos)[keep] if keep.any() else None,
                            target_frames=tf[keep] if keep.any() else None,
                            **({"wrist": rec["body_pos"][w, :n, wrist_row].astype(float)} if wrist_row is not None else {}))
        seqs.append(seq)
        joints.append(smplx_forward(model, params)[1][:, :55].astype(np.float32) if smooth else None)
    return seqs, joints


def in_hand_creep(rec: dict, w: int, held: np.ndarray, wrist_row: int, fps: float, min_s: float = 1.0):
    """Creep of a held object in world ``w`` (issue 24): the least-squares slope (mm/s) of the
    object's displacement in the simulated wrist's frame over the longest run of held frames
    (``held`` from ``sim_success``), from the run's first frame; None when no run lasts ``min_s``.
    A firm grasp has ~0; the grasp rig measures the same quantity (``sim.grasp_rig.creep_stats``)."""

    h = np.asarray(held, bool)
    best, cur, start, best_start = 0, 0, 0, 0
    for t, v in enumerate(h):
        cur = cur + 1 if v else 0
        if cur == 1:
            start = t
        if cur > best:
            best, best_start = cur, start
    if best < max(int(round(min_s * fps)), 3):
        return None
    sl = slice(best_start, best_start + best)
    R = Rotation.from_quat(rec["body_quat"][w, sl, wrist_row].astype(float))
    local = R.inv().apply(rec["object_pos"][w, sl].astype(float) - rec["body_pos"][w, sl, wrist_row].astype(float))
    disp = np.linalg.norm(local[1:] - local[0], axis=1)
    return creep_stats(disp, 1.0 / fps, settle_s=0.0)["creep_rate_mm_s"]
