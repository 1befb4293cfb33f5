"""The hand-object interaction env (tasks/envs/hoi_env.py) on the warp CPU scene with the stick
humanoid and a box: observation-group shapes (phi_ho laid out as the paper lists it), reset =
the reference frame and the reference object/table pose, reward terms wired (contact mask,
position reward at their maxima), pinned vs free object and the drop termination, the style
reward from the discriminators, LOG_KEYS, consistent noise, clips per object, a monotonic task
reward along a straight-line approach, and the must-show learning test (slow): stage 1 of variant
full from the approach-phase start with the config's noise lowers the wrist-object distance and
raises r_c,mask against the untrained policy on two seeds."""
import dataclasses
import math

import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.sim.testing import primitive_object
from fullbody_grasp.tasks.envs.kinematics import ChainFK
from fullbody_grasp.tasks.envs.motion_lib import MotionLib, Segment
from fullbody_grasp.tasks.envs.testing import stick_humanoid_mjcf

torch.set_num_threads(1)
W = 4
BOX = 0.1   # m, box edge


def _cfg(**hoi):
    cfg = load_config("smoke")
    h = dict(reference_noise_m=0.0, target_noise_m=0.0, object_pos_noise_m=0.0, object_yaw_noise_rad=0.0,
             tpose_start_share=0.0)
    h.update(hoi)
    cfg.hoi = cfg_replace(cfg.hoi, **h)
    return cfg


def _segment(n_dofs: int, frames: int, seed: int = 0) -> Segment:
    """The stick figure standing still at the origin, hinges wobbling by a few mrad."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 30.0
    q = 0.005 * np.sin(rng.uniform(1, 3, n_dofs)[None] * t[:, None])
    root = np.tile([0.0, 0.0, 0.98], (frames, 1))
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (frames, 1))
    return Segment("still", root.astype(np.float32), quat.astype(np.float32), q.astype(np.float32))


def _refs(scene, mjcf, hand_names, n_clips=1, frames=40, first_contact=30, gap=-0.004, outward=0.0, on_table=False, wrist_only=False,
          seed=0):
    """References in simulator coordinates: the box below the fingers (top ``gap`` below the
    lowest finger capsule surface, negative = overlapping; moved ``outward`` along the fingers, away
    from the wrist), every finger body a target contact, the hand reference = the frame-0 hand pose
    in the box frame, targets at the wrist."""
    from fullbody_grasp.tasks.envs.hoi_env import HOIReferences
    from fullbody_grasp.tasks.rotations import quat_conj, quat_mul, quat_rotate_inverse

    fk = ChainFK(mjcf, scene.dof_names, scene.body_names)
    segs = [_segment(scene.num_actions, frames, seed + k) for k in range(n_clips)]
    motion = MotionLib(segs, fk, 1 / 30, "cpu", seed)
    rows = [scene.body_names.index(n) for n in hand_names]
    pos, quat = motion.bodies(torch.tensor([0]))
    hp, hq = pos[0, rows], quat[0, rows]
    fingers = hp[1:]
    centre = fingers.mean(0)
    centre[2] = fingers[:, 2].min() - 0.008 - gap - BOX / 2
    centre[1] += outward * torch.sign(fingers[:, 1].mean() - hp[0, 1])
    o_pose = torch.cat([centre, torch.tensor([0.0, 0.0, 0.0, 1.0])])
    oq = o_pose[3:].expand(len(rows), 4)
    x_obj = quat_rotate_inverse(oq, hp - centre)
    q_obj = quat_mul(quat_conj(oq), hq)
    J = len(rows)
    c = torch.ones(J)
    c[0] = 0.0
    if wrist_only:                                  # the wrist the only target contact, the box below it
        c = torch.zeros(J)
        c[0] = 1.0
        centre[2] = hp[0, 2] - 0.035 - gap - BOX / 2
    wrist, root = hp[0], pos[0, scene.body_names.index("pelvis")]
    K = 3
    table = torch.tensor([50.0, 0.0, 0.75, 0.0, 0.0, 0.0, 1.0])   # parked: nothing under the box
    if on_table:                                                   # the box rests on the table
        table = torch.cat([centre - torch.tensor([0.0, 0.0, BOX / 2]), torch.tensor([0.0, 0.0, 0.0, 1.0])])
    rep = lambda x, *s: x.expand(n_clips, *s).clone()  # noqa: E731
    return HOIReferences(
        names=[f"clip{k}" for k in range(n_clips)], motion=motion,
        first_contact=torch.full((n_clips,), first_contact, dtype=torch.long),
        root_target=rep(root.expand(K, 3), K, 3), wrist_target=rep(wrist.expand(K, 3), K, 3),
        n_targets=torch.full((n_clips,), K, dtype=torch.long),
        ref_x=rep(x_obj[None], 1, J, 3), ref_q=rep(q_obj[None], 1, J, 4), ref_c=rep(c[None], 1, J),
        ref_object_pose=rep(o_pose[None], 1, 7), n_refs=torch.ones(n_clips, dtype=torch.long),
        table_pose=rep(table, 7),
        # the stick figure's T-pose start: hinges 0 at its rest root (it stands there), object at the reference
        start_root_pose=rep(torch.tensor([0.0, 0.0, 0.98, 0.0, 0.0, 0.0, 1.0]), 7), start_object_pose=rep(o_pose, 7))


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    d = tmp_path_factory.mktemp("hoi")
    cfg = load_config("smoke")
    primitive_object(d / "objects" / "box", cfg, "box", size=(BOX, BOX, BOX), mass=0.5)
    stick = stick_humanoid_mjcf(d / "stick" / "humanoid.xml")
    return d, stick, None


def _weld_root(sc) -> None:
    """Test rig: the humanoid's root body made kinematic (held at its reset pose by ``_RigEnv``)."""
    import newton

    flags = sc.model.body_flags.numpy()
    flags[np.arange(sc.W) * sc.B_local + sc.info.humanoid_bodies[0]] = int(newton.BodyFlags.KINEMATIC)
    sc.model.body_flags.assign(flags)
    sc.solver.notify_model_changed(newton.ModelFlags.BODY_PROPERTIES)


