"""The discriminator probe (eval.disc_probe): names every input dimension of the hand and body
priors' discriminator pairs, ranks dimensions by the standardised mean difference, flags reference
dimensions that never move, and on a real (CPU) hand-prior env finds that a hand that holds still
turns its joints less than sine references do, one driven by random residuals more than that, and
that the probe's second rollout (training's Gaussian action noise on the same mean action) turns them
more than the first."""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.eval import disc_probe as dp
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object
from fullbody_grasp.tasks.envs import env_from_segments
from fullbody_grasp.tasks.envs.testing import sine_segments, stick_humanoid_mjcf

torch.set_num_threads(1)


def test_separation_ranks_the_shifted_dimension_first_and_flags_still_references():
    g = torch.Generator().manual_seed(0)
    ref = torch.randn(4000, 4, generator=g)
    ref[:, 3] = 0.5                                  # the references never move this one
    pol = torch.randn(4000, 4, generator=g)
    pol[:, 1] += 2.0                                 # the rollout is shifted here
    names = ["s th[a].0", "s th[a].1", "s' tip[b].x", "s' tip[b].y"]
    out = dp.separation(pol, ref, names, top=4)
    assert out["top"][0]["feature"] == "s th[a].1" and out["top"][0]["d"] == pytest.approx(2.0, abs=0.1)
    assert out["reference_still_rollout_moves"] == ["s' tip[b].y"]
    assert set(out["groups"]) == {"th", "tip"} and out["groups"]["th"]["dims"] == 2
    assert out["groups"]["th"]["median_std_ratio"] == pytest.approx(1.0, abs=0.1)


class _Prior:
    """A stand-in prior: zero residual actions (the hand holds whatever pose it is in) or, with
    ``shake``, random residuals of 0.5 rad (a fixed generator)."""
    latent_dim = 4

    def __init__(self, num_actions: int, shake: bool = False):
        self.num_actions, self.shake = num_actions, shake
        self.gen = torch.Generator().manual_seed(3)

    def decode(self, obs, z):
        if not self.shake:
            return torch.zeros(obs.shape[0], self.num_actions)
        return 0.5 * (2 * torch.rand(obs.shape[0], self.num_actions, generator=self.gen) - 1)


class _Disc:
    class net:
        @staticmethod
        def disc_logits(x):
            return x[:, 0] * 0.0


@pytest.fixture(scope="module")
def assets(tmp_path_factory):
    d = tmp_path_factory.mktemp("probe")
    cfg = load_config("smoke")
    primitive_object(d / "objects" / "box", cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    return cfg, d, hand_mjcf(d / "hand" / "humanoid.xml", n_fingers=5, root_z=1.0), \
        stick_humanoid_mjcf(d / "stick" / "humanoid.xml")


def test_feature_names_cover_the_body_priors_discriminator_input(assets):
    from fullbody_grasp.sim import Scene

    cfg, d, _, stick = assets
    env = env_from_segments("body", cfg, Scene(cfg, stick.parent, d / "objects" / "box", 2, "cpu"), stick,
                            sine_segments(Scene(cfg, stick.parent, d / "objects" / "box", 1, "cpu").num_actions,
                                          frames=20, amplitude=0.1, seed=2))
    names = dp.feature_names(env)
    assert len(names) == env.disc_obs_dim and names[-1] == "s' v_root.z" and len(set(names)) == len(names)


def test_probe_on_a_hand_env_names_every_dimension_and_sees_a_still_hand_move_less(assets):
    from fullbody_grasp.sim import Scene

    cfg, d, hand, _ = assets
    sc = Scene(cfg, hand.parent, d / "objects" / "box", 4, "cpu", hand_only=True)
    env = env_from_segments("hand", cfg, sc, hand, sine_segments(sc.num_actions, frames=40, amplitude=0.4, seed=1))
    still = dp.probe(env, _Prior(sc.num_actions), _Disc(), steps=20, seed=0, top=5, action_std=0.3)
    env.reset_worlds()
    shake = dp.probe(env, _Prior(sc.num_actions, shake=True), _Disc(), steps=20, seed=0, top=5)
    out = still
    assert out["dims"] == env.disc_obs_dim and out["pairs"] == 20 * 4
    assert {"th", "thdot", "tip"} == set(out["groups"])
    # the references swing (sine, amplitude 0.4 rad); a hand that holds its pose turns its joints less,
    # one driven by random residuals more than that
    r_still, r_shake = still["groups"]["thdot"]["median_std_ratio"], shake["groups"]["thdot"]["median_std_ratio"]
    assert r_still < 1.0 and r_shake > r_still, (r_still, r_shake)
    # the second rollout adds the exploration noise to the same (zero) mean action: the joints turn more
    r_noisy = still["noisy"]["groups"]["thdot"]["median_std_ratio"]
    assert r_noisy > 2 * r_still, (r_still, r_noisy)
    assert set(still["scores"]) == {"reference", "rollout_mean_action", "rollout_with_noise"}
    assert "rollout_with_noise" not in shake["scores"] and "noisy" not in shake
    # the stand-in discriminator's logits are 0: D = 0.5 everywhere, no pair called reference (logit > 0)
    assert still["scores"]["rollout_with_noise"]["disc_mean"] == pytest.approx(0.5)
    assert still["scores"]["reference"]["called_reference"] == 0.0
    md = dp.markdown({**out, "kind": "hand", "store": "x", "iteration": 0, "cumulative_env_steps": 0, "results": "r",
                      "split": "train", "trained_on": "t", "profile": "smoke", "num_envs": 4, "steps": 20, "device": "cpu", "seed": 0})
    assert "| thdot |" in md and out["top"][0]["feature"] in md and "smoke profile" in md
    assert "N(0, 0.3^2)" in md and "as training rolls out" in md
