"""Every curve a prior's training figure and summary declare (the ASE statistics + the env's
``LOG_KEYS`` mapped to rsl-rl 5.5.1's tensorboard tags by ``pipeline.training.curve_tag``) has data
after a tiny real training run; a renamed log key or a wrong tag mapping (the old
``Episode_Reward/body/r_xi`` for the logged ``/body/r_xi``) fails here."""

import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.pipeline.training import curve_tag, prior_curve_tags
from fullbody_grasp.report.figures import read_scalars
from fullbody_grasp.rl.train import train_ase
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object
from fullbody_grasp.tasks.envs import ENV_CLASSES, env_from_segments
from fullbody_grasp.tasks.envs.testing import sine_segments, stick_humanoid_mjcf

torch.set_num_threads(1)
TINY = dict(num_envs=4, num_steps_per_env=4, max_iterations=2, save_interval=100, actor_hidden_dims=[16],
            critic_hidden_dims=[16], disc_hidden=[16], latent_dim=4, num_learning_epochs=1, num_mini_batches=1,
            demo_buffer_size=64, replay_buffer_size=64)


def test_curve_tag_is_what_rsl_rl_writes():
    assert curve_tag("/body/r_xi") == "/body/r_xi" and curve_tag("HOI/r_T") == "HOI/r_T"
    assert curve_tag("fall") == "Episode/fall"


@pytest.mark.parametrize("kind", ["body", "hand"])
def test_every_declared_curve_has_data_after_a_tiny_run(kind, tmp_path):
    from fullbody_grasp.sim import Scene

    cfg = load_config("smoke")
    obj = tmp_path / "objects" / "box"
    primitive_object(obj, cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    if kind == "hand":
        mjcf = hand_mjcf(tmp_path / "hand" / "humanoid.xml", n_fingers=5, root_z=1.0)
        sc = Scene(cfg, mjcf.parent, obj, TINY["num_envs"], "cpu", hand_only=True)
    else:
        mjcf = stick_humanoid_mjcf(tmp_path / "stick" / "humanoid.xml")
        sc = Scene(cfg, mjcf.parent, obj, TINY["num_envs"], "cpu")
    env = env_from_segments(kind, cfg, sc, mjcf, sine_segments(sc.num_actions, frames=30, amplitude=0.1, seed=1))
    env.max_episode_length = 3          # episodes end within an iteration: Train/mean_* are written too
    p = cfg_replace(getattr(cfg, f"{kind}_prior"), **TINY)
    train_ase(env, p, tmp_path / "run")
    scal = read_scalars(tmp_path / "run")
    tags = prior_curve_tags(ENV_CLASSES[kind])
    assert all(curve_tag(k) in tags for k in ENV_CLASSES[kind].LOG_KEYS)
    missing = [t for t in tags if t not in scal or len(scal[t][1]) == 0]
    assert not missing, f"declared curves without data: {missing}; logged tags: {sorted(scal)}"