def rig_inputs(sc, cfg, mjcf, make_refs):
    """(refs, fk, action columns) of a welded-root rig: the clip ``make_refs(sc, mjcf, hand_names)``
    builds (hand names: the wrist first), the chain FK, and the action columns (body, then hand)."""

    wrist = cfg.sim.hand_root_body
    hand_names = [wrist] + [b for b in sc.hand_body_names if b != wrist]
    refs = make_refs(sc, mjcf, hand_names)
    fk = ChainFK(mjcf, sc.dof_names, sc.body_names)
    cols = torch.cat([(~sc.is_hand).nonzero().squeeze(-1), sc.is_hand.nonzero().squeeze(-1)])
    return refs, fk, cols


def _rig_class():
    from fullbody_grasp.tasks.envs.hoi_env import HOIEnv

    class _RigEnv(HOIEnv):
        """HOIEnv with the pelvis welded in place: no balance to keep, the arm and hand still free."""

        def step(self, actions):
            sc = self.scene
            sc.jq[:, sc.root_q:sc.root_q + 7] = sc.snap_q[:, sc.root_q:sc.root_q + 7]
            sc.jqd[:, :6] = 0.0
            return super().step(actions)

    return _RigEnv


def _make(assets, cfg, n=W, pinned=True, fixed=False, **kw):
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.tasks.envs.hoi_env import HOIEnv

    d, stick, _ = assets
    sc = Scene(cfg, stick.parent, d / "objects" / "box", n, "cpu")
    if fixed:
        _weld_root(sc)
    wrist = cfg.sim.hand_root_body
    hand_names = [wrist] + [b for b in sc.hand_body_names if b != wrist]
    refs = _refs(sc, stick, hand_names, **kw)
    fk = ChainFK(stick, sc.dof_names, sc.body_names)
    cols = torch.cat([(~sc.is_hand).nonzero().squeeze(-1), sc.is_hand.nonzero().squeeze(-1)])
    cls = _rig_class() if fixed else HOIEnv
    return cls(cfg, sc, refs, fk.parent_name, cols, pinned=pinned, seed=0)


@pytest.fixture(scope="module")
def env(assets):
    return _make(assets, _cfg())


def _hold_actions(env):
    """Low-level actions that hold the current pose: hand residual 0; body PD target = the pose."""
    sc = env.scene
    theta = sc.state()["joint_q"]
    full = torch.where(sc.is_hand, torch.zeros_like(theta), (theta - sc.limit_centre) / sc.k_s)
    return full[:, env.action_cols]


def test_observation_groups_shapes(env):
    obs = env.get_observations()
    J = env.J
    assert J == 16                                            # wrist + 15 finger bodies
    nb = env.bspec.joints.numel() * 18 + 4                    # phi_b
    nh = 16 * 15                                              # phi_h: 16 hand joints incl. the wrist (issue 13)
    n_ho = 15 + 3 * J + 6 * J + 2 * J + 6 + 3 * (J + 2) + 1 + 1
    assert obs["policy"].shape == (W, nb + nh + n_ho)
    assert obs["prior_body"].shape == (W, nb) and obs["prior_hand"].shape == (W, nh)
    assert obs["targets_gt"].shape == (W, 6) and obs["tguid_active"].shape == (W, 1)
    assert torch.isfinite(obs["policy"]).all()
    # eta (last feature) is one of the six states
    eta = obs["policy"][:, -1] * 5
    assert torch.allclose(eta, eta.round(), atol=1e-5) and (eta >= 0).all() and (eta <= 5).all()


def test_reset_reproduces_the_reference_frame_and_object(env):
    env.reset()
    s = env.scene.state()
    m = env.refs.motion
    f = env.ref_frame
    assert torch.allclose(s["joint_q"], m.joint_q[f], atol=1e-5)
    pos, _ = m.bodies(f)
    assert torch.allclose(s["body_pos"], pos, atol=1e-4)
    # approach phase: frames before the first contact, with a predecessor
    local = f - m.seg_start[env.cmd.clip]
    assert ((local >= 1) & (local < env.refs.first_contact[env.cmd.clip])).all()
    ref = env.refs.ref_object_pose[0, 0]
    assert torch.allclose(s["object_pos"], ref[:3].expand(W, 3), atol=1e-5)
    assert torch.allclose(s["table_pos"], env.refs.table_pose[0, :3].expand(W, 3), atol=1e-5)
    # the box centre behind x_tab: half a thickness below the top centre
    assert torch.allclose(env.cmd.table_centre, s["table_pos"] - torch.tensor([0.0, 0.0, float(env.cmd.table_half[2])]),
                          atol=1e-5)
    assert (env.cmd.tgt_idx == 0).all()


