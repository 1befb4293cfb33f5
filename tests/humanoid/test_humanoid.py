"""The simulated humanoid: masses, DoF, limits, gains, MJCF loading, SMPL-X <-> qpos mapping."""
import json

import numpy as np
import pytest
import torch

from fullbody_grasp.bodymodel.skeleton import JOINT_INDEX as JI
from fullbody_grasp.bodymodel.skeleton import JOINT_NAMES
from fullbody_grasp.config import load_config
from fullbody_grasp.humanoid.bodies import RigidBody, capsule_radius
from fullbody_grasp.humanoid.build import build_humanoid
from fullbody_grasp.humanoid.gains import gravity_gains, natural_frequency_gains, subtree_inertia_about, subtree_load
from fullbody_grasp.humanoid.limits import euler_from_axis_angle, limits_from_poses
from fullbody_grasp.humanoid.mapping import PoseMapping

torch.set_num_threads(1)
KNEE_DATA = (0.05, 1.9)  # the data's left-knee x range in the fixture's pose statistics


@pytest.fixture(scope="module")
def cfg():
    return load_config("smoke")


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx

    return write_synthetic_smplx(tmp_path_factory.mktemp("bm") / "SMPLX_NEUTRAL.npz", seed=0)


@pytest.fixture(scope="module")
def built(tmp_path_factory, model_file, cfg):
    """A humanoid whose limits come from a pose_stats.npz of seeded synthetic poses."""
    d = tmp_path_factory.mktemp("hum")
    rng = np.random.default_rng(0)
    eul = rng.uniform(-0.4, 0.4, size=(200, 55, 3))
    eul[:, JI["left_knee"], 0] = rng.uniform(*KNEE_DATA, size=200)
    eul[0, JI["left_knee"], 0], eul[1, JI["left_knee"], 0] = KNEE_DATA
    np.savez(d / "pose_stats.npz", euler_xyz_min=eul.min(0), euler_xyz_max=eul.max(0),
             euler_xyz_p_lo=np.percentile(eul, 1, 0), euler_xyz_p_hi=np.percentile(eul, 99, 0))
    out = d / "humanoid"
    summary = build_humanoid(model_file, cfg.humanoid, out, pose_stats=d / "pose_stats.npz")
    (out / "summary.json").write_text(json.dumps(summary))
    return out, summary


def test_mass_plausible_and_symmetric(built):
    _, s = built
    assert 50.0 < s["total_mass"] < 100.0, s["total_mass"]
    mass = {b["name"]: b["mass"] for b in s["bodies"]}
    pairs = [n for n in mass if n.startswith("left_") and "right_" + n[5:] in mass and n != "left_wrist"]
    assert len(pairs) == 7  # hip, knee, ankle, foot, collar, shoulder, elbow (left wrist holds the finger vertices)
    for n in pairs:
        assert abs(mass[n] - mass["right_" + n[5:]]) < 1e-3 * mass[n], n
    assert all(m > 0 for m in mass.values())


def test_dof_count_and_names(built):
    _, s = built
    assert (s["dof"]["body"], s["dof"]["hand"], s["dof"]["total"]) == (57, 48, 105)
    assert len(s["bodies"]) == 37 and s["root_body"] == "pelvis"
    names = {b["name"] for b in s["bodies"]}
    assert "jaw" not in names and "left_index1" not in names and "right_index1" in names
    assert s["joint_names"][:3] == ["left_hip_x", "left_hip_y", "left_hip_z"]
    assert not any(h.startswith("left_wrist") for h in s["joint_names"])
    shapes = {b["name"]: b["shape"] for b in s["bodies"]}
    assert shapes["left_ankle"] == shapes["right_foot"] == "hull" and shapes["right_index2"] == "capsule"


def test_limits_from_data(built, cfg, tmp_path):
    import dataclasses

    from fullbody_grasp.humanoid.limits import humanoid_limits

    out, s = built
    m = cfg.humanoid.limit_margin_rad
    data = [KNEE_DATA[0] - m if KNEE_DATA[0] - m < 0 else 0.0, KNEE_DATA[1] + m]
    anat = np.deg2rad(cfg.humanoid.default_limits_deg["knee"][0])
    # default: the data's box joined with the anatomical range (issue 18)
    np.testing.assert_allclose(s["limits"]["left_knee_x"], [min(data[0], anat[0]), max(data[1], anat[1])], atol=1e-9)
    assert s["limit_source"].startswith("data") and "anatomical" in s["limit_source"]
    # data alone when asked
    hc = dataclasses.replace(cfg.humanoid, limits_include_anatomical=False)
    lim, src = humanoid_limits(list(JOINT_NAMES), hc, out.parent / "pose_stats.npz")
    np.testing.assert_allclose(lim[JI["left_knee"], 0], data, atol=1e-9)
    assert "anatomical" not in src


