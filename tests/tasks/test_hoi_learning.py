"""Learning evidence for the hand-object policy with the configured optimiser (issue 24).

Slow CPU test: HOI stage 1 (object pinned) trained with ``configs/base.yaml``'s PPO settings for the
hand-object policy (lr, gamma, lambda, epochs, clip, network sizes [1024, 512, 256], init std;
only the iteration count, the world count and the episode length are scaled down), from the
evaluation's start state (``hoi.tpose_start_share`` 1: T-pose, at rest, at the clip's root), on
the simplest rig that still has the real humanoid's arm and hand: the humanoid built from the
synthetic SMPL-X model with its pelvis welded in place, a box pinned under the fingers of a
reaching pose (the right arm lowered 0.6 rad about the shoulder's z hinge; the wrist 31 cm from the
T-pose's), frozen test priors in which z_b's first latent drives that hinge (the other latents a
little sideways), a hand prior that holds the fingers and style discriminators that judge every
motion alike. Passing: after training, the deterministic policy brings the wrist within 8 cm of the
grasp reference's wrist (mean over the last third of an episode, every world) on two seeds; the
curve (distance after every chunk of iterations) is printed. Measured: it does not (strict xfail,
the curve in the marker; ``scripts/hoi_learning_curve.py`` writes the same curve to
``reports/learning/``); a run that meets the target turns the marker red.
"""
import dataclasses
import json

import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace

torch.set_num_threads(1)
BOX = 0.1
DELTA = 0.6            # rad, right_shoulder_z of the grasp pose (+z lowers the right arm)
WORLDS = 8
ITERS, CHUNK = 12, 3   # scaled down (paper 190k); the curve is measured every CHUNK iterations
EPISODE_S = 1.5


def _hinge_cols(sc, hinge):
    from fullbody_grasp.sim.grasp_rig import hinge_names

    return hinge_names(sc.dof_names).index(hinge)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    return build_rig(tmp_path_factory.mktemp("hoi_learn"))


def _refs(sc, mjcf, hand_names, frames=45, first_contact=30):
    """The reaching clip on the real humanoid: T-pose, pelvis at its rest pose, the right shoulder's z
    hinge going 0 -> DELTA over the approach (smoothstep), then held; the box under the fingers of
    the final pose (4 mm overlap, pinned), every finger body a target contact; the hand reference =
    that pose in the box frame; targets at the wrist there; the T-pose start at the rest root."""
    from fullbody_grasp.tasks.envs.hoi_env import HOIReferences
    from fullbody_grasp.tasks.envs.kinematics import ChainFK, parse_mjcf_tree
    from fullbody_grasp.tasks.envs.motion_lib import MotionLib, Segment
    from fullbody_grasp.tasks.rotations import quat_conj, quat_mul, quat_rotate_inverse

    fk = ChainFK(mjcf, sc.dof_names, sc.body_names)
    root = parse_mjcf_tree(mjcf)[0]
    rp, rq = np.asarray(root.pos, np.float32), np.asarray(root.quat_xyzw, np.float32)
    col = _hinge_cols(sc, "right_shoulder_z")
    u = np.clip(np.arange(frames) / first_contact, 0.0, 1.0)
    q = np.zeros((frames, sc.num_actions), np.float32)
    q[:, col] = DELTA * u * u * (3 - 2 * u)
    seg = Segment("reach", np.tile(rp, (frames, 1)), np.tile(rq, (frames, 1)), q)
    motion = MotionLib([seg], fk, 1 / 30, "cpu", 0)
    rows = [sc.body_names.index(n) for n in hand_names]
    pos, quat = motion.bodies(torch.tensor([first_contact]))
    hp, hq = pos[0, rows], quat[0, rows]
    fing = hp[1:]
    centre = fing.mean(0)
    centre[2] = fing[:, 2].min() - 0.008 + 0.004 - BOX / 2
    o_pose = torch.cat([centre, torch.tensor([0.0, 0.0, 0.0, 1.0])])
    oq = o_pose[3:].expand(len(rows), 4)
    J, K = len(rows), 3
    c = torch.ones(J)
    c[0] = 0.0
    pelvis = pos[0, sc.body_names.index("pelvis")]
    start = torch.cat([torch.as_tensor(rp), torch.as_tensor(rq)])[None]
    return HOIReferences(
        names=["reach"], motion=motion, first_contact=torch.tensor([first_contact]),
        root_target=pelvis.expand(1, K, 3).clone(), wrist_target=hp[0].expand(1, K, 3).clone(),
        n_targets=torch.tensor([K]), ref_x=quat_rotate_inverse(oq, hp - centre)[None, None],
        ref_q=quat_mul(quat_conj(oq), hq)[None, None], ref_c=c[None, None], ref_object_pose=o_pose[None, None],
        n_refs=torch.tensor([1]), table_pose=torch.tensor([[50.0, 0.0, 0.75, 0.0, 0.0, 0.0, 1.0]]),
        start_root_pose=start, start_object_pose=o_pose[None])


def _priors(base, latent=4, gain=0.8, side=0.15, seed=0):
    """Body prior: hold the T-pose + latent 0 drives right_shoulder_z by ``gain`` rad per unit
    (other latents: a little of the shoulder's x and y); hand prior holds; flat discriminators."""
    from wired_priors import shoulder_latents, wired_priors

    sc = base.scene
    A = shoulder_latents(base, latent, gain, side, seed, ":2", side_per_k=True)
    hold = (torch.zeros(sc.num_actions) - sc.limit_centre) / sc.k_s
    return wired_priors(base, A, hold, latent, flat_style=True)


