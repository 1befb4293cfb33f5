"""Each metric on a constructed case with a known answer (issue 7 "Must show")."""
import numpy as np
import pytest
import trimesh

from fullbody_grasp.config import load_config
from fullbody_grasp.eval import metrics as M
from fullbody_grasp.eval.geometry import (boundary_loops, cap_holes, inside_mesh, voxel_centres_inside,
                                          winding_number, to_object_frame)

EV = load_config("smoke", None).eval


def _box(size, centre=(0, 0, 0)):
    m = trimesh.creation.box(extents=[size] * 3)
    return np.asarray(m.vertices) + np.asarray(centre), np.asarray(m.faces)


def _body(T, z_low, xy_step=0.0):
    """A 'body' of 3 vertices: a foot point at height z_low sliding xy_step per frame in x, plus
    two vertices above it."""
    t = np.arange(T)
    foot = np.stack([t * xy_step, np.zeros(T), np.full(T, z_low)], axis=1)
    return np.stack([foot, foot + [0, 0, 0.5], foot + [0.1, 0, 1.0]], axis=1)


def test_gd_floating_5mm():
    assert M.ground_distance(M.lowest_z(_body(30, 0.005))) == pytest.approx(0.005)


def test_gd_mixes_floating_and_penetration():
    # two frames float 4 mm and 6 mm (mean 5), one penetrates 3 mm -> 5 + 3 = 8 mm; a zero frame counts in neither
    assert M.ground_distance(np.array([0.004, 0.006, -0.003, 0.0])) == pytest.approx(0.008)
    assert M.ground_distance(np.zeros(5)) == 0.0


def test_fs_sliding_2cm_per_frame_is_100_percent():
    assert M.foot_skating(_body(20, 0.0, 0.02), EV.foot_skate_m_per_frame, 30.0, EV.fs_reference_fps) == 1.0


def test_fs_still_and_half_sliding():
    assert M.foot_skating(_body(20, 0.0, 0.0), 0.01, 30.0, 30.0) == 0.0
    v = _body(11, 0.0, 0.0)
    v[6:, :, 0] += 0.05 * np.arange(5)[:, None]      # slides 5 cm/frame from frame 6 on: 4 of 10 steps
    assert M.foot_skating(v, 0.01, 30.0, 30.0) == pytest.approx(0.4)


def test_fs_threshold_scales_with_frame_rate():
    # 0.6 cm per frame at 60 fps = 1.2 cm per 30-fps frame: skating; at 30 fps it is not
    assert M.foot_skating(_body(20, 0.0, 0.006), 0.01, 60.0, 30.0) == 1.0
    assert M.foot_skating(_body(20, 0.0, 0.006), 0.01, 30.0, 30.0) == 0.0


def test_winding_number_closed_and_open():
    v, f = _box(1.0)
    w = winding_number(np.array([[0, 0, 0], [2, 0, 0], [0.4, 0.4, 0.4]]), v, f)
    assert w == pytest.approx([1, 0, 1], abs=1e-9)
    # remove the two triangles of the +z face: the open box, seen from the centre, covers 5/6 of the sphere
    keep = ~np.all(v[f][:, :, 2] > 0.49, axis=1)
    assert winding_number(np.zeros((1, 3)), v, f[keep])[0] == pytest.approx(5 / 6)
    loops = boundary_loops(f[keep])
    assert len(loops) == 1 and len(loops[0]) == 4
    vc, fc = cap_holes(v, f[keep], loops)
    assert winding_number(np.array([[0, 0, 0], [0, 0, 0.45]]), vc, fc) == pytest.approx([1, 1], abs=1e-9)
    assert trimesh.Trimesh(vc, fc, process=False).is_watertight


def test_voxel_volume_of_a_cube():
    v, f = _box(0.04)
    vox = voxel_centres_inside(v, f, EV.voxel_pitch_m, EV.winding_threshold)
    assert len(vox) == 8 ** 3 and len(vox) * EV.voxel_pitch_m ** 3 == pytest.approx(0.04 ** 3)


def test_iv_and_id_cube_half_inside_another():
    """Object: 4 cm cube at the origin. 'Hand': a 4 cm cube shifted 2 cm in x (subdivided, so it
    has vertices on its faces), half inside the object: overlap 2 x 4 x 4 cm = 32 cm^3 (the
    voxel grid, pitch 5 mm, aligns with the overlap: exact). The hand's vertices strictly inside
    the object lie on its face x = 0 (|y|, |z| < 2 cm); the deepest is the face centre (0, 0, 0),
    2 cm from every face of the object: ID = 2 cm."""
    ov, of = _box(0.04)
    hm = trimesh.creation.box(extents=[0.04] * 3).subdivide().subdivide()
    hv, hf = np.asarray(hm.vertices) + [0.02, 0, 0], np.asarray(hm.faces)
    vox = voxel_centres_inside(ov, of, EV.voxel_pitch_m, EV.winding_threshold)
    iv = M.interpenetration_volume(vox, hv, hf, EV.voxel_pitch_m, EV.winding_threshold)
    assert iv == pytest.approx(0.02 * 0.04 * 0.04)          # 32 cm^3
    idp = M.interpenetration_depth(hv, ov, of, EV.winding_threshold)
    assert idp == pytest.approx(0.02, abs=1e-9)


def test_id_zero_when_apart():
    ov, of = _box(0.04)
    hv, hf = _box(0.04, (0.1, 0, 0))
    assert M.interpenetration_depth(hv, ov, of, 0.5) == 0.0
    vox = voxel_centres_inside(ov, of, 0.005, 0.5)
    assert M.interpenetration_volume(vox, hv, hf, 0.005, 0.5) == 0.0