def test_limits_from_poses_function():
    rng = np.random.default_rng(1)
    eul = np.stack([rng.uniform(0.2, 0.5, 100), rng.uniform(-1.5, 1.5, 100), rng.uniform(-0.3, -0.1, 100)], -1)
    eul[0, 1], eul[1, 1] = -1.5, 1.5     # +-1.5 + 0.1 margin leaves the chart's +-pi/2
    lim = limits_from_poses(eul[:, None], margin=0.1)[0]
    np.testing.assert_allclose(lim[0], [0.0, eul[:, 0].max() + 0.1])       # 0 (T-pose) always inside
    np.testing.assert_allclose(lim[1], [-np.pi / 2, np.pi / 2])            # clipped to the Euler chart
    np.testing.assert_allclose(lim[2], [eul[:, 2].min() - 0.1, 0.0])
    with pytest.raises(ValueError, match="limit_stat"):
        limits_from_poses(eul[:, None], 0.1, stat="median")


def test_gain_formulas():
    assert natural_frequency_gains(2.0, 0.5, 10.0, 1.0) == pytest.approx((250.0, 50.0))
    # two point-like bodies on the x axis at 1 m and 2 m from the joint: I_yy = 1*1 + 2*4 = 9
    z3 = np.zeros((3, 3))
    mk = lambda p, m, parent: RigidBody("b", 0, parent, np.array(p, float), np.zeros((0, 3)), np.zeros((0, 3)),  # noqa: E731
                                        0.0, m, np.zeros(3), z3, "box")
    bodies = [mk([0, 0, 0], 5.0, -1), mk([1, 0, 0], 1.0, 0), mk([2, 0, 0], 2.0, 1)]
    I = subtree_inertia_about(bodies, 1, np.zeros(3))
    assert I[1, 1] == pytest.approx(9.0) and I[0, 0] == pytest.approx(0.0)
    # gravity rule: subtree of body 1 = 3 kg, com at x = 5/3 m, i.e. 2/3 m from body 1's joint
    m, r = subtree_load(bodies, 1)
    assert (m, r) == pytest.approx((3.0, 2.0 / 3.0))
    kp, kd = gravity_gains(9.0, 1.0, m, r, 0.01, 1.0, 1.0)      # M g r / sag = 1962 > I w^2 = 10
    assert kp == pytest.approx(3.0 * 9.81 * (2.0 / 3.0) / 0.01) and kd == pytest.approx(2.0 * np.sqrt(kp * 10.0))
    assert gravity_gains(9.0, 1.0, m, r, 0.01, 100.0, 1.0)[0] == pytest.approx(1e5)   # the w floor
    with pytest.raises(ValueError, match="pd_sag_rad"):
        gravity_gains(9.0, 1.0, m, r, 0.0, 1.0, 1.0)


def test_capsule_radius_inverts_volume():
    r, L = 0.05, 0.3
    assert capsule_radius(np.pi * r * r * L + 4.0 / 3.0 * np.pi * r ** 3, L) == pytest.approx(r, rel=1e-9)
    leaf = np.pi * r * r * (L - r) + 4.0 / 3.0 * np.pi * r ** 3      # segment ends r short of the tip
    assert capsule_radius(leaf, L, leaf=True) == pytest.approx(r, rel=1e-9)


def test_mujoco_loads_and_pd_is_stable(built):
    import mujoco

    out, s = built
    m = mujoco.MjModel.from_xml_path(str(out / "humanoid.xml"))
    assert (m.nq, m.nv, m.nu) == (7 + 105, 6 + 105, 105)
    assert m.body_mass.sum() == pytest.approx(s["total_mass"], rel=1e-6)
    m.opt.timestep = 1.0 / 120.0
    m.opt.gravity[:] = 0.0
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    d = mujoco.MjData(m)
    for _ in range(120):  # 1 s in the rest pose, targets at rest, self-collision on: nothing moves
        mujoco.mj_step(m, d)
    assert np.abs(d.qpos[7:]).max() < 1e-3 and d.ncon == 0
    # from a perturbed pose the PD brings every hinge to its target (random poses may make the
    # legs touch each other: contacts off for this part)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    mujoco.mj_resetData(m, d)
    rng = np.random.default_rng(0)
    lo, hi = m.jnt_range[1:, 0], m.jnt_range[1:, 1]
    target = np.clip(rng.uniform(-0.3, 0.3, 105), lo, hi)
    d.qpos[7:] = np.clip(target + rng.uniform(-0.2, 0.2, 105), lo, hi)
    d.ctrl[:] = target
    for _ in range(240):  # 2 s
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    assert np.abs(d.qpos[7:] - target).max() < 1e-3


@pytest.mark.slow
def test_newton_loads(built):
    import newton

    out, s = built
    b = newton.ModelBuilder()
    b.add_mjcf(str(out / "humanoid.xml"), floating=True)
    assert b.body_count == len(s["bodies"]) and b.joint_dof_count == 6 + 105
    assert sum(b.body_mass) == pytest.approx(s["total_mass"], rel=1e-5)