def test_noise_keeps_targets_table_and_hand_reference_consistent_with_the_object(assets):
    """The rigid start jitter (+-5 cm horizontal / +-0.5 rad yaw) moves the object, the table and
    the world-frame trajectory targets together: in the object's frame they are the noise-free
    clip's, up to the +-2 mm per-target noise. On top, the paper's +-30 mm hand-pose reference
    noise shifts the reference *relative to the object* (one shift per world, every joint alike),
    and the policy's observation (g_x) and the position reward see that noisy reference."""
    from fullbody_grasp.tasks.rotations import heading_quat, quat_conj, quat_mul, quat_rotate, quat_rotate_inverse

    e = _make(assets, _cfg(object_pos_noise_m=0.05, object_yaw_noise_rad=0.5, reference_noise_m=0.03,
                           target_noise_m=0.002), n=8)
    s = e.scene.state()
    R, cmd = e.refs, e.cmd
    p0, q0 = R.ref_object_pose[0, 0, :3], R.ref_object_pose[0, 0, 3:]
    po, qo = s["object_pos"], s["object_quat"]
    assert torch.allclose(po, cmd.object_pose[:, :3], atol=1e-5)
    # the jitter is real: translations and turns of the object, horizontal only
    d = po - p0
    assert d[:, :2].norm(dim=-1).max() > 0.01 and d[:, :2].abs().max() <= 0.05 + 1e-6
    assert d[:, 2].abs().max() <= 1e-4
    rel_q = quat_mul(quat_conj(q0).expand(8, 4), qo)
    yaw = 2 * torch.atan2(rel_q[:, 2], rel_q[:, 3])
    assert yaw.abs().max() > 0.05 and yaw.abs().max() <= 0.5 + 1e-4
    assert torch.allclose(rel_q[:, :2], torch.zeros(8, 2), atol=1e-5)        # a turn about the vertical only

    def in_obj(x, pos, quat):   # world points (W, K, 3) -> object frame
        q = quat.unsqueeze(1).expand(-1, x.shape[1], 4)
        return quat_rotate_inverse(q, x - pos.unsqueeze(1))

    W = 8
    one = lambda x: x.expand(W, *x.shape)  # noqa: E731
    for noisy, clean in ((cmd.root_traj, R.root_target[0]), (cmd.wrist_traj, R.wrist_target[0])):
        a = in_obj(noisy, po, qo)
        b = in_obj(one(clean), one(p0), one(q0))
        err = (a - b).norm(dim=-1)
        assert err.max() <= 0.002 * 3 ** 0.5 + 1e-5, err.max()
        assert (noisy - one(clean)).norm(dim=-1).max() > 0.01            # the targets did move in the world
    # the table: same pose relative to the object
    a = in_obj(s["table_pos"].unsqueeze(1), po, qo)
    b = in_obj(one(R.table_pose[0, :3]).unsqueeze(1), one(p0), one(q0))
    assert torch.allclose(a, b, atol=1e-4)
    tq = quat_mul(quat_conj(qo), s["table_quat"])
    tq0 = quat_mul(quat_conj(q0), R.table_pose[0, 3:])
    assert torch.allclose(tq.abs(), tq0.abs().expand(W, 4), atol=1e-4)
    # the hand reference: shifted relative to the object by one +-30 mm offset per world
    shift = cmd.x_bar - one(R.ref_x[0, 0])
    assert torch.allclose(shift, shift[:, :1].expand_as(shift), atol=1e-6)     # a rigid shift of the hand
    assert torch.allclose(shift[:, 0], cmd.hand_noise, atol=1e-6)
    assert shift.abs().max() <= 0.03 + 1e-6 and shift[:, 0].norm(dim=-1).min() > 1e-3
    assert torch.equal(cmd.q_bar, one(R.ref_q[0, 0]))
    # the observation's g_x is the noisy reference minus the hand (root heading frame) ...
    obs = e.obs_policy
    J = e.J
    ho = 15 + 3 * J + 6 * J + 2 * J + 6 + 3 * (J + 2) + 2
    g_x = obs[:, obs.shape[1] - ho + 15: obs.shape[1] - ho + 15 + 3 * J].reshape(W, J, 3)
    hq = heading_quat(s["body_quat"][:, e.bspec.root]).unsqueeze(1).expand(-1, J, 4)
    oqJ = qo.unsqueeze(1).expand(-1, J, 4)
    hand = s["body_pos"][:, e.hand_rows]
    want = quat_rotate_inverse(hq, quat_rotate(oqJ, cmd.x_bar) + po.unsqueeze(1) - hand)
    clean = quat_rotate_inverse(hq, quat_rotate(oqJ, one(R.ref_x[0, 0])) + po.unsqueeze(1) - hand)
    assert torch.allclose(g_x, want, atol=1e-5) and not torch.allclose(g_x, clean, atol=1e-3)
    # ... and r_x rewards that same noisy reference (maximal where the hand sits on it)
    assert torch.allclose(e.reward_terms(s)["r_x"], H_r_x(e, in_obj(hand, po, qo), cmd.x_bar), atol=1e-6)
    # noise=False: the clip's own poses
    e.reset(noise=False)
    s = e.scene.state()
    assert torch.allclose(s["object_pos"], one(p0), atol=1e-5)
    assert torch.allclose(e.cmd.wrist_traj, one(R.wrist_target[0]), atol=1e-6)
    assert torch.equal(e.cmd.x_bar, one(R.ref_x[0, 0]))


def H_r_x(e, x, x_bar):
    """r_x from the config's constants over the hand joints (the stick refs have no fingertips)."""
    from fullbody_grasp.tasks import hoi_terms as H

    r = e.rw.terms["r_x"]
    return H.r_x(x_bar, x, r["beta_x"], r["w_all"], r["alpha_all"], r["alpha_wrist"], e.rw.kernel_as_printed)


def test_hand_reference_noise_is_uniform_30mm_per_axis_relative_to_the_object(env):
    """The hand-pose reference noise drawn by the commands (8000 resets, no simulator): per axis
    uniform on [-30, 30] mm (range, mean, standard deviation 30/sqrt(3) mm, a KS test), independent
    of the scene jitter, the same shift for every joint of a world."""
    from scipy import stats

    from fullbody_grasp.tasks.envs.hoi_commands import HOICommands

    cfg = _cfg(reference_noise_m=0.03, object_pos_noise_m=0.05, object_yaw_noise_rad=0.5)
    n = 8000
    gen = torch.Generator().manual_seed(3)
    cmd = HOICommands(env.refs, cfg.hoi, torch.zeros(n, dtype=torch.long), env.scene.info.table_half_extents, gen, "cpu")
    cmd.resample(torch.ones(n, dtype=torch.bool))
    du = (cmd.x_bar - env.refs.ref_x[0, 0]).double()
    assert torch.allclose(du, du[:, :1].expand_as(du), atol=1e-6)
    u = du[:, 0].numpy()
    assert np.abs(u).max() <= 0.03 + 1e-7 and np.abs(u).max() > 0.0295
    assert np.abs(u.mean(0)).max() < 0.001
    assert np.allclose(u.std(0), 0.03 / math.sqrt(3), rtol=0.03)
    for k in range(3):
        assert stats.kstest(u[:, k], "uniform", args=(-0.03, 0.06)).pvalue > 0.01
    jit = (cmd.object_pose[:, :2] - env.refs.ref_object_pose[0, 0, :2]).numpy()
    assert abs(np.corrcoef(jit[:, 0], u[:, 0])[0, 1]) < 0.05     # drawn independently of the scene jitter


