"""Seeded kinematic generator of GRAB-format approach - grasp - lift - move sequences.

Per sequence (world z up, floor z = 0, table top at ``table_height``, person walking towards +x):

1. **Walk**: the pelvis follows a quadratic Bezier path from a start 1-2 m from the final
   standing point, with a minimum-jerk speed profile; heading = path tangent, blended into the
   final heading. Gait in foot space, with stance phases: each ankle moves back under the hip at
   the pelvis speed for half a cycle (stance, on the floor) and swings forward, lifted
   ``foot_lift_m``, for the other half; hip and knee from a sagittal two-link IK, the ankle keeps
   the sole level; opposite arm swing. The phase advances one step (``2 L_leg sin A_hip``) per half
   cycle of pelvis travel; amplitudes scale with speed, so the gait fades as the person stops.
   Feet are planted (``plant_feet``): the root is moved so that the lowest
   foot vertex (the stance contact) does not slide and stands on the floor.
2. **Reach**: IK keyframes (pre-grasp 8 cm off the object, then the grasp) for spine, right
   collar, shoulder, elbow and wrist (gradient IK on the exact SMPL-X joint chain), slerped.
   Grasp: a side grasp (palm facing the object, thumb up) for objects taller than
   ``top_grasp_below_m``, else a top grasp (palm down, fingers across the short axis).
   The palm surface point is placed ``palm_gap_m`` from the object's surface.
3. **Close**: each finger curls about its flexion axis (bone x palm normal) in ``closure_steps``
   steps of the SMPL-X forward pass until one of its vertices is within ``touch_m`` of the object
   surface (object SDF), refined by bisection; fingers that never touch end fully curled.
4. **Lift + move**: wrist keyframes (lift, then an intent-dependent offset and a twist), IK,
   slerp; from the end of the closure the object is rigidly attached to the wrist (its pose is
   computed from the wrist's forward kinematics every frame).
5. **Contacts** from geometry: body vertices within ``contact_m`` of the object get label =
   (max-LBS-weight joint) + 1; object vertices within ``contact_m`` of a body vertex get the label
   of the nearest one (GRAB's convention).

Subjects: ``s1 .. s{N-1}`` and ``s10`` (the IMoS test subject), genders as GRAB's, betas drawn
from N(0, ``betas_std``); their template is the neutral model's shaped template
``v_template + shapedirs[:, :, :10] betas`` (so the preprocessing's subject-to-neutral
conversion has a real shape difference to remove).
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import torch
from scipy.spatial import cKDTree

from ..log import get_logger
from ..parallel import map_ordered
from . import kinematics as K
from .grab import GRAB_GENDERS, GrabSequence
from .objects import object_mesh, object_sdf, surface_points, table_mesh
from .grab import write_sequence
from .preprocess_refs import hand_contact_counts

log = get_logger("data.synthetic")

# SMPL-X joint ids (NOTES.md "SMPL-X model file")
PELVIS, L_HIP, R_HIP, SPINE1, L_KNEE, R_KNEE, SPINE2, L_ANKLE, R_ANKLE, SPINE3 = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
R_COLLAR, L_SHOULDER, R_SHOULDER, L_ELBOW, R_ELBOW, R_WRIST = 14, 16, 17, 18, 19, 21
R_FINGERS = {"index": (40, 41, 42), "middle": (43, 44, 45), "pinky": (46, 47, 48),
             "ring": (49, 50, 51), "thumb": (52, 53, 54)}
R_TIPS = {"thumb": 8079, "index": 7669, "middle": 7794, "ring": 7905, "pinky": 8022}
IK_JOINTS = (SPINE1, SPINE2, SPINE3, R_COLLAR, R_SHOULDER, R_ELBOW, R_WRIST)
Y_UP_TO_Z_UP = K.rot("x", np.pi / 2)          # model y-up, facing +z  ->  world z-up, facing -y


def subject_names(n: int) -> list[str]:
    """``s1 .. s{n-1}`` and ``s10`` (IMoS's test subject is the last)."""
    if not 2 <= n <= 10:
        raise ValueError(f"data.synthetic.n_subjects = {n}: must be 2..10 (GRAB has s1-s10; the last, s10, "
                         f"is the test subject)")
    return [f"s{i}" for i in range(1, n)] + ["s10"]


def _rng(seed: int, *keys) -> np.random.Generator:
    return np.random.default_rng([seed] + [zlib.crc32(str(k).encode()) for k in keys])


@dataclass
class Subject:
    name: str
    gender: str
    betas: np.ndarray       # (10,)
    vtemp: np.ndarray       # (V, 3) model frame (y up)
    J: np.ndarray           # (55, 3) rest joints of vtemp
    hand: dict              # palm point, flexion axes, vertex sets (model frame)


def make_subject(buf: dict, name: str, seed: int, betas_std: float) -> Subject:
    betas = _rng(seed, "subject", name).normal(0.0, betas_std, 10).astype(np.float32)
    vt = (buf["v_template"] + torch.einsum("vck,k->vc", buf["shapedirs"][:, :, :10],
                                           torch.as_tensor(betas))).numpy().astype(np.float32)
    J = (buf["J_regressor"] @ torch.as_tensor(vt)).numpy()
    return Subject(name, GRAB_GENDERS[name], betas, vt, J, _hand_geometry(buf, vt, J))


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _hand_geometry(buf: dict, vt: np.ndarray, J: np.ndarray) -> dict:
    """Rest-pose right-hand frame: finger direction f, palm normal n, thumb side t = f x n,
    the palm surface point (wrist-relative), per-finger flexion axes and vertex ids."""
    owner = buf["weights"].numpy().argmax(1)
    w = J[R_WRIST]
    f = _unit(J[43] - w)                                          # towards the middle finger
    n = _unit(np.cross(J[40] - w, J[46] - w))                     # palm normal (index x pinky)
    n = _unit(n - f * (n @ f))
    t = np.cross(f, n)
    pv = np.where(owner == R_WRIST)[0]
    along = (vt[pv] - w) @ f
    palm = pv[(along > 0.25 * along.max())]
    depth = (vt[palm] - w) @ n
    surface = palm[depth > np.quantile(depth, 0.8)]               # the palm-side skin
    axes, verts = {}, {}
    for name, (j1, j2, j3) in R_FINGERS.items():
        d = _unit(J[j2] - J[j1])
        towards = n if name != "thumb" else _unit(n + _unit(J[43] - J[j1]))
        axes[name] = _unit(np.cross(d, towards))
        verts[name] = np.where(np.isin(owner, (j1, j2, j3)))[0]
    hand_ids = np.where(np.isin(owner, [R_WRIST] + [j for c in R_FINGERS.values() for j in c]))[0]
    return {"f": f, "n": n, "t": t, "palm_point": vt[surface].mean(0) - w, "axes": axes, "verts": verts,
            "hand_ids": hand_ids}


# ------------------------------------------------------------------ the sequence generator
@dataclass
class SceneLayout:
    obj_pos: np.ndarray      # (3,) object origin on the table (world)
    obj_yaw: float
    table_pos: np.ndarray    # (3,) table top centre
    stand: np.ndarray        # (2,) final pelvis xy
    heading: float           # final yaw (0 = facing +x)
    start: np.ndarray        # (2,) start pelvis xy
    via: np.ndarray          # (2,) Bezier control point


def _plan(rng, sc, table_height: float, obj_v: np.ndarray) -> SceneLayout:
    tx = sc.table_size[0] / 2
    obj_yaw = float(rng.uniform(-sc.object_yaw_range, sc.object_yaw_range))
    Rz = K.rot("z", obj_yaw)
    vz = (obj_v @ Rz.T)[:, 2]
    edge_x = -tx
    y = float(rng.uniform(*sc.object_lateral_range))
    obj = np.array([edge_x + rng.uniform(*sc.object_inset_range), y, table_height - vz.min()])
    stand = np.array([edge_x - rng.uniform(*sc.stand_distance_range), y + rng.uniform(*sc.stand_lateral_range)])
    heading = float(rng.uniform(-sc.heading_range, sc.heading_range))
    dist = rng.uniform(*sc.walk_distance_range)
    ang = np.pi + heading + rng.uniform(-sc.approach_angle_range, sc.approach_angle_range)
    start = stand + dist * np.array([np.cos(ang), np.sin(ang)])
    mid = 0.5 * (start + stand)
    perp = np.array([-np.sin(ang), np.cos(ang)])
    via = mid + perp * rng.uniform(-0.25, 0.25) * dist
    return SceneLayout(obj, obj_yaw, np.array([0.0, 0.0, table_height]), stand, heading, start, via)


def _root_R(yaw):
    """Root rotation for a person facing world direction ``yaw`` (0 = +x): the model faces +z,
    y-up -> z-up turns that into -y, so add a quarter turn."""
    return K.rot("z", yaw + np.pi / 2) @ Y_UP_TO_Z_UP


def _walk(sc, scene: SceneLayout, subj: Subject, T: int, fps: float, t_stop: float):
    """Pelvis path, heading, and the walking body pose (T, 63); returns also the speed (T,)."""
    t = np.arange(T) / fps
    u = K.smoothstep(t / t_stop)
    P0, P1, P2 = scene.start, scene.via, scene.stand
    xy = ((1 - u) ** 2)[:, None] * P0 + (2 * (1 - u) * u)[:, None] * P1 + (u ** 2)[:, None] * P2
    d = np.gradient(xy, axis=0) * fps
    speed = np.linalg.norm(d, axis=1)
    tangent = np.unwrap(np.arctan2(d[:, 1], d[:, 0] + 1e-12))
    tangent[speed < 1e-3] = scene.heading
    blend = K.smoothstep((t - (t_stop - sc.turn_seconds)) / sc.turn_seconds)
    heading = (1 - blend) * tangent + blend * (scene.heading + np.round((tangent[-1] - scene.heading) / (2 * np.pi)) * 2 * np.pi)
    g = np.clip(speed / max(speed.max(), 1e-6), 0, 1)
    pose = np.zeros((T, 21, 3))
    Lt = float(np.linalg.norm(subj.J[L_KNEE] - subj.J[L_HIP]))
    Ls = float(np.linalg.norm(subj.J[L_ANKLE] - subj.J[L_KNEE]))
    # foot-space gait: step length 2 (Lt + Ls) sin A (scaled with the speed, floored so the gait
    # ends in a few steps), the phase advancing one step per half cycle of pelvis travel
    stride = 2 * (Lt + Ls) * np.sin(sc.hip_amplitude) * np.maximum(g, 0.15)
    phase = np.cumsum(speed / (2 * stride)) / fps
    H = (Lt + Ls) * np.cos(sc.hip_amplitude) - sc.bob_amplitude * g       # hip above the ankle
    for leg, (hip_j, knee_j, ankle_j) in enumerate(((L_HIP, L_KNEE, L_ANKLE), (R_HIP, R_KNEE, R_ANKLE))):
        psi = np.mod(phase + 0.5 * leg, 1.0)
        stance = psi < 0.5
        p = np.where(stance, psi / 0.5, (psi - 0.5) / 0.5)
        half = 0.5 * stride
        x = np.where(stance, half * (1 - 2 * p), -half * np.cos(np.pi * p))    # ankle ahead of the hip
        z = np.where(stance, 0.0, sc.foot_lift_m * g * np.sin(np.pi * p))       # swing foot lifted
        a, k = _leg_ik(x, H - z, Lt, Ls)
        pose[:, hip_j - 1, 0] = -a            # Rx(-a): thigh forward
        pose[:, knee_j - 1, 0] = k            # Rx(+k): knee flexed
        pose[:, ankle_j - 1, 0] = a - k       # sole level
    s = np.sin(2 * np.pi * phase)
    down = sc.arm_down_angle
    for j, side, swing in ((L_SHOULDER, -1, sc.arm_swing * g * s), (R_SHOULDER, 1, -sc.arm_swing * g * s)):
        Rs = K.rot("x", swing) @ K.rot("z", side * down)
        pose[:, j - 1] = _rotvec(Rs)
    pose[:, L_ELBOW - 1, 1] = -sc.elbow_rest
    pose[:, R_ELBOW - 1, 1] = sc.elbow_rest
    z = subj.J[PELVIS, 1] - subj.vtemp[:, 1].min() - sc.pelvis_drop     # replaced by plant_feet's floor contact
    pelvis = np.concatenate([xy, np.full((T, 1), z)], 1)
    return pelvis, heading, pose.reshape(T, 63)


def _leg_ik(x, h, Lt: float, Ls: float):
    """Sagittal two-link leg: thigh angle a (forward) and knee flexion k >= 0 that put the ankle
    ``x`` ahead of and ``h`` below the hip (thigh Lt, shank Ls; out of reach: the straight leg)."""
    d = np.clip(np.hypot(x, h), 1e-6, Lt + Ls - 1e-6)
    k = np.pi - np.arccos(np.clip((Lt ** 2 + Ls ** 2 - d ** 2) / (2 * Lt * Ls), -1, 1))
    a = np.arctan2(x, h) + np.arccos(np.clip((Lt ** 2 + d ** 2 - Ls ** 2) / (2 * Lt * d), -1, 1))
    return a, k


FOOT_JOINTS = (7, 8, 10, 11)      # SMPL-X left/right ankle, left/right foot


def plant_feet(buf, subj: Subject, global_orient: np.ndarray, body_pose: np.ndarray, transl: np.ndarray) -> np.ndarray:
    """Root translation (T, 3) under which the walk does not skate: the body's lowest foot vertex
    (the contact point the FS metric follows, ``eval.metrics.foot_skating``) stays where it is from
    each frame to the next, and stands on the floor (z = 0).

    The pose is unchanged, only the root moves: a pure translation moves every vertex alike, so
    cancelling the contact vertex's horizontal step exactly (``c[i+1] = c[i] - step_i``) leaves it
    at rest in the world while the legs swing (stance), and the body advances by what the stance
    leg sweeps. The gait of ``_walk`` sweeps one step per half cycle, so the planted path stays
    close to the planned one; the remaining offset is removed by one constant shift that puts the
    final frame (the standing point the reach was planned for) where the plan put it."""
    owner = buf["weights"].numpy().argmax(1)
    ids = np.where(np.isin(owner, FOOT_JOINTS))[0]
    T = len(transl)
    fp = np.zeros((T, 165))
    fp[:, :3], fp[:, 3:66] = global_orient, body_pose
    v = K.smplx_vertices_subset(buf, subj.vtemp, fp, ids) + transl[:, None]
    j = v[:, :, 2].argmin(1)
    t = np.arange(T - 1)
    step = v[t + 1, j[:-1], :2] - v[t, j[:-1], :2]
    c = np.zeros((T, 3))
    c[1:, :2] = -np.cumsum(step, axis=0)
    c[:, :2] -= c[-1, :2]
    c[:, 2] = -v[np.arange(T), j, 2]
    return transl + c


def _rotvec(R):
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_rotvec()


def _grasp_target(sc, subj: Subject, obj_v_world: np.ndarray, person_xy: np.ndarray):
    """World wrist rotation and wrist position of the grasp, and its approach direction."""
    h = subj.hand
    lo, hi = obj_v_world.min(0), obj_v_world.max(0)
    c = 0.5 * (lo + hi)
    height = hi[2] - lo[2]
    if height < sc.top_grasp_below_m:                       # top grasp: palm down, fingers across
        xy = obj_v_world[:, :2] - c[:2]
        evals, evecs = np.linalg.eigh(xy.T @ xy)
        minor = np.append(evecs[:, 0], 0.0)
        fwd = np.append(_unit(c[:2] - person_xy), 0.0)
        f_w = minor if minor @ (fwd + np.cross([0, 0, 1.0], fwd)) >= 0 else -minor   # fingers forward-left
        n_w = np.array([0, 0, -1.0])
        palm = np.array([c[0], c[1], hi[2] + sc.palm_gap_m])
        approach = n_w
    else:                                                   # side grasp: palm faces the object, thumb up
        to_obj = np.append(_unit(c[:2] - person_xy), 0.0)
        left = np.cross([0, 0, 1.0], to_obj)
        n_w = _unit(left * np.cos(sc.side_grasp_azimuth) + to_obj * np.sin(sc.side_grasp_azimuth))
        f_w = np.cross(n_w, [0, 0, 1.0])
        gz = c[2] + sc.grasp_height_fraction * height / 2
        band = np.abs(obj_v_world[:, 2] - gz) < 0.01
        reach = ((obj_v_world[band] - c) @ -n_w).max() if band.any() else ((obj_v_world - c) @ -n_w).max()
        palm = np.array([c[0], c[1], gz]) - n_w * (reach + sc.palm_gap_m)
        approach = n_w
    t_w = np.cross(f_w, n_w)
    R = np.stack([f_w, n_w, t_w], 1) @ np.stack([h["f"], h["n"], h["t"]], 1).T
    wrist = palm - R @ h["palm_point"]
    return R, wrist, approach


def _open_hand_vertices(buf: dict, subj: Subject, sc) -> np.ndarray:
    """Wrist-relative rest-frame vertices of the hand's pre-grasp shape (every closure 0: the four
    fingers straight, the thumb opened by ``thumb_open``), body otherwise in the rest pose."""
    fp = np.zeros((1, 165))
    fp[0, 120:165] = _finger_pose(subj, {n: 0.0 for n in R_FINGERS}, sc)
    v = K.smplx_vertices(buf, subj.vtemp, fp)[0]
    return v[subj.hand["hand_ids"]] - subj.J[R_WRIST]


def _clear_open_hand(subj: Subject, rest: np.ndarray, R_w, wrist, approach, sdf_world, gap: float, iters: int = 4):
    """Back the wrist off along the approach until no vertex of the open hand (``rest``: its
    wrist-relative vertices, rigid with the wrist) is closer than ``gap`` to the object surface;
    the palm point alone does not guarantee that (heel of the palm, thumb base)."""
    for _ in range(iters):
        d = sdf_world(rest @ R_w.T + wrist).min()
        if d >= gap - 1e-4:
            break
        wrist = wrist - approach * (gap - d)
    return wrist


def _finger_pose(subj: Subject, s: dict, sc) -> np.ndarray:
    """Right-hand pose (45,) for per-finger closures s[name] in [0, 1]: a finger's segment k turns
    about the finger's flexion axis from its open angle (0 for the four fingers, -thumb_open[k] for
    the thumb, turned away from the palm) at s = 0 to its full flexion at s = 1."""
    pose = np.zeros((15, 3))
    for name, joints in R_FINGERS.items():
        amps = sc.thumb_flex if name == "thumb" else sc.finger_flex
        opens = sc.thumb_open if name == "thumb" else (0.0,) * len(joints)
        for j, a, o in zip(joints, amps, opens):
            pose[j - 40] = subj.hand["axes"][name] * (a * s[name] - o * (1.0 - s[name]))
    return pose.reshape(45)


def _close_fingers(buf, sc, subj: Subject, fullpose: np.ndarray, transl: np.ndarray, sdf_world) -> dict:
    """Per-finger closure in [0, 1] at which its vertices first touch the object surface."""
    names = list(R_FINGERS)
    steps = np.linspace(0, 1, sc.closure_steps + 1)
    fp = np.repeat(fullpose[None], len(steps), 0)
    for k, s in enumerate(steps):
        fp[k, 120:165] = _finger_pose(subj, {n: s for n in names}, sc)
    v = K.smplx_vertices(buf, subj.vtemp, fp) + transl
    lo = {n: 0.0 for n in names}
    hi = {n: None for n in names}
    for n in names:
        ids = subj.hand["verts"][n]
        d = np.array([sdf_world(v[k, ids]).min() for k in range(len(steps))])
        hit = np.where(d < sc.touch_m)[0]
        if len(hit) == 0:
            lo[n] = 1.0
        elif hit[0] == 0:
            lo[n] = 0.0
        else:
            lo[n], hi[n] = steps[hit[0] - 1], steps[hit[0]]
    for _ in range(sc.closure_bisections):
        mid = {n: lo[n] if hi[n] is None else 0.5 * (lo[n] + hi[n]) for n in names}
        f1 = fullpose.copy()
        f1[120:165] = _finger_pose(subj, mid, sc)
        v1 = K.smplx_vertices(buf, subj.vtemp, f1[None])[0] + transl
        for n in names:
            if hi[n] is None:
                continue
            if sdf_world(v1[subj.hand["verts"][n]]).min() < sc.touch_m:
                hi[n] = mid[n]
            else:
                lo[n] = mid[n]
    return {n: (hi[n] if hi[n] is not None else lo[n]) for n in names}


def generate_sequence(buf: dict, subj: Subject, obj_name: str, intent: str, k: int, sc, seed: int,
                      table_height: float, fps: float, attempt: int = 0) -> GrabSequence:
    """One approach-grasp-lift-move sequence of ``subj`` with ``obj_name`` (see module doc);
    ``attempt`` > 0 draws another scene for a candidate whose grasp failed the simulator check."""
    rng = _rng(seed, "seq", subj.name, obj_name, intent, k, *(("attempt", attempt) if attempt else ()))
    T = int(round(sc.seq_seconds * fps))
    mesh = object_mesh(obj_name, sc.object_pitch_m, sc.object_max_faces)
    ov = np.asarray(mesh.vertices, np.float64)
    sdf_local = object_sdf(obj_name, sc.object_pitch_m, sc.object_max_faces)
    tm = table_mesh(sc.table_size)
    scene = _plan(rng, sc, table_height, ov)
    parents = [int(p) for p in buf["parents"]]
    t_stop = float(np.linalg.norm(scene.stand - scene.start) / sc.walk_speed)
    t_pre = t_stop + sc.reach_seconds * 0.6
    t_g = t_stop + sc.reach_seconds
    t_c = t_g + sc.close_seconds
    t_l = t_c + sc.lift_seconds
    if t_l + 0.5 > sc.seq_seconds:
        raise ValueError(f"data.synthetic.seq_seconds = {sc.seq_seconds} too short for walk {t_stop:.2f} s + reach + "
                         f"close + lift; raise it or shorten walk_distance_range")
    pelvis, heading, body_pose = _walk(sc, scene, subj, T, fps, t_stop)
    times = np.arange(T) / fps
    root_R = np.stack([_root_R(h) for h in heading])
    go = _rotvec(root_R)
    transl = plant_feet(buf, subj, go, body_pose, pelvis - subj.J[PELVIS])

    # object pose on the table
    Ro = K.rot("z", scene.obj_yaw)
    obj_world = ov @ Ro.T + scene.obj_pos
    R_w, wrist, approach = _grasp_target(sc, subj, obj_world, scene.stand)
    sdf_world = lambda p: sdf_local((p - scene.obj_pos) @ Ro)  # noqa: E731
    wrist = _clear_open_hand(subj, _open_hand_vertices(buf, subj, sc), R_w, wrist, approach, sdf_world,
                             sc.palm_gap_m)

    def full(i):  # absolute fullpose of frame i from the walking motion
        fp = np.zeros(165)
        fp[:3], fp[3:66] = go[i], body_pose[i]
        return fp

    i_stop, i_pre, i_g = (min(T - 1, int(round(x * fps))) for x in (t_stop, t_pre, t_g))
    # keyframes: pre-grasp, grasp, then lift + move (wrist targets relative to the grasp wrist)
    off = np.array(_move_offset(sc, intent))
    Rh = K.rot("z", heading[i_g])
    lift = np.array([0, 0, rng.uniform(*sc.lift_height_range)])
    n_move = max(2, int(round((sc.seq_seconds - t_l) / sc.move_key_seconds)))
    key_t = [t_l] + list(np.linspace(t_l, sc.seq_seconds, n_move + 1)[1:])
    twist_axis = R_w @ subj.hand["f"]
    twist = rng.uniform(-sc.move_twist_range, sc.move_twist_range)
    jitter = rng.uniform(-1, 1, 3) * sc.move_jitter_m
    tgt_p = [wrist - approach * sc.pregrasp_offset_m + np.array([0, 0, sc.pregrasp_lift_m]), wrist, wrist + lift]
    tgt_R = [R_w, R_w, R_w]
    for q in range(1, n_move + 1):
        a = K.smoothstep(q / n_move)
        tgt_p.append(wrist + lift + a * (Rh @ (off + jitter)))
        tgt_R.append(_rotvec_to_R(twist_axis * twist * a) @ R_w)
    i_keys = [i_pre, i_g] + [min(T - 1, int(round(x * fps))) for x in key_t]
    base = np.stack([full(i_g)] * len(i_keys))
    poses, err = K.solve_arm_ik(base, subj.J, parents, transl[i_keys], np.stack(tgt_p), np.stack(tgt_R),
                                IK_JOINTS, R_WRIST, np.array(sc.ik_mobility), sc.ik_iterations, sc.ik_lr,
                                sc.ik_pos_scale, sc.ik_rot_scale)
    log.debug("%s/%s: IK error max %.1f mm", subj.name, obj_name, err.max() * 1e3)
    # finger closure at the grasp pose (object static on the table)
    closure = _close_fingers(buf, sc, subj, poses[1], transl[i_g], sdf_world)
    hand_closed = _finger_pose(subj, closure, sc)

    # assemble the motion: walk, then keyframes slerped (body part only; legs keep the walk)
    kt = [t_stop, t_pre, t_g, t_c] + key_t
    kp = np.concatenate([full(i_stop)[None], poses[:2], poses[1:2], poses[2:]])
    after = times >= t_stop
    fullpose = np.stack([full(i) for i in range(T)])
    arm = K.slerp_poses(kt, kp, times[after])
    cols = np.concatenate([np.arange(3 * j, 3 * j + 3) for j in IK_JOINTS])
    fullpose[np.ix_(after, cols)] = arm[:, cols]
    # the hand opens to its pre-grasp shape during the reach, then closes onto the object
    hand_open = _finger_pose(subj, {n: 0.0 for n in R_FINGERS}, sc)
    u_open = K.smoothstep((times - t_stop) / (t_g - t_stop))
    u = K.smoothstep((times - t_g) / sc.close_seconds)
    fullpose[:, 120:165] = u_open[:, None] * hand_open[None] + u[:, None] * (hand_closed - hand_open)[None]

    # object: on the table until the grasp closes, then rigidly attached to the wrist
    Rl = K.aa_to_mat_t(torch.as_tensor(fullpose, dtype=torch.float32).reshape(T, 55, 3)[:, :22])
    Rg, pos = K.fk_joints(Rl, torch.as_tensor(subj.J[:22], dtype=torch.float32), parents[:22],
                          torch.as_tensor(transl, dtype=torch.float32))
    Rwt, pwt = Rg[:, R_WRIST].numpy().astype(np.float64), pos[:, R_WRIST].numpy().astype(np.float64)
    i_c = int(round(t_c * fps))
    rel_R = Rwt[i_c].T @ Ro
    rel_t = Rwt[i_c].T @ (scene.obj_pos - pwt[i_c])
    obj_R = np.repeat(Ro[None], T, 0)
    obj_t = np.repeat(scene.obj_pos[None], T, 0)
    obj_R[i_c:] = Rwt[i_c:] @ rel_R
    obj_t[i_c:] = pwt[i_c:] + (Rwt[i_c:] @ rel_t[:, None])[..., 0]

    cb, co = contact_labels(buf, subj, fullpose, transl, ov, np.asarray(mesh.faces), obj_R, obj_t, sc.contact_m,
                            first=int(t_pre * fps))
    jid = np.zeros((T, 3), np.float32)
    return GrabSequence(
        subject=subj.name, gender=subj.gender, object_name=obj_name, intent=intent, framerate=float(fps),
        transl=transl.astype(np.float32), global_orient=fullpose[:, :3].astype(np.float32),
        body_pose=fullpose[:, 3:66].astype(np.float32), jaw_pose=jid, leye_pose=jid.copy(), reye_pose=jid.copy(),
        left_hand_pose=fullpose[:, 75:120].astype(np.float32), right_hand_pose=fullpose[:, 120:165].astype(np.float32),
        expression=np.zeros((T, 10), np.float32), vtemp=subj.vtemp, vtemp_faces=buf["faces"],
        # object pose: obj_R is the column-vector rotation (world = obj_R v + t), GrabSequence's
        # convention; grab.write_sequence stores GRAB's row-vector R^T in the file (SPEC decision 9)
        object_transl=obj_t.astype(np.float32), object_global_orient=_rotvec(obj_R).astype(np.float32),
        object_vertices=np.asarray(ov, np.float32), object_faces=np.asarray(mesh.faces, np.int64),
        table_transl=np.repeat(scene.table_pos[None], T, 0).astype(np.float32),
        table_global_orient=np.zeros((T, 3), np.float32),
        table_vertices=np.asarray(tm.vertices, np.float32), table_faces=np.asarray(tm.faces, np.int64),
        contact_body=cb, contact_object=co, betas=subj.betas, name=f"{obj_name}_{intent}_{k + 1}",
        extras={"rhand": {"params": {"global_orient": _rotvec(Rwt).astype(np.float32),
                                     "transl": pwt.astype(np.float32)}},
                "lhand": {"params": {}}, "grasp_frame": i_c, "walk_end_frame": int(t_stop * fps),
                "closure": closure, "ik_error_m": float(err.max())})


def _move_offset(sc, intent: str):
    if len(sc.move_offsets) != len(sc.intents):
        raise ValueError(f"data.synthetic.move_offsets has {len(sc.move_offsets)} entries but intents has "
                         f"{len(sc.intents)}: give one [dx, dy, dz] per intent")
    if intent not in sc.intents:
        raise ValueError(f"intent '{intent}' not in data.synthetic.intents {sc.intents}")
    return sc.move_offsets[list(sc.intents).index(intent)]


def _rotvec_to_R(v):
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(v).as_matrix()


def contact_labels(buf, subj: Subject, fullpose, transl, obj_v, obj_f, obj_R, obj_t, contact_m: float, first: int = 0):
    """GRAB-style labels: body (T, V) and object (T, N), 0 = none, k = SMPL-X joint k-1.

    Body vertices are moved into the object's frame and tested against dense object surface
    samples (one KD-tree); object vertices take the label of the nearest body vertex within
    ``contact_m``. Only right-forearm/hand vertices from frame ``first`` on are tested (nothing
    else comes near the object by construction: the left arm hangs, the object waits on the
    table until the reach)."""
    T, V = len(fullpose), subj.vtemp.shape[0]
    owner = buf["weights"].numpy().argmax(1)
    ids = np.where(np.isin(owner, [R_ELBOW, R_WRIST] + [j for c in R_FINGERS.values() for j in c]))[0]
    cb = np.zeros((T, V), np.int32)
    co = np.zeros((T, len(obj_v)), np.int32)
    vb = K.smplx_vertices_subset(buf, subj.vtemp, fullpose[first:], ids) + transl[first:, None]
    local = np.einsum("tnj,tjk->tnk", vb - obj_t[first:, None], obj_R[first:])     # (v - t) R
    lo, hi = obj_v.min(0) - contact_m, obj_v.max(0) + contact_m
    tree = cKDTree(surface_points(obj_v, obj_f))
    for i in np.where(((local >= lo) & (local <= hi)).all(-1).any(-1))[0]:
        b = local[i]
        near = np.where(((b >= lo) & (b <= hi)).all(1))[0]
        d, _ = tree.query(b[near], distance_upper_bound=contact_m)
        hit = near[np.isfinite(d)]
        if len(hit) == 0:
            continue
        cb[first + i, ids[hit]] = owner[ids[hit]] + 1
        d2, j2 = cKDTree(b[hit]).query(obj_v, distance_upper_bound=contact_m)
        ok = np.isfinite(d2)
        co[first + i, ok] = owner[ids[hit[j2[ok]]]] + 1
    return cb, co


def is_test_item(sc, subject: str, obj: str) -> bool:
    """A planned sequence that lands in a test split: a test object (GOAL's split) or the last
    subject (named s10: IMoS's test subject), ``data.splits``."""
    return obj in sc.test_objects or subject == subject_names(sc.n_subjects)[-1]


def synthetic_plan(sc, seed: int) -> list[tuple]:
    """The (subject, object, intent, k) list the generator makes, seeded: ``sequences_per_object``
    per (subject, object) pair, ``test_subject_sequences_per_object`` (when > 0) for every object
    of the last subject (s10, IMoS's test subject): its sequences fill the s10 test split, those
    with a test object the GOAL test split too, so both test splits hold enough clips to carry a
    number at the cost of one subject's extra sequences."""
    objs = list(sc.train_objects) + list(sc.test_objects)
    n_test = int(getattr(sc, "test_subject_sequences_per_object", 0) or 0)
    last = subject_names(sc.n_subjects)[-1]
    out = []
    for s in subject_names(sc.n_subjects):
        r = _rng(seed, "objects", s)
        chosen = objs
        if sc.max_objects_per_subject and sc.max_objects_per_subject < len(objs):
            m = sc.max_objects_per_subject
            tr = list(r.permutation(sc.train_objects))[: (m + 1) // 2]
            te = list(r.permutation(sc.test_objects))[: m // 2]
            chosen = sorted(tr + te)
        for o in chosen:
            for k in range(n_test if n_test and s == last else sc.sequences_per_object):
                out.append((s, o, str(r.choice(sc.intents)), k))
    return out


_SUBJECTS: dict = {}


def _generate_one(model_file, sc, seed: int, table_height: float, fps: float, out_root, item, attempt: int = 0) -> dict:
    """Generate and write one planned sequence (also the process-pool worker). The row carries
    what the simulator check needs (``eval.grasp_check.GraspChecker.check``): the subject template,
    the object mesh, the motion and the per-frame hand contact counts."""
    torch.set_num_threads(1)
    buf = K.load_smplx_buffers(str(model_file))
    s, o, intent, k = item
    key = (str(model_file), s, seed)
    if key not in _SUBJECTS:
        _SUBJECTS[key] = make_subject(buf, s, seed, sc.betas_std)
    seq = generate_sequence(buf, _SUBJECTS[key], o, intent, k, sc, seed, table_height, fps, attempt)
    path = write_sequence(seq, out_root, model_path=model_file)

    return {"path": path, "subject": s, "object": o, "intent": intent, "n_frames": seq.n_frames,
            "grasp_frame": seq.extras["grasp_frame"], "ik_error_m": seq.extras["ik_error_m"], "attempt": attempt,
            "vtemp": seq.vtemp, "object_mesh": (seq.object_vertices, seq.object_faces),
            "motion": {"fullpose": seq.fullpose.astype(np.float32), "transl": seq.transl,
                       "object_transl": seq.object_transl, "object_global_orient": seq.object_global_orient,
                       "counts": hand_contact_counts(seq.contact_object), "fps": float(seq.framerate)}}


def _run(job, jobs: list, workers: int, progress=None, desc: str = "synthetic sequences") -> list:

    return map_ordered(job, jobs, workers, progress, desc)   # one pool for the first draw and every redraw, plan order


def generate_dataset(model_file, sc, seed: int, table_height: float, fps: float, out_root, progress=None,
                     checker=None, report: dict | None = None) -> list:
    """Generate every planned sequence and write it under ``out_root`` in GRAB's layout; returns
    one summary dict per kept sequence, in plan order. ``sc.workers`` > 1 spreads the sequences
    over processes (each sequence is seeded by its own keys, so the files do not depend on it).
    ``progress`` wraps the iterable (tqdm) if given.

    Test sequences (``is_test_item``) are kept as generated: no test clip is selected by any
    simulator test (the ground-truth rows would otherwise measure the filter, issue 23). With a
    ``checker`` (``eval.grasp_check.GraspChecker``, injected by the stage: ``check_reasons(rows)``
    -> [None | reason], ``protocol``) and ``sc.grasp_check_attempts`` > 0, every *training*
    candidate's grasp is checked for physical plausibility in the simulator (its own protocol,
    finger targets closed ``sc.grasp_check_close_offset_rad``) before it is kept; a failed candidate
    is deleted and redrawn (``attempt`` 1, 2, ...) up to that many times, then dropped. Each row's
    ``grasp_check`` says how many candidates it took; ``report`` (a dict, if given) receives the
    generator's statistics: planned, candidates, kept (per split kind), the rejection reasons by
    kind and the acceptance rate of the checked candidates."""
    from collections import Counter
    from functools import partial

    plan = synthetic_plan(sc, seed)
    job = partial(_generate_one, model_file, sc, seed, table_height, fps, out_root)
    rows = _run(job, [(item, 0) for item in plan], sc.workers, progress)
    attempts = max(0, int(sc.grasp_check_attempts)) if checker is not None else 0
    report = report if report is not None else {}
    test = [is_test_item(sc, it[0], it[1]) for it in plan]
    stats = {"planned": len(plan), "planned_test": int(sum(test)), "planned_train": int(len(plan) - sum(test)),
             "test_selected_by_simulator": False}
    if not attempts:
        for r in rows:
            r["grasp_check"] = {"checked": False}
        report.update({"checked": False, **stats, "candidates": len(plan), "kept": len(rows),
                       "kept_test": int(sum(test)), "kept_train": int(len(plan) - sum(test)), "rejections": {}})
        return rows
    from pathlib import Path

    final: list = [rows[i] if test[i] else None for i in range(len(plan))]
    pending = [i for i in range(len(plan)) if not test[i]]
    tries = [0 if test[i] else 1 for i in range(len(plan))]
    reasons: Counter = Counter()
    for attempt in range(attempts):
        if not pending:
            break
        verdicts = checker.check_reasons([rows[i] for i in pending])
        for i, why in zip(pending, verdicts):
            tries[i] = attempt + 1
            if why is None:
                final[i] = rows[i]
            else:
                reasons[why] += 1
                Path(rows[i]["path"]).unlink()
        pending = [i for i, why in zip(pending, verdicts) if why is not None]
        log.info("training-data plausibility check, attempt %d: %d of %d candidates held", attempt + 1,
                 len(verdicts) - sum(v is not None for v in verdicts), len(verdicts))
        if not pending or attempt + 1 == attempts:
            break
        redo = _run(job, [(plan[i], attempt + 1) for i in pending], sc.workers, progress, desc="redrawn sequences")
        for i, r in zip(pending, redo):
            rows[i] = r
    for i in pending:
        log.warning("%s/%s: no training grasp held in %d candidates; sequence dropped", plan[i][0], plan[i][1], attempts)
    out = []
    for i, r in enumerate(final):
        if r is not None:
            r["grasp_check"] = {"checked": not test[i], "candidates": tries[i] if not test[i] else 1}
            out.append(r)
    checked = int(sum(t for i, t in enumerate(tries) if not test[i]))
    kept_train = sum(1 for i, r in enumerate(final) if r is not None and not test[i])
    report.update({"checked": True, **stats, "candidates": int(sum(test)) + checked, "candidates_checked": checked,
                   "kept": len(out), "kept_test": int(sum(test)), "kept_train": kept_train,
                   "rejections": dict(sorted(reasons.items())),
                   "acceptance_rate": kept_train / max(1, checked), "max_attempts": attempts,
                   "dropped": [f"{plan[i][0]}/{plan[i][1]}" for i in pending],
                   "protocol": checker.protocol})
    return out