def _random_smplx(T, rng):
    return {"global_orient": rng.uniform(-1, 1, (T, 3)), "body_pose": rng.uniform(-0.6, 0.6, (T, 63)),
            "right_hand_pose": rng.uniform(-0.6, 0.6, (T, 45)), "transl": rng.uniform(-1, 1, (T, 3))}


def test_mapping_round_trip(built):
    out, s = built
    mp = PoseMapping.from_summary(out)
    rng = np.random.default_rng(2)
    p = _random_smplx(16, rng)
    p["body_pose"][:, 3 * (JI["left_wrist"] - 1):3 * JI["left_wrist"]] = 0.0   # welded: no DoF
    for order in ("wxyz", "xyzw"):
        q = mp.smplx_to_qpos(**p, quat_order=order)
        assert q.shape == (16, 7 + 105)
        back = mp.qpos_to_smplx(q, quat_order=order)
        for k in p:
            assert np.abs(back[k] - p[k]).max() < 1e-4, k
        np.testing.assert_allclose(mp.smplx_to_qpos(**{k: back[k] for k in p}, quat_order=order), q, atol=1e-9)


def test_mapping_matches_mujoco_and_smplx(built, model_file):
    """qpos from SMPL-X parameters puts every MuJoCo body on its SMPL-X joint (world frame)."""
    import mujoco

    from fullbody_grasp.bodymodel.model import create_body_model

    out, s = built
    mp = PoseMapping.from_summary(out)
    p = _random_smplx(1, np.random.default_rng(3))
    p["body_pose"][:, 3 * (JI["left_wrist"] - 1):3 * JI["left_wrist"]] = 0.0
    body = create_body_model(model_file, flat_hand_mean=True)
    with torch.no_grad():
        joints = body(**{k: torch.tensor(v, dtype=torch.float32) for k, v in p.items()}).joints[0].numpy()
    m = mujoco.MjModel.from_xml_path(str(out / "humanoid.xml"))
    d = mujoco.MjData(m)
    d.qpos[:] = mp.smplx_to_qpos(**p)[0]
    mujoco.mj_kinematics(m, d)
    for b in s["bodies"]:
        xpos = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b["name"])]
        np.testing.assert_allclose(xpos, joints[b["smplx_joint"]], atol=2e-4, err_msg=b["name"])


def test_euler_helper_matches_pose_stats_convention():
    aa = np.array([[0.3, -0.2, 0.5]])
    from scipy.spatial.transform import Rotation
    e = euler_from_axis_angle(aa)[0]
    R = Rotation.from_rotvec(aa[0]).as_matrix()
    Rx, Ry, Rz = (Rotation.from_euler(a, v).as_matrix() for a, v in zip("xyz", e))
    np.testing.assert_allclose(Rx @ Ry @ Rz, R, atol=1e-12)   # three hinges x, y, z in sequence


def test_bad_inputs(model_file, cfg, tmp_path):
    import copy

    hc = copy.deepcopy(cfg.humanoid)
    hc.welded_joints = ["left_wirst"]
    with pytest.raises(ValueError, match="welded_joints"):
        build_humanoid(model_file, hc, tmp_path / "h")
    with pytest.raises(FileNotFoundError, match="preprocess"):
        build_humanoid(model_file, cfg.humanoid, tmp_path / "h2", pose_stats=tmp_path / "none.npz")
    with pytest.raises(FileNotFoundError, match="build_humanoid"):
        PoseMapping.from_summary(tmp_path / "nothing")


def test_render_is_byte_stable(built, tmp_path):
    from fullbody_grasp.humanoid.render import render_humanoid

    out, s = built
    a = render_humanoid(s, out, tmp_path / "a.png").read_bytes()
    assert a == render_humanoid(s, out, tmp_path / "b.png").read_bytes() and len(a) > 10000


def test_rest_contacts_include_the_given_poses(tmp_path):
    """A pair that touches only once a hinge turns (an 'arm' lowered against a 'torso') is
    excluded when that pose is listed, and not at rest alone (issue 18: arms-lowered self-contact)."""
    from fullbody_grasp.humanoid.mjcf import rest_contacts

    xml = tmp_path / "m.xml"
    xml.write_text("""<mujoco><worldbody>
      <body name="torso"><geom type="box" size="0.1 0.1 0.3"/></body>
      <body name="base" pos="0.13 0 0.45">
        <body name="arm"><joint name="arm_z" type="hinge" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.04"/></body></body>
    </worldbody></mujoco>""")
    assert ("arm", "torso") not in rest_contacts(xml, 0.002)
    assert ("arm", "torso") in rest_contacts(xml, 0.002, [{"arm_z": 90.0}])
    with pytest.raises(ValueError, match="rest_contact_poses_deg"):
        rest_contacts(xml, 0.002, [{"nope": 1.0}])
