"""Success of a kinematic pose by PD hold in the simulator (supp. "Metric details")."""
import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config
from fullbody_grasp.eval.hold import hold_actions, object_lowest_z
from fullbody_grasp.sim import pd


def test_hold_actions_make_the_pd_target_the_initial_pose():
    theta = torch.tensor([[0.3, -0.2, 0.5]])
    target = torch.tensor([[0.1, 0.4, -0.3]])
    centre, is_hand, k_s = torch.tensor([0.2, 0.0, 0.1]), torch.tensor([False, True, True]), torch.tensor([1.0, 0.5, 0.5])
    a = hold_actions(target, theta, centre, is_hand, k_s)
    assert torch.allclose(pd.theta_hat(theta, centre, is_hand, k_s, a), target)


def test_object_lowest_z_rotated_box():
    v = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.02, 0.02) for z in (-0.02, 0.02)])
    s = np.sin(np.pi / 4)
    q = np.array([[0, 0, 0, 1.0], [s, 0, 0, s]])          # identity; 90 deg about x (x,y,z,w)
    low = object_lowest_z(v, np.array([[0, 0, 1.0], [0, 0, 1.0]]), q)
    assert low == pytest.approx([0.98, 0.98])
    q2 = np.array([[0, s, 0, s]])                          # 90 deg about y: the 20 cm side vertical
    assert object_lowest_z(v, np.array([[0, 0, 1.0]]), q2) == pytest.approx([0.9])


@pytest.mark.slow
def test_box_on_the_palm_is_held_a_box_beside_it_drops(tmp_path):
    import trimesh

    from fullbody_grasp.eval.hold import hold_success
    from fullbody_grasp.sim import Scene
    from fullbody_grasp.sim.testing import hand_mjcf, primitive_object

    torch.set_num_threads(1)
    cfg = load_config("smoke")
    hand_mjcf(tmp_path / "humanoid" / "humanoid.xml", root_z=1.0)
    primitive_object(tmp_path / "objects" / "box", cfg, "box", size=(0.04, 0.04, 0.04), mass=0.1)
    sc = Scene(cfg, tmp_path / "humanoid", tmp_path / "objects" / "box", 2, "cpu", hand_only=True)
    # the stand-in palm: a box of half extents (0.045, 0.04, 0.012) centred 5 cm ahead of the wrist
    # at (0.12, 0, 1.0): a 4 cm box resting on it, and one 0.6 m away (nothing under it but the floor)
    top = 1.0 + 0.012 + 0.02 + 1e-3
    obj = torch.tensor([[0.17, 0.0, top, 0, 0, 0, 1.0], [0.6, 0.0, top, 0, 0, 0, 1.0]])
    verts = np.asarray(trimesh.load(tmp_path / "objects" / "box" / "visual.ply", process=False).vertices)
    succ, held = hold_success(sc, torch.zeros(2, sc.num_actions), obj, verts, cfg.eval, cfg.sim.policy_hz)
    assert succ.tolist() == [True, False]
    assert held.shape == (15, 2) and held[:, 0].all() and not held[:, 1].any()
    assert abs(sc.state()["table_pos"][0, 0].item() - cfg.eval.hold_table_xy_m[0]) < 1e-6   # no table in reach


def test_close_hand_turns_each_bent_finger_joint_further_about_its_axis():
    from fullbody_grasp.eval.hold import close_hand

    r = np.zeros((2, 45))
    r[0, 0:3] = [0.0, 0.0, 0.6]          # index1 bent 0.6 rad about z
    r[0, 3:6] = [0.3, 0.4, 0.0]          # index2 bent 0.5 rad about (0.6, 0.8, 0)
    r[0, 6:9] = [0.0, 0.01, 0.0]         # nearly straight: no closing direction, kept
    out = close_hand(r, 0.4)
    assert out.shape == r.shape
    assert np.allclose(out[0, 0:3], [0.0, 0.0, 1.0])
    assert np.allclose(out[0, 3:6], np.array([0.6, 0.8, 0.0]) * 0.9)
    assert np.allclose(out[0, 6:9], r[0, 6:9]) and np.allclose(out[1], 0.0)


def test_grasp_frame_is_the_best_reference_unless_boundary_is_asked():
    from types import SimpleNamespace

    from fullbody_grasp.eval.ground_truth import grasp_frame

    clip = SimpleNamespace(ref_frames=np.array([10, 14, 18]), ref_best=2)
    assert grasp_frame(clip, {"boundary": 9}) == 18
    assert grasp_frame(clip, {"boundary": 9}, "boundary") == 9
    assert grasp_frame(SimpleNamespace(ref_frames=np.zeros(0, int), ref_best=0), {"boundary": 9}) == 9
    with pytest.raises(ValueError, match="hold_grasp_frame"):
        grasp_frame(clip, {}, "last")
