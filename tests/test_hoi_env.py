"""The hand-object interaction env (tasks/envs/hoi_env.py) on the warp CPU scene with the stick
humanoid and a box: observation-group shapes (phi_ho laid out as the paper lists it), reset =
the reference frame and the reference object/table pose, reward terms wired (contact mask,
position reward at their maxima), pinned vs free object and the drop termination, the style
reward from the discriminators, and the must-show learning test: a tiny stage-1 run (object pinned)
raises the contact-mask reward."""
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
    h = dict(reference_noise_m=0.0, target_noise_m=0.0, object_pos_noise_m=0.0, object_yaw_noise_rad=0.0)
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
        table_pose=rep(table, 7))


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
    nh = 15 * 15                                              # phi_h
    n_ho = 15 + 3 * J + 6 * J + 2 * J + 6 + 3 * (J + 2) + 1 + 1
    assert obs["policy"].shape == (W, nb + nh + n_ho)
    assert obs["prior_body"].shape == (W, nb) and obs["prior_hand"].shape == (W, nh)
    assert obs["targets_gt"].shape == (W, 6) and obs["tguid_active"].shape == (W, 1)
    assert torch.isfinite(obs["policy"]).all()
    # eta (last feature) is one of the six states
    eta = obs["policy"][:, -1] * 5
    assert torch.allclose(eta, eta.round(), atol=1e-5) and (eta >= 0).all() and (eta <= 5).all()


def test_reset_reproduces_the_reference_frame_and_object(env):
    env._reset_worlds(torch.ones(W, dtype=torch.bool))
    s = env.scene.state()
    m = env.refs.motion
    f = env.ref_frame
    assert torch.allclose(s["joint_q"], m.joint_q[f], atol=1e-5)
    pos, _ = m.bodies(f)
    assert torch.allclose(s["body_pos"], pos, atol=1e-4)
    # approach phase: frames before the first contact, with a predecessor
    local = f - m.seg_start[env.clip]
    assert ((local >= 1) & (local < env.refs.first_contact[env.clip])).all()
    ref = env.refs.ref_object_pose[0, 0]
    assert torch.allclose(s["object_pos"], ref[:3].expand(W, 3), atol=1e-5)
    assert torch.allclose(s["table_pos"], env.refs.table_pose[0, :3].expand(W, 3), atol=1e-5)
    # the box centre behind x_tab: half a thickness below the top centre
    assert torch.allclose(env.table_centre, s["table_pos"] - torch.tensor([0.0, 0.0, float(env.table_half[2])]),
                          atol=1e-5)
    assert (env.tgt_idx == 0).all()


def test_noise_moves_object_and_table_together(assets):
    e = _make(assets, _cfg(object_pos_noise_m=0.05, object_yaw_noise_rad=0.5, reference_noise_m=0.03,
                           target_noise_m=0.002))
    s = e.scene.state()
    ref = e.refs.ref_object_pose[0, 0]
    d_obj = s["object_pos"] - ref[:3]
    d_tab = s["table_pos"] - e.refs.table_pose[0, :3]
    assert torch.allclose(d_obj, d_tab, atol=1e-5) and d_obj[:, :2].abs().max() > 1e-3
    assert d_obj[:, :2].abs().max() <= 0.05 + 1e-6 and d_obj[:, 2].abs().max() < 1e-6
    dx = (e.x_bar - e.refs.ref_x[0, 0]).abs()
    assert dx.max() <= 0.03 + 1e-6 and dx.max() > 1e-3
    dt = (e.root_traj - e.refs.root_target[0]).abs()
    assert dt.max() <= 0.002 + 1e-6


def test_contact_mask_and_position_rewards_at_their_maxima(env):
    env._reset_worlds(torch.ones(W, dtype=torch.bool))
    for _ in range(2):
        env.step(_hold_actions(env))
    s = env.scene.state()
    _, _, x_obj, _, f_h = env._hand(s)
    c = (f_h > env.rw.contact_force_threshold).float()
    assert (c.sum(-1) > 0).all(), "the overlapping box must touch some finger"
    env.c_bar.copy_(c)
    env.c_prev.copy_(c)
    env.x_bar.copy_(x_obj)
    t = env.reward_terms(s)
    assert torch.allclose(t["r_c_mask"], torch.full((W,), 1 - math.exp(-1.6 * 2)), atol=1e-5)
    bx, J = env.rw.beta_x, env.J
    assert torch.allclose(t["r_x"], torch.full((W,), 0.5 * math.exp(1.25 * J * bx) + math.exp(1.5 * bx)), atol=1e-4)
    # no target contact achieved: c_mask = 0
    env.c_bar.copy_(1 - c)
    env.c_prev.zero_()
    assert torch.allclose(env.reward_terms(s)["r_c_mask"], torch.zeros(W), atol=1e-6)
    env._reset_worlds(torch.ones(W, dtype=torch.bool))