def test_contact_mask_and_position_rewards_at_their_maxima(env):
    env.reset()
    for _ in range(2):
        env.step(_hold_actions(env))
    s = env.scene.state()
    _, _, x_obj, _, f_h = env.hand_state(s)
    c = (f_h > env.rw.contact_force_threshold).float()
    assert (c.sum(-1) > 0).all(), "the overlapping box must touch some finger"
    env.cmd.c_bar.copy_(c)
    env.c_prev.copy_(c)
    env.cmd.x_bar.copy_(x_obj)
    t = env.reward_terms(s)
    assert torch.allclose(t["r_c_mask"], torch.full((W,), 1 - math.exp(-1.6 * 2)), atol=1e-5)
    # at the reference: every joint inside its band, r_x at its maximum 0.5 + 1 (SPEC d.8)
    assert torch.allclose(t["r_x"], torch.full((W,), 0.5 + 1.0), atol=1e-4)
    # no target contact achieved: c_mask = 0
    env.cmd.c_bar.copy_(1 - c)
    env.c_prev.zero_()
    assert torch.allclose(env.reward_terms(s)["r_c_mask"], torch.zeros(W), atol=1e-6)
    env.reset()


def test_task_reward_rises_monotonically_along_a_straight_line_approach(env):
    """The hand moved rigidly along a straight line (wrist path) onto its reference grasp, turning
    0.6 rad into the grasp orientation on the way: every distance term (r_x, r_theta, r_xi) and r_T
    rise monotonically, from the start 36 cm away to the grasp; every term is logged (printed per
    step). States are the simulator's (object, root, velocities) with the hand bodies placed on the
    path; the wrist history follows the path (constant speed: r_reg constant)."""
    from fullbody_grasp.tasks.hoi_reward_table import TERMS
    from fullbody_grasp.tasks.rotations import quat_from_axis_angle, quat_mul, quat_rotate

    env.reset(noise=False)
    s0 = {k: v.clone() for k, v in env.scene.state().items()}
    for k in ("contact_hand_object", "contact_table", "contact_body", "contact_object"):
        s0[k].zero_()                                            # contacts are not this test's point
    cmd, rows = env.cmd, env.hand_rows
    oq = s0["object_quat"].unsqueeze(1).expand(-1, env.J, 4)
    x_ref = quat_rotate(oq, cmd.x_bar) + s0["object_pos"].unsqueeze(1)   # the grasp, world frame
    q_ref = quat_mul(oq, cmd.q_bar)
    w_ref = x_ref[:, :1]
    offset = torch.tensor([0.20, -0.15, 0.25])
    axis = torch.nn.functional.normalize(torch.tensor([0.3, 1.0, 0.2]), dim=0)
    n = 24
    root = s0["body_pos"][:, env.bspec.root]

    def hand_at(u):            # u = remaining fraction of the path (1 = start, 0 = grasp)
        rot = quat_from_axis_angle(axis.expand(W, 3), torch.full((W,), 0.6 * u)).unsqueeze(1).expand(-1, env.J, 4)
        x = w_ref + u * offset + quat_rotate(rot, x_ref - w_ref)
        return x, quat_mul(rot, q_ref)

    rows_log, r_T = [], []
    for k in range(n + 1):
        u = 1.0 - k / n
        x, q = hand_at(u)
        s = dict(s0)
        s["body_pos"], s["body_quat"] = s0["body_pos"].clone(), s0["body_quat"].clone()
        s["body_pos"][:, rows], s["body_quat"][:, rows] = x, q
        for i in range(3):     # wrist history along the path, oldest first (the term appends "now")
            env.hist[:, i] = hand_at(u + (3 - i) / n)[0][:, 0] - root
        t = env.reward_terms(s)
        rows_log.append({name: float(t[name].mean()) for name in (*TERMS, "r_T")})
        r_T.append(rows_log[-1]["r_T"])
    print("\n".join(" ".join(f"{k}={v:.4f}" for k, v in r.items()) for r in rows_log))
    for name in ("r_x", "r_theta", "r_xi", "r_T"):
        v = [r[name] for r in rows_log]
        assert all(b >= a - 1e-5 for a, b in zip(v, v[1:])), (name, v)
    assert r_T[-1] > r_T[0] + 0.5, r_T
    assert abs(rows_log[-1]["r_x"] - 1.5) < 1e-3 and abs(rows_log[-1]["r_theta"] - 1.0) < 1e-3
    env.reset()


def test_pinned_object_stays_free_object_falls_and_terminates(assets):
    cfg = _cfg()
    e = _make(assets, cfg, n=2, gap=0.05)          # box 5 cm below the fingers, nothing under it
    z0 = e.scene.state()["object_pos"][:, 2].clone()
    for _ in range(10):
        e.step(_hold_actions(e))
    assert torch.allclose(e.scene.state()["object_pos"][:, 2], z0, atol=1e-5)
    assert e.eta_buf.max() <= 0.6 + 1e-6            # pinned: never "lifted"
    e.set_pinned(False)
    e.reset()
    dropped = False
    for _ in range(12):
        _, _, dones, ex = e.step(_hold_actions(e))
        dropped |= bool(ex["log"]["HOI/dropped"] > 0)
        if dropped:
            assert dones.all()
            break
    assert dropped, "a free object under nothing must fall and end the episode"


