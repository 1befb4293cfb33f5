"""The cylinder-in-the-hand rig: the built humanoid's right hand closed by PD around a cylinder
(hand-only scene, object pinned 0.5 s, then freed for 2 s under gravity). Two worlds: fingers
closed (must hold) and open (control: must drop). Used by tests/sim/test_sim_grasp.py and by
``stages/bench_contacts.py --grasp`` (the same rig under other contact settings).

The cylinder's placement comes from the hand MJCF: the palm normal is the palm box's thin axis,
signed towards where the fingertips move when the flexion hinges close. Everything is built in
``workdir`` from the synthetic SMPL-X model; the humanoid has no pose statistics, so its limits
are ``humanoid.default_limits_deg``.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from .testing import primitive_object
from ..bodymodel.synthetic import write_synthetic_smplx
from ..humanoid.build import build_humanoid
from .builder import extract_hand_mjcf
from .scene import Scene

RADIUS, LENGTH = 0.02, 0.13   # m, the cylinder (issue 4: radius 2-3 cm, length 12-15 cm)
CLOSE_FRAC = 0.6              # closed pose: flexion hinges at this fraction of their upper limit
PIN_STEPS, HOLD_STEPS = 15, 60   # policy steps at 30 Hz: 0.5 s pinned, then 2 s free
FINGERS = ("index", "middle", "ring", "pinky")
# flexion hinges (MJCF convention, humanoid.default_limits_deg): z closes the right fingers, x
# turns the right thumb towards the palm (opposition)
FLEX = {**{f: "z" for f in FINGERS}, "thumb": "x"}


def hinge_names(dof_names):
    """Scene coordinate 'right_index1_x_right_index1_y_right_index1_z:k' -> hinge 'right_index1_<xyz[k]>'."""
    out = []
    for n in dof_names:
        label, k = n.rsplit(":", 1)
        out.append(f"{label.split('_x_')[0]}_{'xyz'[int(k)]}")
    return out


def _is_flexion(hinge):
    body, axis = hinge.rsplit("_", 1)
    digit = body.removeprefix("right_").rstrip("0123456789")
    return FLEX.get(digit) == axis


def _palm_frame(hand_xml, summary):
    """(palm centre, palm normal, finger direction, across-the-fingers axis, finger-base centre) in
    the world at the rest pose, from the hand MJCF (MuJoCo kinematics)."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(hand_xml))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    body = lambda n: d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n)].copy()  # noqa: E731
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "right_wrist_geom")
    centre, size, R = d.geom_xpos[g].copy(), m.geom_size[g].copy(), d.geom_xmat[g].reshape(3, 3).copy()
    k = int(np.argmin(size))
    normal, half_thick = R[:, k], float(size[k])
    tips = lambda: np.stack([body(f"right_{f}3") for f in FINGERS])  # noqa: E731
    rest = tips()
    for i in range(m.njnt):   # close the finger flexion hinges half way
        name = m.joint(i).name
        if name in summary["limits"] and _is_flexion(name) and "thumb" not in name:
            d.qpos[m.jnt_qposadr[i]] = 0.5 * summary["limits"][name][1]
    mujoco.mj_kinematics(m, d)
    curl = (tips() - rest).mean(0)
    normal = normal if normal @ curl > 0 else -normal          # the fingers curl towards the palm side
    roots = np.stack([body(f"right_{f}1") for f in FINGERS])
    base = roots.mean(0)
    along = base - body("right_wrist")
    along -= (along @ normal) * normal
    along /= np.linalg.norm(along)
    across = np.cross(normal, along)
    return centre, normal, half_thick, along, across, base



