"""A scene with a different object per block of worlds (``sim.builder.build_model`` with a list
of object folders): a 1 kg 10 cm box in worlds 0-1 and a 3 kg 16 x 12 x 6 cm box in worlds 2-3,
each resting on its table reads its own weight and rests at its own height (physics per world,
not the first object's shapes/mass replicated)."""
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.sim.testing import hand_mjcf, primitive_object

torch.set_num_threads(1)


def test_object_blocks():
    from fullbody_grasp.sim.builder import object_blocks

    assert object_blocks(3, 8) == [3, 3, 2]
    with pytest.raises(ValueError, match="hoi.num_envs"):
        object_blocks(3, 2)


def test_two_objects_rest_with_their_own_weight_and_size(tmp_path):
    from fullbody_grasp.sim import Scene

    cfg = load_config("smoke")
    hand_mjcf(tmp_path / "humanoid" / "humanoid.xml", root_z=0.3)
    primitive_object(tmp_path / "objects" / "big", cfg, "box", size=(0.1, 0.1, 0.1), mass=1.0)
    primitive_object(tmp_path / "objects" / "flat", cfg, "box", size=(0.16, 0.12, 0.06), mass=3.0)
    sc = Scene(cfg, tmp_path / "humanoid", [tmp_path / "objects" / "big", tmp_path / "objects" / "flat"], 4, "cpu")
    assert sc.object_index.tolist() == [0, 0, 1, 1] and sc.object_names == ["big", "flat"]
    assert torch.allclose(sc.object_mass_w, torch.tensor([1.0, 1.0, 3.0, 3.0]), atol=1e-3)
    top = cfg.sim.table_height
    half = torch.tensor([0.05, 0.05, 0.03, 0.03])
    pose = torch.zeros(4, 7)
    pose[:, 2] = top + half + 2e-3
    pose[:, 6] = 1.0
    sc.reset(object_pose=pose)
    zero = torch.zeros(4, sc.num_actions)
    for _ in range(20):
        sc.step(zero)
    s = sc.state()
    assert torch.allclose(s["contact_object_table"][:, 2], 9.81 * sc.object_mass_w, rtol=0.02), s["contact_object_table"]
    assert (s["object_pos"][:, 2] - top - half).abs().max() < 5e-3, s["object_pos"][:, 2] - top