def test_hierarchical_env_adds_the_style_reward(env):
    from fullbody_grasp.rl.hierarchical import FrozenDiscriminator, FrozenPrior
    from fullbody_grasp.compose.hierarchical_hoi import HOIHierarchicalEnv

    torch.manual_seed(0)
    ob, oh = env.obs_prior_body.shape[-1], env.obs_prior_hand.shape[-1]
    nb = int((~env.scene.is_hand).sum())
    body = FrozenPrior(ob + 6, 4, nb, [16], "relu", False)
    hand = FrozenPrior(oh, 4, env.num_actions - nb, [16], "relu", False)
    db = FrozenDiscriminator(env.disc_b_dim, [16], 4, 6, False)
    dh = FrozenDiscriminator(env.disc_h_dim, [16], 4, 0, False)
    h = HOIHierarchicalEnv(env, body, hand, db, dh, 0.9, 0.1, 1e-4)
    assert h.num_actions == 4 + 4 + 6
    obs, r, dones, ex = h.step(torch.zeros(W, h.num_actions))
    assert r.shape == (W,) and torch.isfinite(r).all()
    lg = ex["log"]
    assert abs(float(lg["HOI/r_HO"]) - (0.9 * float(lg["HOI/r_T"]) + 0.1 * float(lg["HOI/r_S"]))) < 1e-4
    assert float(lg["HOI/r_S"]) > 0 and "hoi" not in ex
    assert set(lg) == set(HOIHierarchicalEnv.LOG_KEYS)          # the declared keys, exactly
    assert len(HOIHierarchicalEnv.LOG_KEYS) == len(set(HOIHierarchicalEnv.LOG_KEYS))


def _test_priors(base, latent=4, gain=0.15, seed=0, side=0.3, flat_style=False):
    """Frozen test priors with a known structure. Body prior: the constant action that holds the
    reference pose plus, linear in z_b, latent 0 lowering the right arm (shoulder x hinge, ``gain``
    rad per unit) and the other latents moving it sideways a little; hand prior: 0 (fingers keep
    their pose); random discriminators."""
    from wired_priors import shoulder_latents, wired_priors

    sc = base.scene
    A = shoulder_latents(base, latent, gain, side, seed, ":0", side_per_k=False)
    hold = (base.refs.motion.joint_q[0] - sc.limit_centre) / sc.k_s
    return wired_priors(base, A, hold, latent, flat_style)


def _reach_refs(scene, mjcf, hand_names, delta=0.3, frames=45, first_contact=30):
    """A reaching clip: the stick figure stands (pelvis at rest) and lowers its right arm by
    ``delta`` rad about the shoulder's x hinge over the approach (smoothstep, frames 0 ..
    ``first_contact``), then holds; the box is pinned under the fingers of the final pose (4 mm
    overlap), every finger body a target contact; targets = the root and the wrist there."""
    from fullbody_grasp.tasks.envs.hoi_env import HOIReferences
    from fullbody_grasp.tasks.rotations import quat_conj, quat_mul, quat_rotate_inverse

    fk = ChainFK(mjcf, scene.dof_names, scene.body_names)
    col = _shoulder_x(scene)
    u = np.clip(np.arange(frames) / first_contact, 0.0, 1.0)
    q = np.zeros((frames, scene.num_actions), np.float32)
    q[:, col] = delta * u * u * (3 - 2 * u)
    seg = Segment("reach", np.tile([0.0, 0.0, 0.98], (frames, 1)).astype(np.float32),
                  np.tile([0.0, 0.0, 0.0, 1.0], (frames, 1)).astype(np.float32), q)
    motion = MotionLib([seg], fk, 1 / 30, "cpu", 0)
    rows = [scene.body_names.index(n) for n in hand_names]
    pos, quat = motion.bodies(torch.tensor([first_contact]))
    hp, hq = pos[0, rows], quat[0, rows]
    centre = hp[1:].mean(0)
    centre[2] = hp[1:, 2].min() - 0.008 + 0.004 - BOX / 2
    o_pose = torch.cat([centre, torch.tensor([0.0, 0.0, 0.0, 1.0])])
    oq = o_pose[3:].expand(len(rows), 4)
    J, K = len(rows), 3
    c = torch.ones(J)
    c[0] = 0.0
    root = pos[0, scene.body_names.index("pelvis")]
    return HOIReferences(
        names=["reach"], motion=motion, first_contact=torch.tensor([first_contact]),
        root_target=root.expand(1, K, 3).clone(), wrist_target=hp[0].expand(1, K, 3).clone(),
        n_targets=torch.tensor([K]), ref_x=quat_rotate_inverse(oq, hp - centre)[None, None],
        ref_q=quat_mul(quat_conj(oq), hq)[None, None], ref_c=c[None, None], ref_object_pose=o_pose[None, None],
        n_refs=torch.tensor([1]), table_pose=torch.tensor([[50.0, 0.0, 0.75, 0.0, 0.0, 0.0, 1.0]]))


def _shoulder_x(scene) -> int:
    return [i for i, n in enumerate(scene.dof_names) if n.startswith("right_shoulder")][0]