def cylinder_hold(cfg, workdir: Path, model_file: Path | None = None, hold_steps: int = HOLD_STEPS) -> dict:
    """Run the rig (``hold_steps`` free policy steps); returns p0 (2, 3), traj (hold_steps, 2, 3),
    f_hand (H, 3) of world 0 ... (see the end) and ``creep`` (``creep_stats`` of world 0)."""
    from scipy.spatial.transform import Rotation

    d = Path(workdir)
    d.mkdir(parents=True, exist_ok=True)
    if model_file is None:
        model_file = write_synthetic_smplx(d / "SMPLX_NEUTRAL.npz", seed=0)
    summary = build_humanoid(model_file, cfg.humanoid, d / "humanoid")
    (d / "humanoid" / "summary.json").write_text(json.dumps(summary))
    info = primitive_object(d / "objects" / "cylinder", cfg, "cylinder", radius=RADIUS, height=LENGTH)
    scene = Scene(cfg, d / "humanoid", d / "objects" / "cylinder", 2, "cpu", hand_only=True)

    # cylinder across the palm (axis along the row of finger bases), touching distance below the
    # palm face, its axis half a radius from the finger bases towards the wrist
    hand_xml = extract_hand_mjcf(d / "humanoid" / "humanoid.xml", cfg.sim.hand_root_body, d / "hand.xml")
    centre, normal, half_thick, along, across, base = _palm_frame(hand_xml, summary)
    pos = (centre + normal * (half_thick + RADIUS + 0.002)
           + along * ((base - centre) @ along - 0.5 * RADIUS) + across * ((base - centre) @ across))
    quat = Rotation.align_vectors([across], [[0.0, 0.0, 1.0]])[0].as_quat()   # mesh z -> across, xyzw
    pose = torch.tensor(np.concatenate([pos, quat]), dtype=torch.float32)

    hinges = hinge_names(scene.dof_names)
    missing = set(hinges) - set(summary["joint_names"])
    if missing:
        raise ValueError(f"scene hinges not in the humanoid summary: {sorted(missing)}")
    closed = torch.zeros(len(hinges))
    for i, h in enumerate(hinges):
        if _is_flexion(h):
            lo, hi = summary["limits"][h]
            closed[i] = CLOSE_FRAC * hi
            if not lo < closed[i] < hi:
                raise ValueError(f"closed pose of {h} outside its limits ({lo}, {hi})")
    goals = torch.stack([closed, torch.zeros_like(closed)])   # world 0 closed, world 1 open (rest)

    def step():   # residual actions that put the PD target on the goal pose: theta_hat = goal
        scene.step((goals - scene.state()["joint_q"]) / scene.k_s)

    scene.reset(object_pose=pose)
    scene.set_object_pinned(True)
    for _ in range(PIN_STEPS):
        step()
    scene.set_object_pinned(False)
    p0 = scene.state()["object_pos"].clone()
    traj = []
    for _ in range(hold_steps):
        step()
        traj.append(scene.state()["object_pos"].clone())
    s = scene.state()
    traj = torch.stack(traj)
    return dict(p0=p0, traj=traj, f_hand=s["contact_hand_object"].clone(),
                mass=info["mass"], g=float(np.linalg.norm(scene.model.gravity.numpy().reshape(-1, 3)[0])),
                nan=scene.nan_count, closed_q=s["joint_q"][0].clone(), closed_goal=closed,
                creep=creep_stats((traj[:, 0] - p0[0]).norm(dim=1).numpy(), 1.0 / float(cfg.sim.policy_hz)))


def creep_stats(disp: np.ndarray, dt: float, settle_s: float = 1.0) -> dict:
    """In-hand creep of a held object from its displacement from the release pose (T,) sampled every
    ``dt`` s: the displacement at 2, 4 and 6 s (where reached, m), the final one, and the creep rate
    (mm/s) = the least-squares slope of the displacement after the first ``settle_s`` s (the
    settling of the grasp is not creep). A grasp that holds has a rate near 0."""
    disp = np.asarray(disp, float)
    t = dt * np.arange(1, len(disp) + 1)
    out = {f"disp_{k}s_m": float(disp[int(round(k / dt)) - 1]) for k in (2, 4, 6) if int(round(k / dt)) <= len(disp)}
    out["final_disp_m"] = float(disp[-1])
    late = t > settle_s
    out["creep_rate_mm_s"] = float(np.polyfit(t[late], 1000.0 * disp[late], 1)[0]) if late.sum() >= 2 else float("nan")
    out["duration_s"] = float(t[-1])
    return out


