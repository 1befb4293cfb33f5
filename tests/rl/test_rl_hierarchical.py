"""Hierarchical pieces: action split, target guidance, frozen priors, HOI PPO on the toy task."""

import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.rl import hierarchical as Hh

torch.set_num_threads(1)


def test_split_high_level_action_normalises_latents():
    a = torch.tensor([[3.0, 4.0, 0.0, 2.0, 1, 2, 3, 4, 5, 6]])
    z_b, z_h, t = Hh.split_high_level_action(a, 2, 2)
    assert torch.allclose(z_b, torch.tensor([[0.6, 0.8]]))
    assert torch.allclose(z_h, torch.tensor([[0.0, 1.0]]))
    assert torch.equal(t, torch.tensor([[1.0, 2, 3, 4, 5, 6]]))


def test_guided_targets_and_alternation():
    gt, pred = torch.zeros(3, 6), torch.ones(3, 6)
    active = torch.tensor([1.0, 0.0, 1.0])
    out = Hh.guided_targets(gt, pred, active)
    assert out[:, 0].tolist() == [1.0, 0.0, 1.0]
    flags = torch.tensor([True, False, True])
    assert Hh.alternate_on_reset(flags, torch.tensor([1.0, 1.0, 0.0])).tolist() == [False, True, True]


def test_target_guidance_loss_hand_computed():
    pred = torch.tensor([[1.0, 0, 0, 0, 0, 0], [0.0, 2, 0, 0, 0, 0], [5.0, 5, 5, 5, 5, 5]])
    gt = torch.zeros(3, 6)
    active = torch.tensor([1.0, 1.0, 0.0])
    assert abs(Hh.target_guidance_loss(pred, gt, active).item() - (1.0 + 4.0) / 2) < 1e-6
    assert Hh.target_guidance_loss(pred, gt, torch.zeros(3)).item() == 0.0  # no grasp yet: no loss



def _toy_hoi_cfg(**kw):
    h = load_config("smoke").hoi
    return cfg_replace(h, **{**dict(num_envs=64, learning_rate=3e-3, init_std=0.3, gamma=0.95,
                                            num_mini_batches=4, num_learning_epochs=4, save_interval=100), **kw})


def test_stage2_starts_from_stage1_weights(tmp_path):
    from fullbody_grasp.rl.toy_env import CircleTaskEnv
    from fullbody_grasp.rl.train import hoi_train_cfg, latest_checkpoint, run_training

    torch.manual_seed(0)
    prior = Hh.FrozenPrior(obs_dim=4, latent_dim=4, num_actions=2, hidden=[8], activation="relu",
                           obs_normalization=False)
    h = _toy_hoi_cfg(actor_hidden_dims=[8], critic_hidden_dims=[8], save_interval=1)
    env = lambda: Hh.HierarchicalVecEnv(CircleTaskEnv(num_envs=8, seed=0), prior, body_takes_targets=False)
    run_training(env(), hoi_train_cfg(h, 4, 0), tmp_path / "s1", total=2)
    s1 = latest_checkpoint(tmp_path / "s1")
    r2 = run_training(env(), hoi_train_cfg(h, 4, 0), tmp_path / "s2", total=0, init_checkpoint=s1)
    saved = torch.load(s1, weights_only=False)["actor_state_dict"]
    for k, v in r2.alg.actor.state_dict().items():
        assert torch.equal(v, saved[k])
    assert latest_checkpoint(tmp_path / "s2") is None


@pytest.mark.slow
def test_hoi_policy_over_frozen_toy_prior_learns_task(tmp_path):
    from fullbody_grasp.rl.runner import ASERunner
    from fullbody_grasp.rl.toy_env import CircleTaskEnv, CircleToyEnv
    from fullbody_grasp.rl.train import hoi_train_cfg, train_ase

    torch.manual_seed(0)
    base = load_config("smoke").hand_prior
    p = cfg_replace(base, num_envs=64, max_iterations=30, actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64],
                            disc_hidden=[64, 64, 32], latent_dim=4, learning_rate=3e-3, init_std=0.1,
                            num_mini_batches=4, num_learning_epochs=4, gamma=0.95, gradient_penalty=0.1,
                            demo_buffer_size=10000, replay_buffer_size=10000, save_interval=100)
    train_ase(CircleToyEnv(num_envs=64, seed=0), p, tmp_path / "prior", resume=False)
    ckpt = tmp_path / "prior" / "model_29.pt"
    prior = Hh.FrozenPrior.from_checkpoint(ckpt, obs_dim=4, latent_dim=4, num_actions=2, hidden=[64, 64],
                                           activation="relu", obs_normalization=True)
    disc = Hh.FrozenDiscriminator.from_checkpoint(ckpt, disc_obs_dim=8, hidden=[64, 64, 32], latent_dim=4)
    env = Hh.HierarchicalVecEnv(CircleTaskEnv(num_envs=64, seed=3), prior, body_takes_targets=False)
    assert env.num_actions == 4 + 6
    hl = _toy_hoi_cfg(actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32])
    cfg = hoi_train_cfg(hl, latent_b=4, latent_h=0)
    assert cfg["algorithm"]["tguid_cfg"]["target_slice"] == [4, 10]
    runner = ASERunner(env, cfg, log_dir=str(tmp_path / "hl"), device="cpu")
    # the frozen discriminator scores transitions (the style term r_S of the hand-object reward)
    pair = env.base.sample_demo_pairs(256)
    assert disc.style(pair, 1e-4).mean() > disc.style(torch.zeros(256, 8), 1e-4).mean()
    runner.learn(25)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    ea = EventAccumulator(str(tmp_path / "hl"))
    ea.Reload()
    task = [e.value for e in ea.Scalars("/toy/task_reward")]
    tg = [e.value for e in ea.Scalars("Loss/target_guidance")]
    assert sum(task[-5:]) / 5 > sum(task[:3]) / 3 + 0.05, task
    assert sum(tg[-5:]) / 5 < 0.5 * sum(tg[:3]) / 3, tg
    # the prior stayed frozen
    assert not any(q.requires_grad for q in prior.parameters())
