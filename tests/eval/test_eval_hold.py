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
def test_box_on_the_palm_is_held_a_box_beside_it_drops_and_contacts_tell_table_from_floor(tmp_path):
    """Physical, in the hand scene: a box resting on the palm of a PD-held hand is held for 0.5 s;
    one beside it (nothing under it but the floor 1 m down) is not, and the contact sensor sees it
    reach the floor. Then the drop test itself: a box resting on the table reads object-table
    contact and no floor contact, one resting on the floor the reverse."""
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
    cfg.eval.success_hold_seconds = 0.7   # 21 steps: the free box (1.03 m up) reaches the floor at ~0.46 s
    res = hold_success(sc, torch.zeros(2, sc.num_actions), obj, cfg.eval, cfg.sim.policy_hz)
    assert [r["success"] for r in res] == [True, False]
    assert res[0]["held"].shape == (21,) and res[0]["held"].all() and not res[1]["held"].any()
    assert res[0]["first_floor_step"] == -1 and res[0]["first_release_step"] == -1
    assert 12 <= res[1]["first_floor_step"] <= 15 and res[1]["first_release_step"] == 0
    assert not any(r["overflow"] for r in res)
    assert abs(sc.state()["table_pos"][0, 0].item() - cfg.eval.hold_table_xy_m[0]) < 1e-6   # no table in reach

    # resting on the table (top at 0.75 m, in reach) vs on the floor: which contact the sensor reports
    table = torch.tensor([[0.6, 0.0, 0.75, 0, 0, 0, 1.0]]).expand(2, 7)
    rest = torch.tensor([[0.6, 0.0, 0.75 + 0.02, 0, 0, 0, 1.0], [0.6, 1.5, 0.02, 0, 0, 0, 1.0]])
    sc.reset(joint_q=torch.zeros(2, sc.num_actions), object_pose=rest, table_pose=table)
    for _ in range(5):
        sc.step(torch.zeros(2, sc.num_actions))
    s = sc.state()
    on_table, on_floor = s["contact_object_table"].norm(dim=-1), s["contact_object_floor"].norm(dim=-1)
    w = 0.1 * 9.81
    assert on_table[0].item() == pytest.approx(w, rel=0.05) and on_floor[0].item() == 0.0
    assert on_floor[1].item() == pytest.approx(w, rel=0.05) and on_table[1].item() == 0.0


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


def test_grasp_frame_is_the_phase_boundary_unless_reference_is_asked():
    from types import SimpleNamespace

    from fullbody_grasp.eval.ground_truth import grasp_frame

    clip = SimpleNamespace(ref_frames=np.array([10, 14, 18]), ref_best=2)
    assert grasp_frame(clip, {"boundary": 9}) == 9                # default: the frame the phase ends with
    assert grasp_frame(clip, {"boundary": 9}, "reference") == 18
    assert grasp_frame(SimpleNamespace(ref_frames=np.zeros(0, int), ref_best=0), {"boundary": 9}, "reference") == 9
    with pytest.raises(ValueError, match="hold_grasp_frame"):
        grasp_frame(clip, {}, "last")


def test_held_from_contacts_needs_the_hand_and_no_support():
    from fullbody_grasp.eval import metrics as M

    hand = np.array([True, True, False, True])
    support = np.array([False, True, False, False])
    assert M.held_from_contacts(hand, support).tolist() == [True, False, False, True]


def test_eval_capacity_raises_nconmax_only():
    from fullbody_grasp.eval.hold import eval_sim_cfg

    cfg = load_config("smoke")
    out = eval_sim_cfg(cfg)
    assert out.sim.nconmax == cfg.eval.nconmax > cfg.sim.nconmax and cfg.sim.nconmax == 192
    cfg.eval.nconmax = 0
    assert eval_sim_cfg(cfg) is cfg


def test_paper_protocol_is_the_default_and_the_squeeze_is_labelled():
    from fullbody_grasp.eval.hold import protocol_text

    cfg = load_config("smoke")
    assert cfg.eval.hold_close_offset_rad == 0.0 and cfg.eval.hold_grasp_frame == "boundary"
    assert "input pose" in protocol_text(cfg.eval, "x") and "NOT" not in protocol_text(cfg.eval, "x")
    cfg.eval.hold_close_offset_rad = 0.4
    assert "0.40 rad beyond the pose (NOT the paper's protocol)" in protocol_text(cfg.eval, "x")
