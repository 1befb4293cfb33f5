"""ASE learns on a real prior environment: the hand prior (warp CPU scene, 5-finger stand-in hand,
sine reference motions), 32 worlds, 40 iterations of 8 steps, must beat thresholds.

Thresholds were picked from measured runs of this exact setup with seeds 0, 1, 2 (per-seed values
in the comments: seed 0 is the one the test uses; same seed, same CPU run, same numbers):
- encoder reward: iteration 0 (untrained encoder) 0.10 / 0.13 / 0.13; mean of the first 3
  iterations 0.32 / 0.27 / 0.31 -> mean of the last 5 0.55 / 0.47 / 0.46;
- style reward: iteration 0 1.36 / 1.37 / 1.51 (untrained discriminator, logits ~ 0:
  disc_reward_scale * log 2 = 1.39); mean of the last 10 0.29 / 0.28 / 0.24 (the discriminator
  separates demo from policy pairs: last-5 accuracy on demos 1.00, on policy pairs 0.90 / 0.90 /
  0.91, BCE 0.17 / 0.18 / 0.18 against log 2 = 0.69 at chance).
Not asserted: that the policy's style reward climbs back from its trough (as in the toy test).
It did in these three runs (lowest 5-iteration mean 0.10 / 0.15 / 0.10 -> last 5 0.35 / 0.28 /
0.21) but not in a seed-0 run started from another env state (0.05 -> 0.05), and a discriminator
trained to the end rates the untrained policy's transitions as more demo-like than the trained
policy's: 40 iterations of 256 transitions are enough for the encoder and the discriminator, not
for the policy to imitate the reference motions.
A broken encoder input (disc pairs not depending on the action/latent), an encoder or discriminator
that does not learn, or style rewards not computed from the discriminator fail here.
"""
import math
import time

import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.report.figures import read_scalars
from fullbody_grasp.rl.train import train_ase
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object
from fullbody_grasp.tasks.envs import env_from_segments
from fullbody_grasp.tasks.envs.testing import sine_segments

torch.set_num_threads(1)

SEED = 0
ITERS = 40
# small networks and a higher learning rate than the paper's 2e-5 so that a few dozen iterations
# show learning; latent_dim 8 instead of 64 (fewer directions for the encoder to resolve from 256
# transitions per iteration); ASE's reward weights, gradient penalty and latent schedule unchanged
SMALL = dict(num_envs=32, num_steps_per_env=8, max_iterations=ITERS, save_interval=10 * ITERS,
             actor_hidden_dims=[128, 128], critic_hidden_dims=[128, 128], disc_hidden=[128, 128], latent_dim=8,
             learning_rate=3e-3, init_std=0.1, num_learning_epochs=4, num_mini_batches=2,
             demo_buffer_size=10000, replay_buffer_size=10000)


def mean(v):
    return float(sum(v) / len(v))


def hand_prior_env(tmp_path, cfg, num_envs, seed):
    from fullbody_grasp.sim import Scene

    obj = tmp_path / "objects" / "box"
    primitive_object(obj, cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    hand = hand_mjcf(tmp_path / "hand" / "humanoid.xml", n_fingers=5, root_z=1.0)
    sc = Scene(cfg, hand.parent, obj, num_envs, "cpu", hand_only=True)
    segs = sine_segments(sc.num_actions, frames=30, amplitude=0.3, seed=1)
    return env_from_segments("hand", cfg, sc, hand, segs, seed=seed)


@pytest.mark.slow
def test_hand_prior_ase_raises_encoder_reward_and_discriminator_learns(tmp_path):
    t0 = time.time()
    cfg = load_config("smoke")
    p = cfg_replace(cfg.hand_prior, **SMALL)
    torch.manual_seed(SEED)
    env = hand_prior_env(tmp_path / "assets", cfg, p.num_envs, SEED)
    torch.manual_seed(SEED)
    train_ase(env, p, tmp_path / "log", resume=False)
    s = read_scalars(tmp_path / "log")
    enc = s["Loss/encoder_reward"][1].tolist()
    style = s["Loss/style_reward"][1].tolist()
    acc_demo = s["Loss/disc_acc_demo"][1].tolist()
    acc_pol = s["Loss/disc_acc_policy"][1].tolist()
    bce = s["Loss/disc_loss"][1].tolist()
    assert len(enc) == len(style) == ITERS
    assert all(math.isfinite(v) for v in enc + style + bce)

    # the skill encoder recovers z from (s, s') of the real hand: from chance to well above it
    assert enc[0] < 0.2, enc
    assert mean(enc[-5:]) > mean(enc[:3]) + 0.08, enc
    assert mean(enc[-5:]) > 0.35, enc

    # untrained discriminator: logits ~ 0, style reward ~ disc_reward_scale * log 2
    assert abs(style[0] - p.disc_reward_scale * math.log(2.0)) < 0.3, style
    # the discriminator learns to tell demo from policy transitions ...
    assert mean(style[-10:]) < 0.6, style
    assert mean(acc_demo[-5:]) > 0.8 and mean(acc_pol[-5:]) > 0.7, (acc_demo, acc_pol)
    assert mean(bce[-5:]) < 0.4, bce
    print(f"hand prior ASE: encoder reward {enc[0]:.3f} -> {mean(enc[-5:]):.3f}, style reward {style[0]:.3f} -> "
          f"{mean(style[-10:]):.3f}, {time.time() - t0:.1f} s")