def _episode_means(env, policy, steps, seed=123):
    """Mean wrist-object distance and r_c,mask of ``policy`` (deterministic) over the second half of
    an episode of ``steps`` policy steps from fresh training starts (the same starts for every
    policy: seeded); the first half is the reach itself."""
    dist, mask = [], []
    with torch.inference_mode():                    # as rsl-rl's rollouts (the scene's buffers stay inference tensors)
        env.base.gen.manual_seed(seed)
        obs = env.reset()
        for _ in range(steps):
            obs, _, _, ex = env.step(policy(obs))
            dist.append(float(ex["log"]["HOI/wrist_object_dist"]))
            mask.append(float(ex["log"]["HOI/r_c_mask"]))
    h = steps // 2
    return sum(dist[h:]) / (steps - h), sum(mask[h:]) / (steps - h)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_stage1_full_learns_to_reach_and_touch_from_the_approach_start(assets, tmp_path, seed):
    """Must-show (issue 12): HOI stage 1 of variant ``full`` (object pinned, w_T r_T + w_S r_S of the
    config, the weighted r_T) trained from where training starts: a random frame of the clip's
    approach phase (the arm 0-0.3 rad short of the grasp: wrist 0-17 cm from it) with the paper's
    noise (config values: start jitter of object, its hand reference and the targets, +-2 mm per
    target). Rig: stick humanoid, pelvis welded; frozen test priors in which z_b moves the arm
    (shoulder; the other latents a little sideways), the hand prior holds the fingers, and the
    discriminators judge every motion alike (r_S constant: test priors have no style). After a short CPU run the trained policy's
    mean wrist-object distance is lower and its r_c,mask higher than the untrained policy's
    (measured 2026-12-20 on the merged issue 22-27 code, 2-core AMD EPYC, ~2 min per seed: seed 0
    0.386 -> 0.161 m, r_c,mask 0.000 -> 0.282; seed 1 0.349 -> 0.160 m, 0.000 -> 0.256. The untrained
    start is farther than the 2026-12-15 measurement (0.185 / 0.195 m) because phi_h gained the wrist
    (issue 13): a wider policy input, so the same seed draws other initial weights)."""
    from fullbody_grasp.rl.hoi_training import train_hoi
    from fullbody_grasp.rl.train import hoi_train_cfg, run_training
    from fullbody_grasp.compose.hierarchical_hoi import HOIHierarchicalEnv

    cfg = load_config("smoke", "full")              # the paper's / config's noise, variant full
    # the reference-frame starts (the approach phase); the T-pose share of training's resets needs the body
    # model's T-pose, which this stick rig has not: tests/tasks/test_hoi_learning.py starts from it
    cfg.hoi = dataclasses.replace(cfg.hoi, episode_seconds=1.0, tpose_start_share=0.0)
    d, stick, _ = assets
    from fullbody_grasp.sim import Scene

    sc = Scene(cfg, stick.parent, d / "objects" / "box", 16, "cpu")
    _weld_root(sc)
    refs, fk, cols = rig_inputs(sc, cfg, stick, _reach_refs)
    from fullbody_grasp.compose.hierarchical_hoi import object_pinned

    base = _rig_class()(cfg, sc, refs, fk.parent_name, cols, pinned=object_pinned(cfg.variant, 1), seed=seed)
    assert base.pinned
    torch.manual_seed(seed)
    priors = _test_priors(base, gain=0.45, seed=0, side=0.15, flat_style=True)   # one task, two training seeds
    r = cfg.hoi.reward
    env = HOIHierarchicalEnv(base, *priors, r.w_task, r.w_style, r.style_eps)
    h = cfg_replace(cfg.hoi, actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64], learning_rate=3e-3,
                    init_std=0.3, num_steps_per_env=8, num_mini_batches=4, num_learning_epochs=8,
                    gamma=0.9, save_interval=1000)
    steps = base.max_episode_length
    torch.manual_seed(seed)
    untrained = run_training(env, hoi_train_cfg(h, env.latent_b, env.latent_h), tmp_path / "u", 0)
    d0, m0 = _episode_means(env, untrained.get_inference_policy("cpu"), steps)
    torch.manual_seed(seed)
    runner = train_hoi(env, h, tmp_path / "s1", total=ITERS_LEARN)
    d1, m1 = _episode_means(env, runner.get_inference_policy("cpu"), steps)
    print(f"seed {seed}: wrist-object distance {d0:.3f} -> {d1:.3f} m, r_c_mask {m0:.3f} -> {m1:.3f}")
    assert d1 < d0 - 0.01, (d0, d1)
    assert m1 > m0 + 0.1, (m0, m1)


ITERS_LEARN = 40


def test_commands_sample_only_clips_of_the_worlds_object():
    """Several objects in one run: each world draws clips of the object it holds; a forced clip of
    another object is an error naming both."""
    from fullbody_grasp.tasks.envs.hoi_commands import HOICommands
    from fullbody_grasp.tasks.envs.hoi_refs import HOIReferences

    C, K, R, J = 5, 2, 1, 3
    obj = torch.tensor([0, 1, 1, 0, 1])
    z = lambda *s: torch.zeros(*s)  # noqa: E731
    q = z(C, R, J, 4)
    q[..., 3] = 1
    pose = z(C, R, 7)
    pose[..., 6] = 1
    tab = z(C, 7)
    tab[:, 6] = 1
    refs = HOIReferences([f"c{k}" for k in range(C)], None, torch.full((C,), 5), z(C, K, 3), z(C, K, 3),
                         torch.full((C,), K), z(C, R, J, 3), q, z(C, R, J), pose, torch.ones(C, dtype=torch.long), tab,
                         obj, ["apple", "mug"])
    cfg = load_config("smoke").hoi
    cmd = HOICommands(refs, cfg, torch.tensor([0, 0, 1, 1, 1, 0]), (0.3, 0.5, 0.025), torch.Generator().manual_seed(0),
                      "cpu")
    seen = set()
    for _ in range(30):
        cmd.resample(torch.ones(6, dtype=torch.bool))
        assert torch.equal(obj[cmd.clip], cmd.object_index)
        seen |= set(cmd.clip.tolist())
    assert seen == set(range(C))
    with pytest.raises(ValueError, match="holds object 'apple' but clip c1 is of 'mug'"):
        cmd.resample(torch.ones(6, dtype=torch.bool), clip=torch.tensor([1, 0, 1, 1, 1, 0]))


