"""Episode starts out of lockstep (``<section>.ppo.init_at_random_ep_len``, rsl-rl's ``learn`` argument).

The hand prior's episodes never end early (the campaign's rows: mean episode length 300 = the time-out),
so with every counter at 0 all worlds time out, and restart from reference states, in the same step, and
the style reward spikes once per episode in the ledger's curves. In the hand prior's own env (warp CPU
scene, stand-in hand), trained by the configured runner: with the key on, the first time-outs are spread
over many steps and every world still times out exactly at ``max_episode_length`` steps after each of its
later resets; with it off, every world times out in one step. The runner draws once: a second ``learn``
of the same runner (a benchmark, the profiler) keeps the running episodes' counters.
"""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object
from fullbody_grasp.tasks.envs import env_from_segments
from fullbody_grasp.tasks.envs.testing import sine_segments

torch.set_num_threads(1)
W = 12
SMALL = dict(num_envs=W, actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32], disc_hidden=[32, 16], latent_dim=4,
             num_mini_batches=2, num_learning_epochs=1, demo_buffer_size=200, replay_buffer_size=200,
             num_steps_per_env=8)


@pytest.fixture(scope="module")
def hand_env(tmp_path_factory):
    from fullbody_grasp.sim import Scene

    d = tmp_path_factory.mktemp("episode_starts")
    cfg = load_config("smoke")
    cfg = cfg_replace(cfg, prior_env=cfg_replace(cfg.prior_env, episode_seconds=0.5))   # 15 policy steps
    primitive_object(d / "objects" / "box", cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    hand = hand_mjcf(d / "hand" / "humanoid.xml", n_fingers=5, root_z=1.0)
    sc = Scene(cfg, hand.parent, d / "objects" / "box", W, "cpu", hand_only=True)
    env = env_from_segments("hand", cfg, sc, hand, sine_segments(sc.num_actions, frames=30, amplitude=0.3, seed=1))
    return cfg, env


def _runner(cfg, env, on: bool):
    from fullbody_grasp.rl.runner import ASERunner
    from fullbody_grasp.rl.train import rsl_train_cfg

    p = cfg_replace(cfg.hand_prior, init_at_random_ep_len=on, **SMALL)   # config.replace reaches the ppo keys
    torch.manual_seed(0)
    env.reset_worlds()
    return ASERunner(env, rsl_train_cfg(p), log_dir=None)


def _time_out_steps(runner, env, iterations: int):
    """Train ``iterations``; return, per step of the rollouts, the worlds that timed out."""
    step, outs = env.step, []

    def rec(a):
        obs, r, dones, ex = step(a)
        outs.append(ex["time_outs"].clone())
        return obs, r, dones, ex

    env.step = rec
    try:
        runner.learn(iterations)
    finally:
        del env.step            # the instance attribute goes; the class's step is back
    return torch.stack(outs)    # (steps, W)


def test_configured_runs_start_their_episodes_out_of_lockstep(hand_env):
    cfg, env = hand_env
    T = env.max_episode_length
    assert T == 15 and cfg.hand_prior.ppo.init_at_random_ep_len   # the profiles train with it on

    outs = _time_out_steps(_runner(cfg, env, on=False), env, 4)    # 32 steps: two time-outs per world
    first = outs.float().argmax(0)
    assert bool(outs[first, torch.arange(W)].all())
    assert len(set(first.tolist())) == 1 and int(first[0]) == T - 1, first  # all in lockstep, at the time-out

    runner = _runner(cfg, env, on=True)
    outs = _time_out_steps(runner, env, 4)
    first = outs.float().argmax(0)
    assert bool(outs[first, torch.arange(W)].all()) and bool((first <= T - 1).all())
    assert len(set(first.tolist())) >= 4, first        # 12 worlds, 15 possible steps: spread, not one step
    for w in range(W):                                 # after its first time-out each world runs T steps
        steps = torch.nonzero(outs[:, w]).flatten().tolist()
        assert all(b - a == T for a, b in zip(steps, steps[1:])), (w, steps)

    before = env.episode_length_buf.clone()
    outs2 = _time_out_steps(runner, env, 1)            # the same runner again: no redraw
    expect = (before.view(1, -1) + torch.arange(1, outs2.shape[0] + 1).view(-1, 1)) % T == 0
    assert torch.equal(outs2, expect)
