"""The prior skill evaluation (eval/priors.py) measures what it claims, in the simulator:
- grasp-closure probe: a scripted hand that flexes its fingers onto an object placed next to the
  palm ends with >= 3 finger-object contacts in every world (closure 1), the same hand flexing
  the other way or held open does not (closure 0), so the probe separates closing from not; its
  reference-pose ceiling drives the hand to the pose it is given (closing pose: 1, straight: 0);
- body skill on held-out random targets: every world's first target counts, distances at draw
  follow the configured distribution, falls are counted against episodes.
Stand-in assets (5-finger hand, stick humanoid), 4 worlds."""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.eval.priors import body_skill, grasp_probe, heldout_cfg
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object
from fullbody_grasp.tasks.envs import env_from_segments
from fullbody_grasp.tasks.envs.testing import sine_segments, stick_humanoid_mjcf

torch.set_num_threads(1)
W = 4


class ScriptedHand:
    """Drives every finger's second hinge towards ``sign`` x 1.2 rad, the wrist to 0."""
    latent_dim = 4

    def __init__(self, scene, sign: float):
        self.scene, self.sign = scene, sign

    def decode(self, phi, z):
        th = self.scene.state()["joint_q"]
        tgt = torch.zeros_like(th)
        tgt[:, 4::3] = self.sign * 1.2
        return (tgt - th) / self.scene.k_s


class StandStill:
    def __init__(self, n, latent_dim=4):
        self.n, self.latent_dim = n, latent_dim

    def decode(self, obs, z):
        return torch.zeros(obs.shape[0], self.n)


@pytest.fixture(scope="module")
def cfg():
    return load_config("smoke")


def test_grasp_probe_separates_closing_from_open(cfg, tmp_path):
    from fullbody_grasp.sim import Scene

    primitive_object(tmp_path / "objects" / "box", cfg, "box", size=(0.04, 0.04, 0.04), mass=0.2)
    # the stand-in hand's fingers bounded like the humanoid's (humanoid.finger_effort_limit): unbounded, a full
    # closure with the hard finger contacts (sim.finger_solimp) squeezes the box out to 2 finger contacts
    hand = hand_mjcf(tmp_path / "hand" / "humanoid.xml", n_fingers=5, root_z=1.0,
                     finger_effort_limit=cfg.humanoid.finger_effort_limit)
    sc = Scene(cfg, hand.parent, tmp_path / "objects" / "box", W, "cpu", hand_only=True)
    env = env_from_segments("hand", cfg, sc, hand, sine_segments(sc.num_actions, frames=30, amplitude=0.3, seed=1))
    # the box 4 cm off the palm, between the finger bases and tips (wrist frame)
    off = torch.tensor([[0.12, 0.0, 0.04, 0.0, 0.0, 0.0, 1.0]])
    m, raw = grasp_probe(env, ScriptedHand(sc, -1.0), off, 1.0, 3, 0.0, seed=0)
    assert m["closure_rate"] == 1.0 and (raw["contacts"] >= 3).all(), raw
    assert m["closure_rate_open_hand"] == 0.0 and (raw["contacts_open"] == 0).all(), raw
    m2, raw2 = grasp_probe(env, ScriptedHand(sc, 1.0), off, 1.0, 3, 0.0, seed=0)
    assert m2["closure_rate"] == 0.0, raw2
    assert "closure_rate_reference_pose" not in m2
    # the reference-pose ceiling drives the hand to the pose it is given: the closing pose closes (every
    # world), the straight hand does not, whatever the prior does (here: flexing the wrong way)
    closing = torch.zeros(1, sc.num_actions)
    closing[:, 4::3] = -1.2
    m3, raw3 = grasp_probe(env, ScriptedHand(sc, 1.0), off, 1.0, 3, 0.0, seed=0, reference_poses=closing)
    assert m3["closure_rate_reference_pose"] == 1.0 and m3["closure_rate"] == 0.0, raw3
    m4, raw4 = grasp_probe(env, ScriptedHand(sc, -1.0), off, 1.0, 3, 0.0, seed=0,
                           reference_poses=torch.zeros(1, sc.num_actions))
    assert m4["closure_rate_reference_pose"] == 0.0 and m4["closure_rate"] == 1.0, raw4
    with pytest.raises(ValueError, match="one hand pose per offset"):
        grasp_probe(env, ScriptedHand(sc, 1.0), off, 1.0, 3, 0.0, seed=0, reference_poses=torch.zeros(2, 3))


def test_body_skill_on_held_out_targets(cfg, tmp_path):
    from fullbody_grasp.sim import Scene

    c2 = heldout_cfg(cfg)
    assert c2.run.seed == cfg.run.seed + cfg.prior_eval.seed_offset
    assert c2.prior_env.target_resample_min_s == c2.prior_env.target_resample_max_s == cfg.prior_eval.target_hold_s
    primitive_object(tmp_path / "objects" / "box", cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    stick = stick_humanoid_mjcf(tmp_path / "stick" / "humanoid.xml")
    sc = Scene(c2, stick.parent, tmp_path / "objects" / "box", W, "cpu")
    env = env_from_segments("body", c2, sc, stick, sine_segments(sc.num_actions, frames=30, amplitude=0.1, seed=2))
    m, raw = body_skill(env, StandStill(env.num_actions), 3.0, [0.1, 0.2], seed=0)
    assert m["root_distance_at_draw"]["n"] >= W                      # every world's first target
    assert raw["root_d0"].max() < cfg.prior_env.target_root_max_m + 1.0   # horizontal <= 2 m, + height
    assert m["root_error"]["n"] == len(raw["root_error"]) and m["root_error"]["n"] <= m["root_distance_at_draw"]["n"]
    assert 0.0 <= m["fall_rate"] <= 1.0 and m["falls"] <= m["episodes"] and m["episodes"] >= W
    assert set(m["root_error"]) == {"n", "median_m", "p90_m", "within_10cm", "within_20cm"}