def test_stage_split_and_pinning_per_variant():
    from fullbody_grasp.rl.hoi_training import stage_iterations
    from fullbody_grasp.compose.hierarchical_hoi import object_pinned

    h = cfg_replace(load_config("smoke").hoi, max_iterations=10, stage1_fraction=0.3)
    assert (stage_iterations(h, 1), stage_iterations(h, 2)) == (3, 7)
    pinned = {v: (object_pinned(load_config("smoke", v).variant, 1), object_pinned(load_config("smoke", v).variant, 2))
              for v in ("none", "decoupling", "no_tguid", "full")}
    assert pinned == {"none": (False, False), "decoupling": (False, False), "no_tguid": (True, False),
                      "full": (True, False)}
    with pytest.raises(ValueError, match="stage must be 1 or 2"):
        object_pinned(load_config("smoke").variant, 3)


def test_load_hoi_policy_round_trip(env, tmp_path):
    """A trained stage folder -> (build args, policy) giving the runner's deterministic actions."""
    from fullbody_grasp.rl.hoi_training import load_hoi_policy, policy_env_json, train_hoi
    from fullbody_grasp.compose.hierarchical_hoi import HOIHierarchicalEnv

    stage_dir = tmp_path / "stage2"
    torch.manual_seed(0)
    h_env = HOIHierarchicalEnv(env, *_test_priors(env), 0.9, 0.1, 1e-4)
    h_env.meta = {"object": "box", "num_obs": int(env.obs_policy.shape[-1])}
    cfg = load_config("smoke")
    h = cfg_replace(cfg.hoi, actor_hidden_dims=[32], critic_hidden_dims=[32], num_steps_per_env=4, num_mini_batches=1,
                            num_learning_epochs=1, save_interval=100)
    runner = train_hoi(h_env, h, stage_dir, total=1)
    ck = sorted(stage_dir.glob("model_*.pt"))[-1]
    (stage_dir / "env.json").write_text(__import__("json").dumps(
        policy_env_json(h_env, h, cfg.variant, 2, ck.name, tmp_path)))
    args, policy = load_hoi_policy(stage_dir, "cpu")
    assert args["stage"] == 2 and args["object_name"] == "box" and args["variant"] == cfg.variant
    obs = h_env.get_observations()
    expected = runner.get_inference_policy("cpu")(obs)
    assert torch.allclose(policy(obs), expected, atol=1e-6)
    assert policy(obs).shape == (W, h_env.num_actions)
    with pytest.raises(FileNotFoundError, match="env.json"):
        load_hoi_policy(tmp_path / "missing")


# ------------------------------------------------------------------ issue 24: what is tested is trained
def test_evaluation_start_is_a_training_start(assets):
    """The evaluation's start (HOIEvalEnv: ``reset(start=...)`` with the T-pose root, hinges 0, the
    clip's first object and table pose) is exactly a state the training resets produce: a T-pose
    reset (``hoi.tpose_start_share``) without noise gives the same simulator state and the same
    observation; with the training noise the humanoid's state is still the evaluation's. The share
    is what the config says, and the target clock starts at clip frame 0 as in evaluation."""
    e = _make(assets, _cfg(tpose_start_share=1.0), n=W)
    R = e.refs
    one = lambda x: x.expand(W, *x.shape).clone()  # noqa: E731
    start = {"root_pose": one(R.start_root_pose[0]), "joint_q": torch.zeros(W, e.scene.num_actions),
             "object_pose": one(R.start_object_pose[0]), "table_pose": one(R.table_pose[0])}
    o_eval = e.reset(None, clip=torch.zeros(W, dtype=torch.long), ref=torch.zeros(W, dtype=torch.long), noise=False,
                     start=start, guided=False)
    s_eval = {k: v.clone() for k, v in e.scene.state().items() if torch.is_tensor(v)}
    o_train = e.reset(None, noise=False, guided=False)            # training's own draw, share 1.0
    s_train = e.scene.state()
    assert bool(e.tpose.all()) and bool((e.cmd.frame == 0).all())
    for k in ("root_pos", "root_quat", "joint_q", "joint_qd", "body_pos", "body_quat", "object_pos", "object_quat",
              "table_pos", "table_quat", "body_lin_vel"):
        assert torch.allclose(s_train[k], s_eval[k], atol=1e-6), k
    assert s_train["joint_q"].abs().max() == 0 and s_train["joint_qd"].abs().max() == 0
    assert torch.allclose(o_train["policy"], o_eval["policy"], atol=1e-5)
    # with the training noise: the humanoid starts exactly there, the scene is jittered around it
    e2 = _make(assets, _cfg(tpose_start_share=1.0, object_pos_noise_m=0.05, reference_noise_m=0.03), n=W)
    s = e2.scene.state()
    assert torch.allclose(s["root_pos"], s_eval["root_pos"], atol=1e-6) and s["joint_q"].abs().max() == 0
    # the share: about a quarter of 4 x 200 resets start in the T-pose, the rest from approach frames
    e3 = _make(assets, _cfg(tpose_start_share=0.25), n=W)
    n_tp = 0
    for _ in range(200):
        e3.reset()
        n_tp += int(e3.tpose.sum())
        app = ~e3.tpose
        if bool(app.any()):   # approach resets: at a reference frame (not the T-pose), clock at that frame
            assert bool((e3.cmd.frame[app] > 0).all())
    assert abs(n_tp / 800 - 0.25) < 0.05, n_tp