def test_pinned_object_stays_free_object_falls_and_terminates(assets):
    cfg = _cfg()
    e = _make(assets, cfg, n=2, gap=0.05)          # box 5 cm below the fingers, nothing under it
    z0 = e.scene.state()["object_pos"][:, 2].clone()
    for _ in range(10):
        e.step(_hold_actions(e))
    assert torch.allclose(e.scene.state()["object_pos"][:, 2], z0, atol=1e-5)
    assert e.eta_buf.max() <= 0.6 + 1e-6            # pinned: never "lifted"
    e.set_pinned(False)
    e._reset_worlds(torch.ones(2, dtype=torch.bool))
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
    from fullbody_grasp.tasks.envs.hoi_env import HOIHierarchicalEnv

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


def _test_priors(base, latent=4, gain=0.15, seed=0):
    """Frozen test priors with a known structure. Body prior: the constant action that holds the
    reference pose plus, linear in z_b, latent 0 lowering the right arm (shoulder x hinge, ``gain``
    rad per unit) and the other latents moving it sideways a little; hand prior: 0 (fingers keep
    their pose); random discriminators."""
    from fullbody_grasp.rl.hierarchical import FrozenDiscriminator, FrozenPrior

    sc = base.scene
    g = torch.Generator().manual_seed(seed)
    ob, oh = base.obs_prior_body.shape[-1] + 6, base.obs_prior_hand.shape[-1]
    body_dofs = base.action_cols[: int((~sc.is_hand).sum())]
    hand_dofs = base.action_cols[body_dofs.numel():]
    names = [sc.dof_names[i] for i in body_dofs.tolist()]
    A = torch.zeros(len(names), latent)
    for r, n in enumerate(names):
        if n.startswith("right_shoulder"):
            A[r, 1:] = 0.3 * gain * (2 * torch.rand(latent - 1, generator=g) - 1)
            if n.endswith(":0"):
                A[r, 0] = gain / float(sc.k_s[body_dofs[r]])
    body = FrozenPrior(ob, latent, body_dofs.numel(), [2 * latent], "relu", False)
    hold = (base.refs.motion.joint_q[0] - sc.limit_centre) / sc.k_s
    eye = torch.eye(latent)
    with torch.no_grad():
        for p in body.parameters():
            p.zero_()
        body.actor.mlp[0].weight[:, ob:] = torch.cat([eye, -eye])
        body.actor.mlp[2].weight.copy_(torch.cat([A, -A], 1))
        body.actor.mlp[2].bias.copy_(hold[body_dofs])
    hand = FrozenPrior(oh, latent, hand_dofs.numel(), [2], "relu", False)
    with torch.no_grad():
        for p in hand.parameters():
            p.zero_()
    db = FrozenDiscriminator(base.disc_b_dim, [16], latent, 6, False)
    dh = FrozenDiscriminator(base.disc_h_dim, [16], latent, 0, False)
    return body, hand, db, dh


def test_stage1_learns_to_touch_the_object(assets, tmp_path):
    """Must-show: a tiny stage-1 run (object pinned 1 cm below the wrist, pelvis welded, frozen
    test priors in which z_b can lower the arm) raises the contact-mask reward (wrist = the target
    contact) above its starting value."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from fullbody_grasp.rl.hoi import train_hoi
    from fullbody_grasp.tasks.envs.hoi_env import HOIHierarchicalEnv

    torch.manual_seed(0)
    cfg = _cfg(episode_seconds=0.5)
    base = _make(assets, cfg, n=16, gap=0.01, fixed=True, wrist_only=True)
    assert base.pinned
    env = HOIHierarchicalEnv(base, *_test_priors(base), 1.0, 0.0, 1e-4)
    h = cfg_replace(cfg.hoi, actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64], learning_rate=3e-3,
                            init_std=0.3, num_steps_per_env=8, num_mini_batches=2, num_learning_epochs=4,
                            gamma=0.9, save_interval=100)
    n = 20
    train_hoi(env, h, tmp_path / "s1", total=n)
    ea = EventAccumulator(str(tmp_path / "s1"))
    ea.Reload()
    v = [e.value for e in ea.Scalars("HOI/r_c_mask")]
    assert len(v) == n
    start, end = sum(v[:3]) / 3, sum(v[-4:]) / 4
    assert end > start + 0.1, v


def test_stage_split_and_pinning_per_variant():
    from fullbody_grasp.rl.hoi import stage_iterations
    from fullbody_grasp.tasks.envs.hoi_env import object_pinned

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
    from fullbody_grasp.rl.hoi import load_hoi_policy, policy_env_json, train_hoi
    from fullbody_grasp.tasks.envs.hoi_env import HOIHierarchicalEnv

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
