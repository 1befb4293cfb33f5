"""The built humanoid's right hand, closed by PD around a cylinder, holds it against gravity.

Issue 4: the hand-only scene of the hand prior (the wrist's subtree on a forearm anchor welded to
the world at its rest pose, ``Scene(..., hand_only=True)``), a cylinder made by
``objects.prepare_object`` (mass = volume x ``sim.object_density``) laid across the palm, the
finger flexion hinges driven by PD to a closed pose inside the humanoid's joint limits while the
object is pinned (0.5 s), then the object is freed and 2 s (240 physics steps at 120 Hz = 60
policy steps) are simulated under gravity. Two worlds of one scene: fingers closed (must hold the
object, in contact) and fingers open (control: it must fall), so the test can fail.

Everything is built in ``tmp_path`` from the synthetic SMPL-X model (no ``results/`` needed);
the humanoid has no pose statistics, so its limits are ``humanoid.default_limits_deg``.
The cylinder's placement comes from the hand MJCF: the palm normal is the palm box's thin axis,
signed towards where the fingertips move when the flexion hinges close.
"""
import json

import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim.testing import primitive_object

torch.set_num_threads(1)
RADIUS, LENGTH = 0.02, 0.13   # m, the cylinder (issue 4: radius 2-3 cm, length 12-15 cm)
CLOSE_FRAC = 0.6              # closed pose: flexion hinges at this fraction of their upper limit
PIN_STEPS, HOLD_STEPS = 15, 60   # policy steps at 30 Hz: 0.5 s pinned, then 2 s free
FINGERS = ("index", "middle", "ring", "pinky")
# flexion hinges (MJCF convention, humanoid.default_limits_deg): z closes the right fingers, x
# turns the right thumb towards the palm (opposition)
FLEX = {**{f: "z" for f in FINGERS}, "thumb": "x"}


def _hinge_names(dof_names):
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


@pytest.fixture(scope="module")
def grasp(tmp_path_factory):
    from scipy.spatial.transform import Rotation

    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.humanoid.build import build_humanoid
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.sim.builder import extract_hand_mjcf

    d = tmp_path_factory.mktemp("grasp")
    cfg = load_config("smoke")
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

    hinges = _hinge_names(scene.dof_names)
    assert set(hinges) <= set(summary["joint_names"])
    closed = torch.zeros(len(hinges))
    for i, h in enumerate(hinges):
        if _is_flexion(h):
            lo, hi = summary["limits"][h]
            closed[i] = CLOSE_FRAC * hi
            assert lo < closed[i] < hi, h
    goals = torch.stack([closed, torch.zeros_like(closed)])   # world 0 closed, world 1 open (rest)
    assert int((closed > 0).sum()) == 3 * (len(FINGERS) + 1)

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


def test_closed_hand_holds_cylinder_2s(grasp):
    disp = (grasp["traj"][:, 0] - grasp["p0"][0]).norm(dim=1)
    drop = grasp["p0"][0, 2] - grasp["traj"][-1, 0, 2]
    print(f"closed hand: max displacement {disp.max():.4f} m, final drop {drop:.4f} m")
    assert grasp["nan"] == 0
    assert disp.max() < 0.03, disp.max()
    # still in the hand: several hand bodies touch it, and the hand carries its weight
    f = grasp["f_hand"][0]
    assert int((f.norm(dim=1) > 1e-3).sum()) >= 3, f
    weight = grasp["mass"] * grasp["g"]
    assert abs(abs(float(f[:, 2].sum())) - weight) < 0.5 * weight, (f[:, 2].sum(), weight)
    # the fingers really closed on it (stopped by the object short of the goal, but flexed)
    q, goal = grasp["closed_q"], grasp["closed_goal"]
    flex = goal > 0
    assert (q[flex] > 0.2 * goal[flex]).all()


def test_open_hand_drops_cylinder(grasp):
    drop = grasp["p0"][1, 2] - grasp["traj"][-1, 1, 2]
    print(f"open hand: drop {drop:.4f} m")
    assert drop > 0.10, drop
