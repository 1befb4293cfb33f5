"""FBG_PROFILE_DIR: one traced training iteration (issue 19) without changing the iteration count."""
import json

import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.config import replace as cfg_replace
from fullbody_grasp.rl.toy_env import CircleToyEnv
from fullbody_grasp.rl.train import latest_checkpoint, train_ase

torch.set_num_threads(1)


def test_profile_dir_traces_one_iteration_and_keeps_the_budget(tmp_path, monkeypatch):
    p = cfg_replace(load_config("smoke").hand_prior, num_envs=8, max_iterations=4, save_interval=100,
                    actor_hidden_dims=[16], critic_hidden_dims=[16], disc_hidden=[16], latent_dim=4,
                    num_mini_batches=1, num_learning_epochs=1, demo_buffer_size=256, replay_buffer_size=256)
    monkeypatch.setenv("FBG_PROFILE_DIR", str(tmp_path / "prof"))
    torch.manual_seed(0)
    runner = train_ase(CircleToyEnv(num_envs=8, seed=0), p, tmp_path / "run", resume=False)
    # warm-up + profiled iteration + the rest: 4 iterations in all, last checkpoint model_3.pt
    assert runner.current_learning_iteration == 3
    assert latest_checkpoint(tmp_path / "run").name == "model_3.pt"
    br = json.loads((tmp_path / "prof" / "breakdown.json").read_text())
    parts = br["parts_s"]
    assert parts["env.step (sim + sensors + obs/reward + resets)"] > 0
    assert parts["update (PPO + discriminator/encoder)"] > 0
    assert br["parts_calls"]["env.step (sim + sensors + obs/reward + resets)"] == p.ppo.num_steps_per_env
    top = [k for k in parts if "/" not in k.split(" ")[0]]   # not the nested env.step/... parts
    assert sum(parts[k] for k in top) <= br["iteration_wall_s"] * 1.05
    trace = json.loads((tmp_path / "prof" / "trace.json").read_text())
    names = {e.get("name") for e in trace.get("traceEvents", [])}
    assert "update (PPO + discriminator/encoder)" in names
