"""Preprocessing's pure functions, each against a hand-computed case (no body model needed)."""
import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial.transform import Rotation

from fullbody_grasp.data.preprocess_align import (global_rotations, ground_offsets, hand_vertex_ids,
                                                  neutral_transl, thumb_offset)
from fullbody_grasp.data.preprocess_refine import (RefineWeights, refine_hand_pose, refinement_energy,
                                                   sample_surface, signed_distances, surface_metrics)
from fullbody_grasp.data.preprocess_refs import (first_contact_frame, frames_per, hand_contact_counts,
                                                 neighbour_references, object_frame, reference_frame,
                                                 relative_rotation, target_frames, eval_clip_start, window_starts)

torch.set_num_threads(1)


def test_neutral_transl_keeps_pelvis():
    t = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 0.0]])
    out = neutral_transl(t, pelvis_rest_subject=[0.0, -0.3, 0.9], pelvis_rest_neutral=[0.01, -0.35, 0.95])
    np.testing.assert_allclose(out, [[0.99, 2.05, 2.95], [-0.01, 0.05, -0.05]])
    # pelvis world = transl + J0 is the same on both bodies
    np.testing.assert_allclose(out + [0.01, -0.35, 0.95], t + [0.0, -0.3, 0.9])


def test_ground_offsets_lowest_vertex_to_zero():
    v = np.zeros((2, 3, 3))
    v[0, :, 2] = [0.5, -0.02, 0.1]
    v[1, :, 2] = [0.03, 0.8, 0.04]
    dz = ground_offsets(v)
    np.testing.assert_allclose(dz, [0.02, -0.03])
    np.testing.assert_allclose((v[..., 2] + dz[:, None]).min(1), 0.0)


def test_thumb_offset():
    np.testing.assert_allclose(thumb_offset([0.4, 0.1, 1.0], [0.38, 0.12, 0.97]), [0.02, -0.02, 0.03], atol=1e-12)


def test_global_rotations_chain():
    parents = [-1, 0, 1]
    pose = np.zeros((1, 3, 3))
    pose[0, 0] = [0, 0, np.pi / 2]      # root: 90 deg about z
    pose[0, 2] = [np.pi / 2, 0, 0]      # grandchild: 90 deg about x
    R = global_rotations(pose, parents)
    Rz = Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix()
    Rx = Rotation.from_rotvec([np.pi / 2, 0, 0]).as_matrix()
    np.testing.assert_allclose(R[0, 1], Rz, atol=1e-12)
    np.testing.assert_allclose(R[0, 2], Rz @ Rx, atol=1e-12)


def test_hand_vertex_ids_argmax_weight():
    w = np.zeros((4, 55))
    w[0, 21], w[1, 40], w[2, 20], w[3, 54] = 1, 0.6, 0.9, 0.7
    w[1, 20] = 0.4
    w[3, 21] = 0.3
    np.testing.assert_array_equal(hand_vertex_ids(w), [0, 1, 3])


def test_contact_counts_first_contact_reference():
    co = np.zeros((6, 5), np.int64)
    co[2, 0] = 22          # right wrist (joint 21 -> label 22)
    co[3, :3] = 41         # right index1 (joint 40)
    co[4, :4] = 55         # right thumb3 (joint 54)
    co[4, 4] = 21          # left wrist (joint 20): not the right hand
    co[5, :] = 3           # a hip: not the hand
    c = hand_contact_counts(co)
    np.testing.assert_array_equal(c, [0, 0, 1, 3, 4, 0])
    assert first_contact_frame(c) == 2
    assert first_contact_frame(np.zeros(4)) is None
    assert reference_frame(c, 2, window_frames=1) == 3     # frames 2..3 searched
    assert reference_frame(c, 2, window_frames=10) == 4
    assert reference_frame(c, 2, window_frames=10, step=3) == 2   # frames 2 and 5 only
    np.testing.assert_array_equal(neighbour_references(c, 3, n=2, stride=1), [2, 3, 4])  # 1 and 5: no contact


def test_frames_per():
    assert frames_per(1 / 15, 120, "target_dt") == 8
    assert frames_per(4.0, 120, "max_clip_seconds") == 480
    with pytest.raises(ValueError, match="target_dt"):
        frames_per(0.013, 120, "target_dt")


def test_windows_and_targets():
    # first contact 200, reference 260, 4 s windows (480), 0.5 s stride (60), target step 8
    assert window_starts(200, 260, 480, 60, 8) == [20, 80, 140]
    assert window_starts(30, 40, 480, 60, 8) == [6]        # no room for a stride: earliest on the grid
    assert window_starts(200, 600, 480, 60, 8) == [140]    # only this window still holds the reference
    assert eval_clip_start(200, 260, approach_frames=240, window_frames=480, align=8) == 0
    assert eval_clip_start(203, 260, approach_frames=240, window_frames=480, align=8) == 3
    assert eval_clip_start(200, 260, approach_frames=100, window_frames=480, align=8) == 104
    tf = target_frames(200, 300, 8)
    np.testing.assert_array_equal(tf, np.arange(200, 300, 8))
    assert tf[-1] == 296