def test_contact_ratio_constructed():
    ov, of = _box(0.04)
    # 4 points: 3 mm, 4.9 mm outside the +x face (contact), 6 mm outside, 1 m away -> 0.5
    pts = np.array([[0.023, 0, 0], [0.0249, 0, 0], [0.026, 0, 0], [1.0, 0, 0]])
    far = pts + [0.01, 0, 0]                               # all > 5 mm away -> 0.0 (2 frames mean 0.25)
    assert M.contact_ratio(pts, ov, of, EV.contact_m) == pytest.approx(0.5)
    assert M.contact_ratio(np.stack([pts, far]), ov, of, EV.contact_m) == pytest.approx(0.25)


def _wrist_for(targets, hits, fps=30, dt_frames=2):
    """Wrist trajectory: for target k due at frame k*dt_frames, sit on it (hit) or 0.5 m away."""
    T = len(targets) * dt_frames + 10
    wrist = np.full((T, 3), 5.0)
    for k, (tg, h) in enumerate(zip(targets, hits)):
        wrist[k * dt_frames:(k + 1) * dt_frames] = tg if h else tg + [0.5, 0, 0]
    return wrist


def test_ttr_three_of_four_targets():
    targets = np.array([[0, 0, 1.0], [0.5, 0, 1.0], [1.0, 0, 1.0], [1.5, 0, 1.0]])   # 50 cm apart
    frames = np.arange(4) * 2
    wrist = _wrist_for(targets, [True, True, False, True])
    ok, tot = M.ttr_timed(wrist, targets, frames, 30, EV.ttr_radius_m, EV.ttr_seconds)
    assert ok / tot == 0.75
    # sequential: 3 reached at once (each the frame it becomes active); the third is never
    # within 12 cm in its 0.2 s = 6 frames window -> failed
    wrist_seq = np.full((40, 3), 5.0)
    wrist_seq[0], wrist_seq[1] = targets[0], targets[1]
    wrist_seq[8] = targets[3]
    ok, tot = M.ttr_sequential(wrist_seq, targets, 0, 30, EV.ttr_radius_m, EV.ttr_seconds)
    assert (ok, tot) == (3, 4)


def test_ttr_sequential_late_reach_fails():
    targets = np.array([[0, 0, 1.0]])
    wrist = np.full((20, 3), 5.0)
    wrist[6] = targets[0]                                   # frame 6 = 0.2 s after activation: too late
    assert M.ttr_sequential(wrist, targets, 0, 30, 0.12, 0.2) == (0, 1)
    wrist[5] = targets[0] + [0.119, 0, 0]                   # within 12 cm on the window's last frame
    assert M.ttr_sequential(wrist, targets, 0, 30, 0.12, 0.2) == (1, 1)


def test_grasp_success_cases():
    fps, hold = 30.0, EV.success_hold_seconds
    table = {"xmin": -0.5, "xmax": 0.5, "ymin": -0.5, "ymax": 0.5, "top": 0.75}
    T = 40
    xy = np.zeros((T, 2))
    sup = M.support_height(xy, table, EV.ground_z_m)
    assert np.all(sup == 0.75)
    lifted = np.r_[np.full(10, 0.75), np.full(30, 0.85)]       # lifted 10 cm for 30 frames = 1 s
    contact = np.ones(T, bool)
    assert M.grasp_success(M.held_mask(lifted, sup, EV.success_support_tol_m, contact), fps, hold)
    # never lifted (stays on the table): failure
    assert not M.grasp_success(M.held_mask(np.full(T, 0.752), sup, EV.success_support_tol_m, contact), fps, hold)
    # lifted for 10 frames (0.33 s) then dropped back on the table: failure
    dropped = np.r_[np.full(10, 0.75), np.full(10, 0.85), np.full(20, 0.75)]
    assert not M.grasp_success(M.held_mask(dropped, sup, EV.success_support_tol_m, contact), fps, hold)
    # held in the air but the hand lost contact (thrown): failure
    assert not M.grasp_success(M.held_mask(lifted, sup, EV.success_support_tol_m, np.zeros(T, bool)), fps, hold)
    # carried off the table at 0.5 m height: the floor is the support there -> held
    xy_off = np.tile([2.0, 0.0], (T, 1))
    sup_off = M.support_height(xy_off, table, EV.ground_z_m)
    assert np.all(sup_off == 0.0)
    assert M.grasp_success(M.held_mask(np.full(T, 0.5), sup_off, 0.01), fps, hold)
    # exactly 15 held frames = 0.5 s at 30 fps suffices, 14 does not
    assert M.grasp_success(np.r_[np.ones(15, bool), np.zeros(5, bool)], fps, hold)
    assert not M.grasp_success(np.r_[np.ones(14, bool), np.zeros(5, bool)], fps, hold)


def test_to_object_frame_inverts_pose():
    from scipy.spatial.transform import Rotation
    R = Rotation.from_rotvec([[0.3, -0.2, 1.0]]).as_matrix()
    t = np.array([[0.5, 0.1, 0.8]])
    p_obj = np.array([[[0.01, 0.02, 0.03], [0.1, 0, 0]]])
    world = p_obj @ R[0].T + t
    assert to_object_frame(world, R, t) == pytest.approx(p_obj)


def test_inside_mesh_bbox_shortcut():
    v, f = _box(1.0)
    assert inside_mesh(np.array([[0, 0, 0], [0.6, 0, 0]]), v, f, 0.5).tolist() == [True, False]