def test_target_schedule_on_a_scripted_wrist_path(env):
    """Targets start after the grasp (contact, at or after the clip's first target frame), count as
    reached within 12 cm, are dropped after 0.2 s (6 policy frames): the training commands
    (``HOICommands.advance``) on a scripted wrist path give the hand-computed counts, the same as
    the TTR metric (``eval.metrics.ttr_sequential``) started at the grasp frame; guidance
    (``tguid_active``) switches on at the same step."""
    from fullbody_grasp.eval import metrics as M
    from fullbody_grasp.tasks.envs.hoi_commands import HOICommands

    cfg = _cfg()
    n = 3
    cmd = HOICommands(env.refs, cfg.hoi, torch.zeros(n, dtype=torch.long), env.scene.info.table_half_extents,
                      torch.Generator().manual_seed(0), "cpu")
    cmd.resample(torch.ones(n, dtype=torch.bool), noise=False)
    T = torch.tensor([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0], [0.6, 0.0, 1.0]])
    cmd.wrist_traj.copy_(T.expand(n, 3, 3))
    cmd.tgt_frames.copy_(torch.tensor([4, 6, 8]).expand(n, 3))
    cmd.n_tgt.fill_(3)
    far = torch.tensor([0.0, 0.5, 1.0])
    # world 0: far until frame 5, on T0 from frame 6, jumps 10 cm from T2 at frame 15; contact from frame 8
    # world 1: on T0 from frame 1, never in contact (no schedule, no targets reached)
    # world 2: contact from frame 6, wrist stays far: every target dropped (frames 11, 17, 23)
    def wrist_at(f):
        w0 = far if f < 6 else (T[0] if f < 15 else T[2] + torch.tensor([0.0, 0.1, 0.0]))
        return torch.stack([w0, T[0], far])

    contact_from = torch.tensor([8, 10 ** 6, 6])
    idx_at, path = {}, []
    for f in range(1, 30):
        w = wrist_at(f)
        path.append(w)
        cmd.advance(w, f >= contact_from, 0.12, 6)
        assert int(cmd.frame[0]) == f
        idx_at[f] = cmd.tgt_idx.tolist()
        if f == 7:
            assert cmd.tgt_started.tolist() == [False, False, True]
        if f == 8:
            assert cmd.tgt_started.tolist() == [True, False, True]
    # world 0: starts at 8 on T0 -> reached at 8; T1 current 9..14 -> dropped at 14; T2 current from
    # 15, wrist 10 cm from it -> reached at 15
    assert idx_at[8][0] == 1 and idx_at[13][0] == 1 and idx_at[14][0] == 2 and idx_at[15][0] == 3
    # world 2: T0 current 6..11 -> dropped at 11, T1 12..17, T2 18..23
    assert [idx_at[f][2] for f in (10, 11, 16, 17, 22, 23)] == [0, 1, 1, 2, 2, 3]
    assert cmd.n_reached.tolist() == [2, 0, 0] and cmd.tgt_idx.tolist() == [3, 0, 3]
    wp = torch.stack(path, 1).numpy()                        # (3, 29, 3): frames 1..29 -> index f - 1
    pad = np.concatenate([wp[:, :1], wp], 1)                 # frame 0 in front (never scored)
    assert M.ttr_sequential(pad[0], T.numpy(), 8, 30.0, 0.12, 0.2) == (2, 3)
    assert M.ttr_sequential(pad[2], T.numpy(), 6, 30.0, 0.12, 0.2) == (0, 3)
    # guidance: on for a guided episode exactly when the schedule runs
    e = env
    e.reset(guided=True)
    assert float(e.get_observations()["tguid_active"].sum()) == float(e.cmd.tgt_started.sum())


@pytest.mark.parametrize("pinned", [True, False])
def test_step_outputs_match_the_golden_file(assets, pinned):
    """Reward, dones, time-outs, every observation group and each r_T term (raw and weighted) of 6 steps
    on a fixed seed are byte-identical to tests/golden/env_steps.json (issue 26)."""
    from env_golden import check_golden, step_record
    from fullbody_grasp.tasks.hoi_reward_table import TERMS

    e = _make(assets, _cfg(tpose_start_share=0.5, reference_noise_m=0.03, target_noise_m=0.002), pinned=pinned,
              n_clips=2)
    logged = [f"HOI/{t}" for t in TERMS] + [f"HOI/weighted/{t}" for t in TERMS] + ["HOI/r_T", "HOI/r_c"]
    check_golden(f"hoi_{'pinned' if pinned else 'free'}", step_record(e, steps=8, logged=logged))


def test_a_new_reward_term_is_one_function_and_one_block(assets):
    """Issue 26: a function registered for the hoi env (tasks.terms.reward_term) plus its block in
    hoi.reward.terms joins r_T: logged raw/weighted/per episode, r_T larger by exactly weight x value."""
    from term_probe import check_added_term

    def make(cfg):
        return _make(assets, _replace_hoi(cfg))

    check_added_term(make, "hoi", "hoi.reward", "HOI/", "x")


def _replace_hoi(cfg):
    """``_cfg``'s noise-free settings on a given config."""
    cfg.hoi = cfg_replace(cfg.hoi, reference_noise_m=0.0, target_noise_m=0.0, object_pos_noise_m=0.0,
                          object_yaw_noise_rad=0.0, tpose_start_share=0.0)
    return cfg


def test_observation_groups_are_named_pieces(env):
    """Every observation group is a list of named pieces (hoi_observations.observation_groups): the policy
    group's layout is (phi_b, phi_h, T_o, g_x, g_theta, g_c, g_xi, f, x_tab, eta) with the paper's sizes,
    and its slices hold what the other groups hold."""
    obs = env.get_observations()
    lay = env.obs_layout("policy")
    J = env.J
    assert list(lay) == ["phi_b", "phi_h", "T_o", "g_x", "g_theta", "g_c", "g_xi", "f", "x_tab", "eta"]
    sizes = {k: s.stop - s.start for k, s in lay.items()}
    assert sizes == {"phi_b": env.bspec.joints.numel() * 18 + 4, "phi_h": 16 * 15, "T_o": 15, "g_x": 3 * J,
                     "g_theta": 6 * J, "g_c": 2 * J, "g_xi": 6, "f": 3 * (J + 2), "x_tab": 1, "eta": 1}
    assert lay["eta"].stop == obs["policy"].shape[1]
    assert torch.equal(obs["policy"][:, lay["phi_b"]], obs["prior_body"])
    assert torch.equal(obs["policy"][:, lay["phi_h"]], obs["prior_hand"])
    assert torch.equal(obs["policy"][:, lay["eta"]].squeeze(-1), env.eta_buf)
    assert list(env.obs_layout("targets_gt")) == ["targets"]