def _wrist_to_reference(env, policy, steps, seed=123):
    """Mean distance (m) of the wrist to the grasp reference's wrist (world) over the last third of an
    episode from the evaluation's start, deterministic policy, every world."""
    from fullbody_grasp.tasks.rotations import quat_rotate

    base = env.base
    d = []
    with torch.inference_mode():
        base.gen.manual_seed(seed)
        obs = env.reset()
        for _ in range(steps):
            obs, _, _, _ = env.step(policy(obs))
            s = base.scene.state()
            ref = s["object_pos"] + quat_rotate(s["object_quat"], base.cmd.x_bar[:, 0])
            d.append(float((s["body_pos"][:, base.bspec.wrist] - ref).norm(dim=-1).mean()))
    k = steps - steps // 3
    return float(np.mean(d[k:]))


def build_rig(d):
    """The rig's files in ``d``: the humanoid built from the synthetic SMPL-X model and a 10 cm box."""
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    from fullbody_grasp.humanoid.build import build_humanoid
    from fullbody_grasp.sim.testing import primitive_object

    cfg = load_config("smoke", "full")
    model = write_synthetic_smplx(d / "SMPLX_NEUTRAL.npz", seed=0)
    summary = build_humanoid(model, cfg.humanoid, d / "humanoid")
    (d / "humanoid" / "summary.json").write_text(json.dumps(summary))
    primitive_object(d / "objects" / "box", cfg, "box", size=(BOX,) * 3, mass=0.5)
    return d


def build_env(rig_dir, seed, worlds=WORLDS, episode_s=EPISODE_S, learning_rate=None):
    """(env, cfg): the hierarchical HOI env on the rig, HOI stage 1, with base.yaml's HOI PPO
    settings; only the world count and the episode length are scaled (``learning_rate``: an
    override of hoi.ppo.learning_rate, None = the configured one)."""
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.sim.builder import find_mjcf
    from fullbody_grasp.compose.hierarchical_hoi import object_pinned
    from fullbody_grasp.compose.hierarchical_hoi import HOIHierarchicalEnv
    from test_hoi_env import _rig_class, _weld_root, rig_inputs

    base_cfg = load_config("smoke", "full")          # base.yaml's PPO settings: lr 2e-5, gamma 0.99, [1024, 512, 256]
    cfg = dataclasses.replace(base_cfg)
    cfg.hoi = dataclasses.replace(base_cfg.hoi, episode_seconds=episode_s, tpose_start_share=1.0)
    if learning_rate is not None:
        cfg.hoi = dataclasses.replace(cfg.hoi, ppo=dataclasses.replace(cfg.hoi.ppo, learning_rate=learning_rate))
    sc = Scene(cfg, rig_dir / "humanoid", rig_dir / "objects" / "box", worlds, "cpu")
    _weld_root(sc)
    refs, fk, cols = rig_inputs(sc, cfg, find_mjcf(rig_dir / "humanoid"), _refs)

    base = _rig_class()(cfg, sc, refs, fk.parent_name, cols, pinned=object_pinned(cfg.variant, 1), seed=seed)
    r = cfg.hoi.reward
    env = HOIHierarchicalEnv(base, *_priors(base), r.w_task, r.w_style, r.style_eps)
    return env, cfg


def learning_curve(env, cfg, log_dir, seed, iters, chunk, on_point=None):
    """Train HOI stage 1 (``train_hoi``, resuming in ``log_dir``) to ``iters`` iterations and measure
    the wrist-to-reference distance every ``chunk`` iterations (iteration 0 = the untrained policy).
    Returns [(iteration, distance m, wall s so far)]; ``on_point`` is called with the list after
    every point."""
    import time

    from fullbody_grasp.rl.hoi_training import train_hoi

    steps = env.base.max_episode_length
    torch.manual_seed(seed)
    curve, t0 = [], time.time()
    for it in range(0, iters + 1, chunk):
        runner = train_hoi(env, cfg.hoi, log_dir, total=it)
        curve.append((it, _wrist_to_reference(env, runner.get_inference_policy("cpu"), steps), time.time() - t0))
        print(f"seed {seed} iteration {it}: wrist to grasp reference {curve[-1][1]:.3f} m ({curve[-1][2]:.0f} s)",
              flush=True)
        if on_point is not None:
            on_point(curve)
    return curve


@pytest.mark.slow
@pytest.mark.manual   # ~15 CPU minutes (2 seeds x 12 iterations, 20-35 s each on the shared 2-core CPU) for a measured negative result: pytest -m manual
@pytest.mark.xfail(strict=True, reason="issue 24: lr 2e-5 (fixed schedule) does not move this rig in CPU-feasible "
                   "time: 12 iterations (8 worlds x 32 steps), every 3: seed 0 0.543, 0.549, 0.553, 0.543, 0.528 m; "
                   "seed 1 0.190, 0.307, 0.320, 0.286, 0.261 m (target 0.08; 6.6 and 8.5 min on the shared 2-core "
                   "CPU); reports/learning/hoi_configured_optimizer.json, docs/decisions.md 'Learning evidence'")
@pytest.mark.parametrize("seed", [0, 1])
def test_configured_ppo_brings_the_wrist_to_the_grasp_reference(rig, tmp_path, seed):
    env, cfg = build_env(rig, seed)
    h = cfg.hoi.ppo
    assert (h.learning_rate, h.gamma, list(h.actor_hidden_dims)) == (2e-5, 0.99, [1024, 512, 256])
    curve = learning_curve(env, cfg, tmp_path / "s1", seed, ITERS, CHUNK)
    print(f"seed {seed} curve (iteration, m):", [(i, round(v, 3)) for i, v, _ in curve])
    assert curve[-1][1] < 0.08, curve