PRESS_BOX, PRESS_MASS, PRESS_STEPS = 0.1, 0.1, 30   # m edge, kg, policy steps (1 s)


def _capsules(hand_xml, names):
    """{body: (a, b, radius)} of the capsule/cylinder geoms of ``names`` (body frame), from the MJCF."""
    import xml.etree.ElementTree as ET

    out = {}
    for b in ET.parse(hand_xml).getroot().iter("body"):
        g = b.find("geom")
        if b.get("name") in names and g is not None and g.get("fromto"):
            v = np.asarray([float(x) for x in g.get("fromto").split()])
            out[b.get("name")] = (v[:3], v[3:], float(g.get("size").split()[0]))
    return out


def finger_sink(body_pos, body_quat, caps: dict, names: list, box_pos, box_quat, half: float, n: int = 21,
                per_body: bool = False):
    """Deepest penetration (m, >= 0) of the finger capsules into a box (its own frame): ``radius -
    signed distance`` of points along each capsule's segment to the box, maximised; with
    ``per_body`` a {body: depth} dict instead."""
    from scipy.spatial.transform import Rotation

    Rb = Rotation.from_quat(np.asarray(box_quat, float))
    per = {}
    for k, nm in enumerate(names):
        if nm not in caps:
            continue
        a, b, r = caps[nm]
        seg = a[None] + np.linspace(0, 1, n)[:, None] * (b - a)[None]
        w = Rotation.from_quat(np.asarray(body_quat[k], float)).apply(seg) + np.asarray(body_pos[k], float)
        loc = Rb.inv().apply(w - np.asarray(box_pos, float))
        q = np.abs(loc) - half
        sdf = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        per[nm] = max(float((r - sdf).max()), 0.0)
    return per if per_body else max(per.values(), default=0.0)


