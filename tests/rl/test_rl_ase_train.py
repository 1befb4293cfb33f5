"""ASE on rsl-rl against the toy circle env: learning threshold, resume, latent resampling."""

import pytest
import torch
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.rl.toy_env import CircleToyEnv
from fullbody_grasp.rl.train import latest_checkpoint, train_ase

torch.set_num_threads(1)

# small networks and a higher learning rate so the toy learns in seconds; the gradient penalty is
# lowered because ASE's 5.0 flattens a 64-unit discriminator on this 8-D input to logits ~ 0
TOY = dict(num_envs=64, actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64], disc_hidden=[64, 64, 32], latent_dim=4,
           learning_rate=3e-3, init_std=0.1, num_mini_batches=4, num_learning_epochs=4, gamma=0.95,
           gradient_penalty=0.1, demo_buffer_size=10000, replay_buffer_size=10000)


def toy_prior(**kw):
    return cfg_replace(load_config("smoke").hand_prior, **{**TOY, **kw})


def scalars(log_dir, tag):
    ea = EventAccumulator(str(log_dir))
    ea.Reload()
    return [e.value for e in ea.Scalars(tag)]


@pytest.mark.slow
def test_toy_training_raises_encoder_and_style_reward(tmp_path):
    torch.manual_seed(0)
    p = toy_prior(max_iterations=50, save_interval=100)
    train_ase(CircleToyEnv(num_envs=p.num_envs, seed=0), p, tmp_path, resume=False)
    enc = scalars(tmp_path, "Loss/encoder_reward")
    style = scalars(tmp_path, "Loss/style_reward")
    speed = scalars(tmp_path, "/toy/speed")
    assert len(enc) == 50
    # the skill encoder recovers z better and better
    assert sum(enc[-10:]) / 10 > sum(enc[:3]) / 3 + 0.2, enc
    # the style reward first drops while the discriminator learns, then rises as the policy imitates
    trough = min(style[:20])
    assert sum(style[-10:]) / 10 > trough + 0.1, style
    # ground truth: the point moves more like the demos (speeds 0.5-1.0) than at the start
    assert sum(speed[-10:]) / 10 > 1.3 * sum(speed[:3]) / 3, speed
    for tag in ("Loss/disc_acc_demo", "Loss/disc_acc_policy", "Loss/grad_penalty"):
        assert len(scalars(tmp_path, tag)) == 50
    assert len(scalars(tmp_path, "Train/mean_episode_length")) >= 45  # logged once episodes have ended


def test_resume_continues_from_checkpoint(tmp_path):
    torch.manual_seed(0)
    p = toy_prior(max_iterations=4, save_interval=2, actor_hidden_dims=[16], critic_hidden_dims=[16], disc_hidden=[16])
    train_ase(CircleToyEnv(num_envs=16, seed=0), p, tmp_path, resume=True)
    assert latest_checkpoint(tmp_path).name == "model_3.pt"
    assert (tmp_path / "config.yaml").is_file()
    r2 = train_ase(CircleToyEnv(num_envs=16, seed=1), cfg_replace(p, max_iterations=7), tmp_path)
    assert r2.current_learning_iteration == 6
    assert latest_checkpoint(tmp_path).name == "model_6.pt"
    assert torch.load(tmp_path / "model_6.pt", weights_only=False)["iter"] == 6
    # iterations 0..3 from the first run and 4..6 from the second: the log continues, no restart at 0
    steps = sorted({int(s) for s in _steps(tmp_path, "Loss/encoder_reward")})
    assert steps == list(range(7))
    # a finished run resumes to "done" and holds the checkpoint's weights
    r3 = train_ase(CircleToyEnv(num_envs=16, seed=2), cfg_replace(p, max_iterations=7), tmp_path)
    saved = torch.load(tmp_path / "model_6.pt", weights_only=False)
    for k, v in saved["disc_state_dict"].items():
        assert torch.equal(r3.alg.disc.state_dict()[k], v)


def _steps(log_dir, tag):
    ea = EventAccumulator(str(log_dir))
    ea.Reload()
    return [e.step for e in ea.Scalars(tag)]


def test_latents_resampled_on_reset_and_timer():
    from fullbody_grasp.rl.runner import ASERunner
    from fullbody_grasp.rl.train import rsl_train_cfg

    torch.manual_seed(0)
    p = toy_prior(actor_hidden_dims=[8], critic_hidden_dims=[8], disc_hidden=[8], latent_steps_min=3, latent_steps_max=3)
    env = CircleToyEnv(num_envs=8, seed=0)
    alg = ASERunner(env, rsl_train_cfg(p), log_dir=None).alg
    z0 = alg.latents.clone()
    assert torch.allclose(z0.norm(dim=-1), torch.ones(8), atol=1e-6)
    dones = torch.zeros(8)
    dones[2] = 1.0
    alg._update_latents(dones)       # timer 3 -> 2; env 2 reset
    changed = (alg.latents != z0).any(-1)
    assert changed.tolist() == [i == 2 for i in range(8)]
    alg._update_latents(torch.zeros(8))
    alg._update_latents(torch.zeros(8))   # timers reach 0 -> everyone resampled (env 2's timer restarted at 3)
    changed = (alg.latents != z0).any(-1)
    assert changed.all()
    assert int(alg.latent_timer[2]) == 1 and int(alg.latent_timer[0]) == 3


def test_sync_free_latent_resampling_changes_only_the_selected_worlds():
    """The CUDA path (whole-batch draws + torch.where), run on the CPU: same semantics as above."""
    from fullbody_grasp.rl.runner import ASERunner
    from fullbody_grasp.rl.train import rsl_train_cfg

    torch.manual_seed(0)
    p = toy_prior(actor_hidden_dims=[8], critic_hidden_dims=[8], disc_hidden=[8], latent_steps_min=2, latent_steps_max=5)
    alg = ASERunner(CircleToyEnv(num_envs=8, seed=0), rsl_train_cfg(p), log_dir=None).alg
    z0, t0 = alg.latents.clone(), alg.latent_timer.clone()
    sel = torch.tensor([True, False, False, True, False, False, False, True])
    alg._resample_latents_where(sel)
    changed = (alg.latents != z0).any(-1)
    assert changed.tolist() == sel.tolist()
    assert torch.allclose(alg.latents.norm(dim=-1), torch.ones(8), atol=1e-6)
    assert torch.equal(alg.latent_timer[~sel], t0[~sel])
    assert ((alg.latent_timer[sel] >= 2) & (alg.latent_timer[sel] <= 5)).all()


def test_curves_png_from_tensorboard(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    from fullbody_grasp.rl.curves import plot_curves

    w = SummaryWriter(str(tmp_path / "run"))
    for i in range(5):
        w.add_scalar("Loss/style_reward", float(i), i)
        w.add_scalar("Loss/encoder_reward", 2.0 * i, i)
    w.close()
    data = plot_curves(tmp_path / "run", tmp_path / "a.png", json_out=tmp_path / "a.json")
    plot_curves(tmp_path / "run", tmp_path / "b.png")
    assert data["Loss/encoder_reward"][-1] == (4, 8.0)
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    with pytest.raises(FileNotFoundError):
        plot_curves(tmp_path / "nothing", tmp_path / "c.png")
