"""The cylinder-in-the-hand rig: the built humanoid's right hand closed by PD around a cylinder
(hand-only scene, object pinned 0.5 s, then freed for 2 s under gravity). Two worlds: fingers
closed (must hold) and open (control: must drop). Used by tests/test_sim_grasp.py and by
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



def cylinder_hold(cfg, workdir: Path, model_file: Path | None = None) -> dict:
    """Run the rig; returns p0 (2, 3), traj (HOLD_STEPS, 2, 3), f_hand (H, 3) of world 0 ... (see the end)."""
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
    for _ in range(HOLD_STEPS):
        step()
        traj.append(scene.state()["object_pos"].clone())
    s = scene.state()
    return dict(p0=p0, traj=torch.stack(traj), f_hand=s["contact_hand_object"].clone(),
                mass=info["mass"], g=float(np.linalg.norm(scene.model.gravity.numpy().reshape(-1, 3)[0])),
                nan=scene.nan_count, closed_q=s["joint_q"][0].clone(), closed_goal=closed)
