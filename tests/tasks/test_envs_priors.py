"""Prior environments on the warp CPU scene with small stand-in assets (4 worlds):
FK = simulator body poses, reference-state init reproduces the reference frame (joint angles,
body poses, features = the demo features), step shapes and finite values, body-prior reward at
its target = the hand-computed maximum, fall termination, demo pairs; the hand prior observes
the wrist (theta_h over 16 joints); the body prior's default targets are random, not the
reference motion's; every env logs exactly its declared LOG_KEYS."""
import math

import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object
from fullbody_grasp.tasks.envs import env_from_segments
from fullbody_grasp.tasks.envs.base import check_device
from fullbody_grasp.tasks.envs.kinematics import ChainFK
from fullbody_grasp.tasks.envs.testing import sine_segments, stick_humanoid_mjcf

torch.set_num_threads(1)
W = 4


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    d = tmp_path_factory.mktemp("envs")
    cfg = load_config("smoke")
    primitive_object(d / "objects" / "box", cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    hand = hand_mjcf(d / "hand" / "humanoid.xml", n_fingers=5, root_z=1.0)
    stick = stick_humanoid_mjcf(d / "stick" / "humanoid.xml")
    return cfg, d, hand, stick


@pytest.fixture(scope="module")
def hand_env(assets):
    from fullbody_grasp.sim import Scene

    cfg, d, hand, _ = assets
    sc = Scene(cfg, hand.parent, d / "objects" / "box", W, "cpu", hand_only=True)
    return env_from_segments("hand", cfg, sc, hand, sine_segments(sc.num_actions, frames=30, amplitude=0.3, seed=1))


@pytest.fixture(scope="module")
def body_env(assets):
    from fullbody_grasp.sim import Scene

    cfg, d, _, stick = assets
    sc = Scene(cfg, stick.parent, d / "objects" / "box", W, "cpu")
    return env_from_segments("body", cfg, sc, stick, sine_segments(sc.num_actions, frames=30, amplitude=0.1, seed=2))


def _close(a, b, tol=1e-4):
    return torch.allclose(a, b, atol=tol), (a - b).abs().max()


def test_fk_matches_simulator_body_poses(assets):
    from fullbody_grasp.sim import Scene

    cfg, d, hand, _ = assets
    sc = Scene(cfg, hand.parent, d / "objects" / "box", 2, "cpu")
    fk = ChainFK(hand, sc.dof_names, sc.body_names)
    g = torch.Generator().manual_seed(0)
    q = (torch.rand(2, sc.num_actions, generator=g) - 0.5) * 0.8
    rp = torch.tensor([[0.1, 0.2, 0.5], [-0.3, 0.0, 0.9]])
    rq = torch.nn.functional.normalize(torch.rand(2, 4, generator=g), dim=-1)
    sc.reset(root_pose=torch.cat([rp, rq], 1), joint_q=q)
    s = sc.state()
    P, Q = fk.fk(rp, rq, q)
    assert _close(P, s["body_pos"], 1e-5)[0]
    same = torch.minimum((Q - s["body_quat"]).abs().amax(-1), (Q + s["body_quat"]).abs().amax(-1))
    assert same.max() < 1e-5


@pytest.mark.parametrize("which", ["hand", "body"])
def test_reference_state_init_reproduces_the_reference_frame(which, hand_env, body_env):
    env = hand_env if which == "hand" else body_env
    mask = torch.ones(W, dtype=torch.bool)
    env._reset_worlds(mask)
    s = env.scene.state()
    f = env.ref_frame
    ok, err = _close(s["joint_q"], env.motion.joint_q[f])
    assert ok, err
    pos, quat = env.motion.bodies(f)
    ok, err = _close(s["body_pos"], pos)
    assert ok, err
    # the features of the reset state (with the reference frame f-1 as predecessor) = the demo features
    pp, pq = env.motion.bodies(f - 1)
    _, d_sim = env.features(s["body_pos"], s["body_quat"], env.prev_pos, env.prev_quat)
    _, d_ref = env.features(pos, quat, pp, pq)
    ok, err = _close(d_sim, d_ref, 1e-3)
    assert ok, err


@pytest.mark.parametrize("which", ["hand", "body"])
def test_step_shapes_finite_and_extras(which, hand_env, body_env):
    env = hand_env if which == "hand" else body_env
    obs = env.get_observations()["policy"]
    g = torch.Generator().manual_seed(0)
    for _ in range(3):
        a = 0.3 * torch.randn(W, env.num_actions, generator=g)
        obs, rew, dones, ex = env.step(a)
        assert obs["policy"].shape == (W, obs["policy"].shape[1]) and torch.isfinite(obs["policy"]).all()
        assert rew.shape == (W,) and dones.shape == (W,) and torch.isfinite(rew).all()
        assert ex["ase"]["disc_obs"].shape == (W, env.disc_obs_dim) and torch.isfinite(ex["ase"]["disc_obs"]).all()
        assert ex["time_outs"].dtype == torch.bool
    assert env.sample_demo_pairs(7).shape == (7, env.disc_obs_dim)
    if which == "hand":
        n = env.scene.num_actions
        # phi_h: the paper's 16 hand joints (wrist + 15 finger joints) x (6 + 6 + 3);
        # phi_h^D: 16 x 12 + 5 fingertips x 3
        assert env.num_actions == n and env.obs_buf.shape[1] == 16 * 15 and env.disc_feat_dim == 16 * 12 + 15
        assert (rew == 0).all()                 # no task reward: ASE rewards only
    else:
        J = env.bspec.joints.numel()              # 21 stick bodies below the root incl. the right wrist
        assert J == 21 and env.obs_buf.shape[1] == J * 18 + 4 + 6
        assert env.disc_feat_dim == J * 12 + 10 * 3 + 4
        assert env.num_actions == env.scene.num_actions - 48 and ex["ase"]["enc_cond"].shape == (W, 6)


def test_disc_pair_first_half_is_the_previous_second_half(hand_env):
    env = hand_env
    a = torch.zeros(W, env.num_actions)
    _, _, d1, ex1 = env.step(a)
    _, _, _, ex2 = env.step(a)
    D = env.disc_feat_dim
    keep = d1 == 0
    assert torch.allclose(ex2["ase"]["disc_obs"][keep, :D], ex1["ase"]["disc_obs"][keep, D:], atol=1e-6)


def test_body_reward_at_target_is_the_hand_computed_maximum(body_env):
    env = body_env
    s = env.scene.state()
    pos, quat = s["body_pos"].clone(), s["body_quat"].clone()
    env.target_root.copy_(pos[:, env.bspec.root])
    env.target_wrist.copy_(pos[:, env.bspec.wrist])
    r, fell, log = env._task(pos, quat, pos, quat)         # at the targets, wrist at rest
    # on target: 1 + 1 (SPEC d.8, band kernel) + r_reg = 1 - exp(0 - 0.8)
    expected = 2.0 + 1 - math.exp(-0.8)
    assert torch.allclose(r, torch.full((W,), expected), atol=1e-5)
    # a root target 1 m away: its term drops to exp(-2.0 (1 - 0.2))
    env.target_root.add_(torch.tensor([1.0, 0.0, 0.0]))
    r2, _, _ = env._task(pos, quat, pos, quat)
    assert torch.allclose(r - r2, torch.full((W,), 1.0 - math.exp(-1.6)), atol=1e-5)


def test_fall_terminates(body_env):
    env = body_env
    s = env.scene.state()
    pos, quat = s["body_pos"].clone(), s["body_quat"].clone()
    pos[0, env.bspec.root, 2] = env.fall_height - 0.01
    pos[1, env.bspec.root, 2] = env.fall_height + 0.01
    _, fell, _ = env._task(pos, quat, pos, quat)
    assert fell[0] and not fell[1]


def test_body_prior_holds_the_hand_and_acts_on_the_body(body_env):
    env = body_env
    a = torch.zeros(W, env.num_actions)
    full = env._scene_actions(a).clone()
    theta = env.scene.state()["joint_q"]
    hand = env.scene.is_hand
    # hand DoF: theta + k_s a = the held reference pose; body DoF: the policy's (zero) action
    assert torch.allclose((theta + env.scene.k_s * full)[:, hand], env.hold_q[:, hand], atol=1e-5)
    assert (full[:, ~hand] == 0).all()


def test_cuda_requested_without_cuda_fails_clearly():
    if torch.cuda.is_available():
        pytest.skip("CUDA present")
    with pytest.raises(RuntimeError, match="CUDA is not available"):
        check_device("cuda")
    assert check_device("cpu") == "cpu"


def test_hand_prior_observes_the_wrist(hand_env):
    """theta_h starts with the wrist's parent-relative rotation: turning only the wrist's hinges
    (fingers unchanged) changes phi_h's first 6D block and phi_h^D, and the theta_h joints are
    the wrist + the 15 finger bodies."""
    env = hand_env
    sc = env.scene
    names = sc.body_names
    joints = [names[i] for i in env.spec.joints.tolist()]
    assert joints[0] == env.cfg_full.sim.hand_root_body and len(joints) == 16
    assert set(joints) == set(sc.hand_body_names)
    wrist_dofs = [i for i, d in enumerate(sc.dof_names) if d.startswith(env.cfg_full.sim.hand_root_body)]
    assert len(wrist_dofs) == 3, sc.dof_names
    q = torch.zeros(W, sc.num_actions)
    sc.reset(joint_q=q)
    s0 = sc.state()
    phi0, d0 = env.features(s0["body_pos"], s0["body_quat"], s0["body_pos"], s0["body_quat"])
    q[:, wrist_dofs] = torch.tensor([0.4, -0.3, 0.2])
    sc.reset(joint_q=q)
    s1 = sc.state()
    phi1, d1 = env.features(s1["body_pos"], s1["body_quat"], s1["body_pos"], s1["body_quat"])
    assert (phi1[:, :6] - phi0[:, :6]).abs().max() > 0.1            # the wrist's theta_h block moved
    assert torch.allclose(phi1[:, 6:16 * 6], phi0[:, 6:16 * 6], atol=1e-4)   # fingers' local rotations did not
    assert (d1 - d0).abs().max() > 0.1
    env._reset_worlds(torch.ones(W, dtype=torch.bool))


def test_body_prior_targets_are_random_by_default(body_env):
    """Under the default config the targets are not the reference motion's: their distance from
    the root spans the configured 0-2 m, they differ from the lookahead reference positions, and
    they are resampled within the configured interval."""
    env = body_env
    pe = env.cfg_full.prior_env
    assert pe.target_source == "random" and env.target_source == "random"
    b, w = env.bspec.root, env.bspec.wrist
    dists, ref_gap, changes = [], [], 0
    prev = env.target_root.clone()
    a = torch.zeros(W, env.num_actions)
    steps = int(pe.target_resample_max_s * env.cfg_full.sim.policy_hz) + 2
    for _ in range(steps):
        env.step(a)
        s = env.scene.state()
        tp, _ = env.motion.bodies(env.motion.offset(env.ref_frame, env.lookahead))
        ref_gap.append((env.target_root - tp[:, b]).norm(dim=-1))
        new = (env.target_root - prev).norm(dim=-1) > 1e-6
        changes += int(new.sum())
        # a fresh target lies at U(min, max) horizontal distance from the root it was drawn from
        dists.append((env.target_root[new, :2] - s["body_pos"][new, b, :2]).norm(dim=-1))
        prev = env.target_root.clone()
        # wrist target within reach of the shoulder's place at the root target
        assert ((env.target_wrist - env.target_root).norm(dim=-1) < 1.5).all()
    d = torch.cat(dists)
    assert d.numel() >= W and (d >= pe.target_root_min_m - 1e-4).all() and (d <= pe.target_root_max_m + 1e-4).all()
    assert torch.cat(ref_gap).median() > 0.2                            # not the reference lookahead
    assert changes >= W                                                 # every world resampled at least once
    env._reset_worlds(torch.ones(W, dtype=torch.bool))


def test_body_prior_reference_targets_remain_an_option(assets):
    import dataclasses

    from fullbody_grasp.sim import Scene

    cfg, d, _, stick = assets
    c2 = dataclasses.replace(cfg, prior_env=dataclasses.replace(cfg.prior_env, target_source="reference"))
    sc = Scene(c2, stick.parent, d / "objects" / "box", 2, "cpu")
    env = env_from_segments("body", c2, sc, stick, sine_segments(sc.num_actions, frames=30, amplitude=0.1, seed=2))
    tp, _ = env.motion.bodies(env.motion.offset(env.ref_frame, env.lookahead))
    assert torch.allclose(env.target_root, tp[:, env.bspec.root])
    with pytest.raises(ValueError, match="target_source"):
        bad = dataclasses.replace(cfg, prior_env=dataclasses.replace(cfg.prior_env, target_source="lookahead"))
        env_from_segments("body", bad, sc, stick, sine_segments(sc.num_actions, frames=30, amplitude=0.1, seed=2))


@pytest.mark.parametrize("which", ["hand", "body"])
def test_env_logs_exactly_its_declared_log_keys(which, hand_env, body_env):
    env = hand_env if which == "hand" else body_env
    _, _, _, ex = env.step(torch.zeros(W, env.num_actions))
    assert tuple(ex["log"]) == type(env).LOG_KEYS


def test_stale_hand_prior_env_json_fails_clearly(hand_env):
    """A hand prior trained on the old 15-joint features (no wrist) is refused with the fix named;
    the current env's own env.json passes."""
    from fullbody_grasp.compose.hierarchical_hoi import check_prior_dims, prior_env_json

    info = prior_env_json("hand", hand_env, 8)
    assert info["hand_joints"][0] == hand_env.cfg_full.sim.hand_root_body and len(info["hand_joints"]) == 16
    check_prior_dims("hand", info, hand_env, "priors/hand")
    stale = {**info, "num_obs": 15 * 15, "disc_obs_dim": 2 * (15 * 12 + 15)}
    stale.pop("hand_joints")
    with pytest.raises(ValueError, match="retrain the hand prior"):
        check_prior_dims("hand", stale, hand_env, "priors/hand")


@pytest.mark.parametrize("which", ["hand", "body", "fullbody"])
def test_step_outputs_match_the_golden_file(which, assets):
    """Reward, dones, time-outs, observations and the task-reward logs of 6 steps on a fixed seed are
    byte-identical to tests/golden/env_steps.json (issue 26: the term table must not move a number)."""
    from env_golden import check_golden, step_record
    from fullbody_grasp.sim import Scene

    cfg, d, hand, stick = assets
    mjcf = hand if which == "hand" else stick
    sc = Scene(cfg, mjcf.parent, d / "objects" / "box", W, "cpu", hand_only=which == "hand")
    amp, seed = (0.3, 1) if which == "hand" else (0.1, 2)
    env = env_from_segments(which, cfg, sc, mjcf, sine_segments(sc.num_actions, frames=30, amplitude=amp, seed=seed))
    logged = ("/body/r_xi", "/body/r_reg") if which != "hand" else ()
    check_golden(f"prior_{which}", step_record(env, logged=logged))


@pytest.mark.parametrize("which,terms_env,section,prefix", [("hand", "hand_prior", "hand_prior_reward", "/hand/"),
                                                            ("body", "body_prior", "body_prior_reward", "/body/"),
                                                            ("fullbody", "body_prior", "body_prior_reward", "/body/")])
def test_a_new_reward_term_is_one_function_and_one_block(which, terms_env, section, prefix, assets):
    """Issue 26: registering a function (tasks.terms.reward_term) and adding its block to
    <section>.terms puts it in the env's reward; its raw/weighted/episode values are logged and the
    reward grows by exactly weight x value (term_probe.check_added_term)."""
    from fullbody_grasp.sim import Scene
    from term_probe import check_added_term

    _, d, hand, stick = assets
    mjcf = hand if which == "hand" else stick

    def make(cfg):
        sc = Scene(cfg, mjcf.parent, d / "objects" / "box", W, "cpu", hand_only=which == "hand")
        return env_from_segments(which, cfg, sc, mjcf, sine_segments(sc.num_actions, frames=30, amplitude=0.1, seed=2))

    check_added_term(make, terms_env, section, prefix, "body_pos")


def test_prior_observations_are_named_pieces(body_env, hand_env):
    """The policy observation of a prior is its list of named pieces (tasks.terms.ObsGroup): the layout's
    slices cover the vector in order and hold the pieces the env computes."""
    lay = body_env.obs_layout()
    assert list(lay) == ["phi_b", "targets"] and lay["targets"] == slice(body_env.obs_buf.shape[1] - 6, body_env.obs_buf.shape[1])
    assert torch.equal(body_env.obs_buf[:, lay["targets"]], body_env.goal_buf)
    assert list(hand_env.obs_layout()) == ["phi_h"] and hand_env.obs_layout()["phi_h"].stop == hand_env.obs_buf.shape[1]
