"""Motion library: clip windows -> segments, finite differences, frame sampling, SMPL-X -> sim columns,
FK of the MJCF (pure torch, no simulator)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from fullbody_grasp.humanoid.mapping import PoseMapping
from fullbody_grasp.tasks.envs.kinematics import ChainFK
from fullbody_grasp.tasks.envs.motion_lib import (MotionLib, Segment, angular_velocity, finite_difference, hinge_rates,
                                                  segments_from_clips, sim_segments)
from fullbody_grasp.tasks.envs.testing import sine_segments, stick_humanoid_mjcf

torch.set_num_threads(1)


def _clip(seq, start, end, full):
    return SimpleNamespace(subject="s1", sequence=seq, source_start=start, source_end=end,
                           transl=full[start:end], joints=full[start:end] * 2)


def test_overlapping_windows_merge_into_one_subsampled_segment():
    full = np.arange(40, dtype=np.float32)[:, None].repeat(3, 1)
    clips = [_clip("mug", 0, 20, full), _clip("mug", 8, 28, full), _clip("cup", 30, 40, full)]
    segs = segments_from_clips(clips, step=4, keys=("transl", "joints"))
    by = {s["name"]: s for s in segs}
    assert sorted(by) == ["s1/cup@30", "s1/mug@0"]
    # 0..27 every 4th frame: no frame of the overlap counted twice
    assert by["s1/mug@0"]["transl"][:, 0].tolist() == [0, 4, 8, 12, 16, 20, 24]
    assert by["s1/cup@30"]["joints"][:, 0].tolist() == [60, 68, 76]


def test_gap_splits_segments_and_short_ones_are_dropped():
    full = np.arange(40, dtype=np.float32)[:, None]
    clips = [_clip("mug", 0, 12, full), _clip("mug", 20, 26, full)]
    segs = segments_from_clips(clips, step=4, keys=("transl",), min_frames=3)
    assert [s["name"] for s in segs] == ["s1/mug@0"]          # 20..25 -> 2 frames, dropped


def test_finite_difference_central_inside_one_sided_at_ends():
    x = torch.tensor([0.0, 1.0, 4.0, 9.0])
    v = finite_difference(x, 0.5)
    # (1-0)/.5, (4-0)/1, (9-1)/1, (9-4)/.5
    assert torch.allclose(v, torch.tensor([2.0, 4.0, 8.0, 10.0]))


def test_hinge_rates_take_the_short_way_round_pi():
    dt, w = 1 / 30, 0.4
    # a hinge turning at w through +pi, stored wrapped into [-pi, pi) as the pose mapping returns it
    raw = torch.pi - 0.02 + w * dt * torch.arange(5)
    wrapped = torch.remainder(raw + torch.pi, 2 * torch.pi) - torch.pi
    assert (wrapped[1:] - wrapped[:-1]).abs().max() > 6.0        # the stored angles jump by 2 pi
    v = hinge_rates(wrapped[:, None], dt)[:, 0]
    assert torch.allclose(v, torch.full((5,), w), atol=1e-4)
    # steps shorter than pi: exactly finite_difference (the wrap is applied only to the longer ones)
    x = torch.tensor([[0.0], [1.0], [2.5], [2.0]])
    assert torch.equal(hinge_rates(x, 0.5), finite_difference(x, 0.5))   # bit-identical off the wrap


def test_angular_velocity_of_constant_yaw_rate():
    dt, w = 1 / 30, 1.5
    t = torch.arange(6) * dt
    q = torch.stack([torch.zeros(6), torch.zeros(6), torch.sin(w * t / 2), torch.cos(w * t / 2)], 1)
    om = angular_velocity(q, dt)
    assert torch.allclose(om, torch.tensor([0.0, 0.0, w]).expand(6, 3), atol=1e-4)


@pytest.fixture(scope="module")
def stick(tmp_path_factory):
    mj = stick_humanoid_mjcf(tmp_path_factory.mktemp("stick") / "humanoid.xml")
    fk0 = ChainFK(mj, [])
    dofs = [f"{'_'.join(h[0] for h in b.hinges)}:{k}" for b in fk0.bodies for k in range(len(b.hinges))]
    return mj, dofs


def test_fk_rest_pose_and_one_hinge_by_hand(stick):
    mj, dofs = stick
    fk = ChainFK(mj, dofs, ["pelvis", "left_hip", "left_knee"])
    q = torch.zeros(1, len(dofs))
    q[0, dofs.index("left_hip_x_left_hip_y_left_hip_z:1")] = math.pi / 2      # hip about y by 90 deg
    P, Q = fk.fk(torch.tensor([[1.0, 2.0, 0.98]]), torch.tensor([[0.0, 0.0, 0.0, 1.0]]), q)
    assert torch.allclose(P[0, 1], torch.tensor([1.0, 2.1, 0.92]))
    # the knee hangs 0.4 m below the hip at rest; rotated 90 deg about y, -z turns into -x
    assert torch.allclose(P[0, 2], torch.tensor([1.0 - 0.4, 2.1, 0.92]), atol=1e-6)
    assert torch.allclose(Q[0, 2].abs(), torch.tensor([0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)]),
                          atol=1e-6)


def test_motion_lib_samples_interior_frames_and_offsets_clamp(stick):
    mj, dofs = stick
    fk = ChainFK(mj, dofs)
    segs = sine_segments(len(dofs), n_segments=2, frames=5, seed=0)
    ml = MotionLib(segs, fk, 1 / 30, seed=3)
    assert ml.num_frames == 10 and ml.valid.tolist() == [1, 2, 3, 6, 7, 8]
    f = ml.sample_frames(500)
    assert set(f.tolist()) == {1, 2, 3, 6, 7, 8}
    assert ml.offset(torch.tensor([3, 6]), 5).tolist() == [4, 9]       # clamped inside each segment
    st = ml.state(torch.tensor([2]))
    assert torch.allclose(st["joint_qd"][0], torch.as_tensor((segs[0].joint_q[3] - segs[0].joint_q[1]) * 15.0),
                          atol=1e-4)
    assert st["root_pose"].shape == (1, 7) and st["root_vel"].shape == (1, 6)
    # same seed -> same frames
    assert torch.equal(MotionLib(segs, fk, 1 / 30, seed=3).sample_frames(20), MotionLib(segs, fk, 1 / 30,
                                                                                         seed=3).sample_frames(20))


def test_sim_segments_reorders_hinges_to_the_scene_order():
    names = ["a_x", "a_y", "a_z", "b_x", "b_y", "b_z"]
    pm = PoseMapping(names, np.array([1, 1, 1, 2, 2, 2]), np.array([0, 1, 2, 0, 1, 2]), np.zeros(3))
    T = 3
    body = np.zeros((T, 63))
    body[:, 3:6] = [0.3, 0.0, 0.0]                      # joint 2 about x by 0.3 rad
    seg = {"name": "x", "global_orient": np.zeros((T, 3)), "body_pose": body,
           "right_hand_pose": np.zeros((T, 45)), "transl": np.ones((T, 3))}
    out = sim_segments([seg], pm, ["b_x", "a_x", "b_y", "a_y", "b_z", "a_z"])[0]
    assert np.allclose(out.joint_q[0], [0.3, 0, 0, 0, 0, 0], atol=1e-6)
    assert np.allclose(out.root_quat[0], [0, 0, 0, 1]) and np.allclose(out.root_pos[0], 1.0)
    with pytest.raises(ValueError, match="joint_names"):
        sim_segments([seg], pm, ["c_x"])


def test_motion_lib_rejects_empty():
    with pytest.raises(ValueError, match="no reference segment"):
        MotionLib([Segment("s", np.zeros((2, 3)), np.zeros((2, 4)), np.zeros((2, 1)))], None, 1 / 30)
