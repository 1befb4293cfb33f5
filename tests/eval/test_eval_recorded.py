"""Issue 23: the ground-truth metrics measure the data as recorded, before the per-frame ground
alignment (SPEC decision 10), and the success holds shift body and object together."""
from dataclasses import dataclass

import numpy as np
import pytest

from fullbody_grasp.eval import metrics as M
from fullbody_grasp.eval.ground_truth import hold_items, recorded_clip


@dataclass
class _Clip:      # the Clip fields recorded_clip / hold_items use
    name: str
    object_name: str
    transl: np.ndarray
    joints: np.ndarray
    fingertips: np.ndarray
    object_transl: np.ndarray
    table_transl: np.ndarray
    object_global_orient: np.ndarray
    global_orient: np.ndarray
    body_pose: np.ndarray
    right_hand_pose: np.ndarray
    ground_offset: np.ndarray
    ref_frames: np.ndarray
    ref_best: int


def _clip(g):
    T = len(g)
    z = np.zeros((T, 3))
    joints = np.zeros((T, 55, 3))
    joints[:, 0, 2] = 0.9 + np.asarray(g)          # aligned pelvis height includes the shift
    return _Clip("s1/x@0", "mug", z + [0, 0, 0.9] + np.c_[z[:, :2], g], joints, np.zeros((T, 5, 3)),
                 z + [0.5, 0, 0.8], z + [0.5, 0, 0.75], z, z, np.zeros((T, 63)), np.zeros((T, 45)),
                 np.asarray(g, float), np.array([1]), 0)


def test_recorded_clip_undoes_the_ground_alignment_and_gd_measures_it():
    g = np.array([0.01, -0.02, 0.03])               # preprocessing lifted frame 0 by 1 cm, lowered frame 1 ...
    c = _clip(g)
    r = recorded_clip(c)
    assert np.allclose(r.transl[:, 2], 0.9) and np.allclose(r.joints[:, 0, 2], 0.9)
    assert np.allclose(r.object_transl[:, 2], 0.8 + 0.02) and np.allclose(r.table_transl[:, 2], 0.75 + 0.02)
    assert np.allclose(r.ground_offset, 0.0) and np.allclose(c.transl[:, 2], 0.9 + g)   # the input is untouched
    # aligned: every frame's lowest vertex at 0 -> GD 0 by construction; recorded: lowest = -g
    aligned_low = np.zeros(3)
    recorded_low = aligned_low - g                    # [-0.01, 0.02, -0.03]
    assert M.ground_distance(aligned_low) == 0.0
    assert M.ground_distance(recorded_low) == pytest.approx(0.02 + 0.02)   # floating 2 cm + penetrating 2 cm


def test_hold_frames_shift_body_and_object_together():
    g = np.array([0.01, -0.02, 0.03])
    c = _clip(g)
    items = hold_items(c, {"boundary": 0, "approaching": {"x": 1}, "manipulation": {"x": 1}})
    (ph0, f0, (_, p0, o0, _)), (ph1, f1, (_, p1, o1, _)) = items
    assert (ph0, f0, ph1, f1) == ("approaching", 0, "manipulation", 2)
    # body as aligned (feet on the floor); object = recorded + the frame's shift: the recorded
    # hand-object offset is kept (recorded body z 0.9, recorded object z 0.82)
    for f, p, o in ((0, p0, o0), (2, p1, o1)):
        assert p["transl"][2] == pytest.approx(0.9 + g[f])
        assert o[2] - p["transl"][2] == pytest.approx(0.82 - 0.9)


def test_reference_frame_outside_the_clip_is_a_clear_error():
    c = _clip(np.zeros(3))
    c.ref_frames = np.array([7])
    with pytest.raises(ValueError, match="outside the clip"):
        recorded_clip(c)