def test_object_frame_and_relative_rotation():
    R = Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix()
    t = np.array([1.0, 0, 0])
    np.testing.assert_allclose(object_frame(np.array([1.0, 1.0, 0.0]), R, t), [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(relative_rotation(R, R), np.eye(3), atol=1e-12)


# ----------------------------------------------------------------------------- refinement
def _box():
    """Box with its top face at z = 0 (x, y in [-0.2, 0.2], z in [-0.1, 0])."""
    return trimesh.creation.box((0.4, 0.4, 0.1), transform=trimesh.transformations.translation_matrix([0, 0, -0.05]))


def _finger(pose):
    """A straight 10 cm finger hinged at (0, 0, 0.02), bent down by pose[:, 0] (rad): 11 points."""
    s = torch.linspace(0, 0.1, 11)
    th = pose[:, :1]
    x = s[None] * torch.cos(th)
    z = 0.02 - s[None] * torch.sin(th)
    return torch.stack([x, torch.zeros_like(x), z], dim=-1)


def test_signed_distance_point_plane():
    pts = torch.tensor([[[0.0, 0, 0], [1.0, 0, 0]]])
    nrm = torch.tensor([[[0.0, 0, 1], [0.0, 0, 1]]])
    s, d = signed_distances(torch.tensor([[[0.0, 0, -0.01], [0.9, 0, 0.02]]]), pts, nrm)
    np.testing.assert_allclose(s.numpy(), [[-0.01, 0.02]], atol=1e-7)
    np.testing.assert_allclose(d.numpy(), [[0.01, np.hypot(0.1, 0.02)]], atol=1e-7)


def test_refinement_energy_hand_computed():
    w = RefineWeights(contact=10, penetration=2, pose=1, threshold_m=0.005, iterations=1, lr=0.01)
    s = torch.tensor([[-0.01, 0.02, 0.0]])
    d = torch.tensor([[0.01, 0.02, 0.004]])
    mask = torch.tensor([[0.0, 1.0, 1.0]])
    e, terms = refinement_energy(s, d, mask, torch.tensor([[0.3]]), torch.tensor([[0.1]]), w)
    # contact: relu(0.02 - 0.005) + relu(0.004 - 0.005) = 0.015; penetration 0.01; pose 0.04
    assert float(terms["contact"]) == pytest.approx(0.015)
    assert float(terms["penetration"]) == pytest.approx(0.01)
    assert float(e) == pytest.approx(10 * 0.015 + 2 * 0.01 + 0.04, rel=1e-6)


def test_refinement_pushes_finger_out_of_box():
    box = _box()
    pts, nrm = sample_surface(box.vertices, box.faces, 4000, seed=0)
    pose0 = torch.tensor([[0.4]])          # tip at z = 0.02 - 0.1 sin 0.4 = -19 mm: inside the box
    target = torch.zeros(1, 11)
    target[0, -1] = 1                      # the tip should touch the surface
    w = RefineWeights(contact=10, penetration=10, pose=1, threshold_m=0.005, iterations=60, lr=0.01)
    before = surface_metrics(_finger(pose0)[0].numpy(), box.vertices, box.faces, [10], 0.005)
    pose, trace = refine_hand_pose(_finger, pose0, pts[None], nrm[None], target, w)
    after = surface_metrics(_finger(pose)[0].numpy(), box.vertices, box.faces, [10], 0.005)
    assert before["penetration_depth_m"] == pytest.approx(0.1 * np.sin(0.4) - 0.02, abs=1e-4)
    assert after["penetration_depth_m"] < 0.002 < before["penetration_depth_m"]
    assert after["contact_distance_m"] < 0.005 + 0.002     # the tip stays at the surface
    assert trace[-1] < trace[0]
    assert 0.1 < float(pose) < 0.4                         # moved up, not flung away


def test_refinement_never_returns_a_worse_reference():
    """Issue 18: a grasp that starts in contact (target vertex 1.6 mm above the box, the tip 3 mm
    inside) and weights that only push out: the raw refinement lifts the finger and moves the
    target away from the surface; the guard keeps the input pose and its metrics."""
    from fullbody_grasp.data.preprocess_refine import keep_if_not_better, no_worse

    box = _box()
    pts, nrm = sample_surface(box.vertices, box.faces, 4000, seed=0)
    pose0 = torch.tensor([[0.232]])
    target = torch.zeros(1, 11)
    target[0, 8] = 1
    w = RefineWeights(contact=0.0, penetration=30.0, pose=0.0, threshold_m=0.005, iterations=50, lr=0.03)
    m = lambda p: surface_metrics(_finger(p)[0].numpy(), box.vertices, box.faces, [8], 0.005)  # noqa: E731
    before = m(pose0)
    assert before["contact_ratio"] == 1.0 and before["contact_distance_m"] < 0.002   # starts in contact
    raw, _ = refine_hand_pose(_finger, pose0, pts[None], nrm[None], target, w)
    after = m(raw)
    assert after["contact_distance_m"] > before["contact_distance_m"] + 0.001         # the raw result is worse
    assert not no_worse(before, after)
    pose, metrics, kept = keep_if_not_better(pose0.numpy(), raw.numpy(), [before], [after])
    assert kept.tolist() == [True]
    np.testing.assert_array_equal(pose, pose0.numpy())
    assert metrics[0] == before
    # a refinement that helps is kept (the penetrating tip of test_refinement_pushes_finger_out_of_box)
    good0 = torch.tensor([[0.4]])
    t2 = torch.zeros(1, 11)
    t2[0, -1] = 1
    w2 = RefineWeights(contact=10, penetration=10, pose=1, threshold_m=0.005, iterations=60, lr=0.01)
    good, _ = refine_hand_pose(_finger, good0, pts[None], nrm[None], t2, w2)
    b2 = surface_metrics(_finger(good0)[0].numpy(), box.vertices, box.faces, [10], 0.005)
    a2 = surface_metrics(_finger(good)[0].numpy(), box.vertices, box.faces, [10], 0.005)
    pose2, _, kept2 = keep_if_not_better(good0.numpy(), good.numpy(), [b2], [a2])
    assert kept2.tolist() == [False] and np.allclose(pose2, good.numpy())