def press_in_contact(cfg, workdir: Path, model_file: Path | None = None, steps: int = PRESS_STEPS,
                     box: float = PRESS_BOX, mass: float = PRESS_MASS) -> dict:
    """Full-effort finger closure that starts in contact (issue 24): the built humanoid's hand-only
    scene at its rest pose (palm down, fingers straight), a free ``mass`` kg box of edge ``box``
    resting on the table with its top face touching the lowest finger surface (0 mm gap, no
    overlap), the fingers' flexion hinges driven to their upper limits (full PD effort) for
    ``steps`` policy steps. World 1 runs the same commands with box and table 50 m away (free
    closure). Returns the box's peak and final speed (m/s), its displacement (m), the deepest
    finger sink into the box (m; from the capsule geometry in the box frame, every policy step),
    the peak hand-object force and whether the fingers touched the box."""

    d = Path(workdir)
    d.mkdir(parents=True, exist_ok=True)
    if model_file is None:
        model_file = write_synthetic_smplx(d / "SMPLX_NEUTRAL.npz", seed=0)
    if not (d / "humanoid" / "summary.json").is_file():
        summary = build_humanoid(model_file, cfg.humanoid, d / "humanoid")
        (d / "humanoid" / "summary.json").write_text(json.dumps(summary))
    summary = json.loads((d / "humanoid" / "summary.json").read_text())
    info = primitive_object(d / "objects" / "pressbox", cfg, "box", size=(box,) * 3, mass=mass)
    scene = Scene(cfg, d / "humanoid", d / "objects" / "pressbox", 2, "cpu", hand_only=True)
    hand_xml = extract_hand_mjcf(d / "humanoid" / "humanoid.xml", cfg.sim.hand_root_body, d / "hand.xml")
    names = list(scene.body_names)
    fingers = [n for n in names if any(f in n for f in FINGERS + ("thumb",))]
    caps = _capsules(hand_xml, fingers)
    rows = [names.index(n) for n in fingers]
    scene.reset()
    st = scene.state()
    bp, bq = st["body_pos"][0].numpy(), st["body_quat"][0].numpy()
    # the box under the four straight fingers, beyond the thumb (which hangs ~3 cm lower: a box
    # under it would start 3 cm inside it), its top face at the lowest finger surface above it
    from scipy.spatial.transform import Rotation

    def pts_of(nm, n=21):
        a, b, r = caps[nm]
        seg = a[None] + np.linspace(0, 1, n)[:, None] * (b - a)[None]
        k = names.index(nm)
        return Rotation.from_quat(bq[k]).apply(seg) + bp[k], r

    wrist = bp[names.index(cfg.sim.hand_root_body)]
    tips = np.stack([bp[names.index(f"right_{f}3")] for f in FINGERS])
    along = tips.mean(0) - wrist
    along[2] = 0.0
    along /= np.linalg.norm(along)
    lateral = np.cross([0.0, 0.0, 1.0], along)
    thumb_reach = max(float(((pts_of(nm)[0] - wrist) @ along).max()) + pts_of(nm)[1]
                      for nm in fingers if "thumb" in nm)
    near = thumb_reach + 0.005
    mid_lat = float(np.mean([(bp[names.index(n)] - wrist) @ lateral for n in fingers if "thumb" not in n]))
    c_xy = wrist + along * (near + box / 2) + lateral * mid_lat
    low = np.inf
    for nm in fingers:
        P, r = pts_of(nm)
        rel = P - c_xy
        inside = (np.abs(rel @ along) <= box / 2) & (np.abs(rel @ lateral) <= box / 2)
        if inside.any():
            low = min(low, float(P[inside, 2].min()) - r)
    centre = np.array([c_xy[0], c_xy[1], low - box / 2])
    yaw = np.arctan2(along[1], along[0])
    q0 = list(Rotation.from_euler("z", yaw).as_quat())
    far = np.array([50.0, 0.0, 0.0])
    obj = torch.tensor(np.stack([np.r_[centre, q0], np.r_[centre + far, q0]]), dtype=torch.float32)
    top = centre - [0.0, 0.0, box / 2]
    table = torch.tensor(np.stack([np.r_[top, q0], np.r_[top + far, q0]]), dtype=torch.float32)
    scene.reset(object_pose=obj, table_pose=table)
    s0 = scene.state()
    sink0 = finger_sink(s0["body_pos"][0, rows].numpy(), s0["body_quat"][0, rows].numpy(), caps, fingers,
                        s0["object_pos"][0].numpy(), s0["object_quat"][0].numpy(), box / 2)
    hinges = hinge_names(scene.dof_names)
    close = torch.tensor([_is_flexion(h) for h in hinges])
    goal = torch.zeros(2, len(hinges))
    goal[:, close] = scene.limit_upper[close].float()
    p0 = scene.state()["object_pos"][0].clone()
    v, sink, force, touched, sinks = [], 0.0, 0.0, False, []
    for _ in range(steps):
        scene.step((goal - scene.state()["joint_q"]) / scene.k_s)
        s = scene.state()
        v.append(float(s["object_lin_vel"][0].norm()))
        f = float(s["contact_hand_object"][0].norm(dim=1).sum())
        force, touched = max(force, f), touched or f > 1e-3
        sinks.append(finger_sink(s["body_pos"][0, rows].numpy(), s["body_quat"][0, rows].numpy(), caps, fingers,
                                 s["object_pos"][0].numpy(), s["object_quat"][0].numpy(), box / 2))
        sink = max(sink, sinks[-1])
    s = scene.state()
    return dict(sink_start=sink0, sink_end=sinks[-1], v_peak=max(v), v_end=max(v[-5:]), moved=float((s["object_pos"][0] - p0).norm()), sink=sink,
                force_peak=force, touched=bool(touched), sink_series=sinks, v_series=v, nan=int(scene.nan_count), mass=info["mass"],
                closed_q=s["joint_q"][0].clone(), free_q=s["joint_q"][1].clone(), goal=goal[0])
