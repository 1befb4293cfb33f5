"""Preprocessing end to end on the synthetic SMPL-X model: a GRAB-format sequence is written,
read back by the GRAB reader and preprocessed; the paper's properties are checked on the output."""
import json

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial import cKDTree

from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
from fullbody_grasp.config import load_config
from fullbody_grasp.data.grab import GrabSequence, read_sequence, write_sequence
from fullbody_grasp.data.preprocess import NoContact, clip_windows, preprocess_sequence, targets
from fullbody_grasp.data.preprocess_align import R_HAND_JOINTS, SmplxPoser, hand_vertex_ids
from fullbody_grasp.data.preprocess_dataset import preprocess_dataset
from fullbody_grasp.data.preprocess_io import load_clips

torch.set_num_threads(1)
FPS = 120.0


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    return write_synthetic_smplx(tmp_path_factory.mktemp("smplx"))


@pytest.fixture(scope="module")
def cfg():
    return load_config("smoke")


def make_sequence(model_file, T=240, f0=120, scale=1.06, subject="s2", name="sphere_lift", contact=True,
                  seed=0, thumb=0.0) -> GrabSequence:
    """A standing subject (template = neutral x ``scale``, floating 5 cm too high) raising the right
    arm; a sphere overlapping the right fingertips is touched from frame ``f0`` on. Contacts are
    labelled from geometry (vertices within 2 cm), as GRAB's are."""
    r = np.random.default_rng(seed)
    with np.load(model_file) as m:
        vt = m["v_template"].astype(np.float32) * scale
        faces = m["f"].astype(np.int64)
    t = np.arange(T) / FPS
    body_pose = np.zeros((T, 63), np.float32)
    body_pose[:, (17 - 1) * 3 + 2] = 0.3 * np.sin(np.pi * t / t[-1])          # right shoulder
    body_pose[:, (19 - 1) * 3 + 1] = 0.4 * np.minimum(t / t[f0], 1.0)        # right elbow
    body_pose += r.normal(0, 0.01, body_pose.shape).astype(np.float32)
    go = np.tile(np.array([np.pi / 2, 0, 0], np.float32), (T, 1))             # y-up -> z-up, as GRAB
    transl = np.stack([0.2 * t, np.zeros(T), 1.0 + 0.01 * np.sin(4 * t)], 1).astype(np.float32)
    rh = np.zeros((T, 45), np.float32)
    rh[:, 2::3] = -0.3 * np.minimum(t / t[f0], 1.0)[:, None]                  # fingers curl a little
    rh[:, 36:45] += thumb * np.minimum(t / t[f0], 1.0)[:, None]               # right thumb (joints 52-54)
    z3 = np.zeros((T, 3), np.float32)
    params = dict(transl=transl, global_orient=go, body_pose=body_pose, jaw_pose=z3, leye_pose=z3,
                  reye_pose=z3, left_hand_pose=np.zeros((T, 45), np.float32), right_hand_pose=rh)
    subj = SmplxPoser(model_file, v_template=vt)
    posed = np.arange(f0, T) if contact else np.array([f0 + 30])
    verts = np.zeros((T, 10475, 3))
    verts[posed] = subj.pose(params, frames=posed)[0]
    hid = hand_vertex_ids(subj.lbs_weights)
    vjoint = subj.lbs_weights[hid].argmax(1)
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    centre = verts[f0 + 30, [8079, 7669]].mean(0)                         # between thumb and index tip
    ov = np.asarray(sphere.vertices, np.float32)
    obj_t = np.tile(centre.astype(np.float32), (T, 1))
    table = trimesh.creation.box((0.6, 0.6, 0.04))
    tab_t = np.tile(np.array([centre[0], centre[1], centre[2] - 0.05], np.float32), (T, 1))
    cb = np.zeros((T, 10475), np.int32)
    co = np.zeros((T, len(ov)), np.int32)
    if contact:
        for f in range(f0, T):
            hv, ow = verts[f, hid], ov + obj_t[f]
            d, nn = cKDTree(hv).query(ow)
            co[f, d < 0.02] = vjoint[nn[d < 0.02]] + 1
            d2, _ = cKDTree(ow).query(hv)
            cb[f, hid[d2 < 0.02]] = vjoint[d2 < 0.02] + 1
        assert (co[f0] > 0).any() and not (co[:f0] > 0).any()
    return GrabSequence(
        subject=subject, gender="male", object_name=name.split("_")[0], intent="lift", framerate=FPS,
        expression=np.zeros((T, 10), np.float32), vtemp=vt, vtemp_faces=faces,
        object_transl=obj_t, object_global_orient=np.zeros((T, 3), np.float32),
        object_vertices=ov, object_faces=np.asarray(sphere.faces, np.int64),
        table_transl=tab_t, table_global_orient=np.zeros((T, 3), np.float32),
        table_vertices=np.asarray(table.vertices, np.float32), table_faces=np.asarray(table.faces, np.int64),
        contact_body=cb, contact_object=co, name=name, left_hand_pca=np.zeros((T, 24), np.float32),
        right_hand_pca=np.zeros((T, 24), np.float32), **params)


@pytest.fixture(scope="module")
def roundtrip(model, cfg, tmp_path_factory):
    root = tmp_path_factory.mktemp("grab")
    seq = make_sequence(model)
    path = write_sequence(seq, root)
    back = read_sequence(path, root, model_path=model)
    neutral = SmplxPoser(model)
    subject = SmplxPoser(model, v_template=back.vtemp)
    res = preprocess_sequence(back, subject, neutral, cfg.preprocess, seed=0)
    return root, path, back, neutral, subject, res


def test_feet_on_ground_within_1mm(roundtrip):
    _, _, seq, neutral, _, res = roundtrip
    assert np.abs(seq.transl[:, 2]).min() > 0.5          # the input floats: the step has work to do
    v, _ = neutral.pose({k: np.asarray(x, np.float32) for k, x in res.params.items()})
    lowest = v[..., 2].min(axis=1)
    assert np.abs(lowest).max() < 1e-3                    # every frame, the lowest vertex at z = 0
    assert res.feet_ground_error_m < 1e-3


def test_neutral_keeps_pelvis_and_pose(roundtrip):
    _, _, seq, neutral, subject, res = roundtrip
    sp = {k: v for k, v in seq.smplx_params().items() if k != "expression"}
    _, js = subject.pose(sp, frames=[0, 200], need_vertices=False)
    np.testing.assert_allclose(res.joints[[0, 200], 0, :2], js[:, 0, :2], atol=1e-5)   # pelvis x, y kept
    np.testing.assert_allclose(res.joints[[0, 200], 0, 2] - res.ground_offset[[0, 200]], js[:, 0, 2], atol=1e-5)
    np.testing.assert_array_equal(res.params["body_pose"], seq.body_pose)              # pose unchanged


def test_object_follows_thumb_joint(roundtrip, cfg):
    _, _, seq, _, subject, res = roundtrip
    sp = {k: v for k, v in seq.smplx_params().items() if k != "expression"}
    _, js = subject.pose(sp, frames=[res.ref_best], need_vertices=False)
    j = cfg.preprocess.align_joint
    shift = res.joints[res.ref_best, j] - js[0, j]
    np.testing.assert_allclose(res.object_transl - seq.object_transl, np.tile(shift, (seq.n_frames, 1)), atol=1e-5)
    np.testing.assert_allclose(res.table_transl - seq.table_transl, np.tile(shift, (seq.n_frames, 1)), atol=1e-5)
    assert np.linalg.norm(shift) > 0.005                  # a 6 % taller subject: a real offset


def test_references_and_targets(roundtrip, cfg):
    _, _, seq, _, _, res = roundtrip
    pc = cfg.preprocess
    assert res.first_contact == 120
    assert 120 <= res.ref_best <= 120 + 120
    assert res.ref_best in res.ref_frames and 1 <= len(res.ref_frames) <= 1 + 2 * pc.n_reference_neighbours
    for split in ("train", "goal_test"):
        for s, e in clip_windows(res, split, pc):
            assert (e - s) / FPS <= pc.max_clip_seconds
            tg = targets(res, s, e, pc)
            assert tg["target_frames"][0] == res.first_contact - s
            np.testing.assert_allclose(np.diff(tg["target_times"]), 1 / 15, rtol=0, atol=1e-12)
            assert np.all(tg["target_frames"] % 4 == 0)   # on the 30 Hz grid
            np.testing.assert_allclose(tg["wrist_target_pos"][0], res.joints[res.first_contact, 21])
    assert res.ref["hand_points_obj"].shape == (len(res.ref_frames), 21, 3)
    assert res.ref["contact_joints"].shape == (len(res.ref_frames), 16) and res.ref["contact_joints"].any()


def test_refinement_reduces_penetration_on_sphere(roundtrip):
    res = roundtrip[-1]
    assert res.refine_before["penetration_depth_m"] > 0.003   # the sphere overlaps the fingertips
    assert res.refine_after["penetration_depth_m"] < res.refine_before["penetration_depth_m"]


def test_refinement_pushes_smplx_hand_out_of_box(model, cfg):
    """A hand pushed into a box: the refined SMPL-X hand penetrates less (wrist and body fixed)."""
    from fullbody_grasp.data.preprocess import refine_references

    neutral = SmplxPoser(model)
    P = {"transl": np.zeros((1, 3)), "global_orient": np.zeros((1, 3)), "body_pose": np.zeros((1, 63)),
         "right_hand_pose": np.zeros((1, 45))}
    v, _ = neutral.pose(P)
    hid = hand_vertex_ids(neutral.lbs_weights)
    tips = v[0, [8079, 7669, 7794, 7905, 8022]]
    # a box whose top face lies 1 cm above the lowest fingertip: the fingers are pushed into it
    top = tips[:, 1].min() + 0.01
    box = trimesh.creation.box((0.3, 0.2, 0.3), transform=trimesh.transformations.translation_matrix(
        [tips[:, 0].mean(), top - 0.1, tips[:, 2].mean()]))
    T = 1
    seq = make_box_seq(box, v[0], hid, T)
    pc = cfg.preprocess
    pose, masks, before, after, *_ = refine_references(neutral, P, np.array([0]), seq, np.eye(3)[None],
                                                       np.zeros((1, 3)), hid, pc, seed=0)
    assert before[0]["penetration_depth_m"] > 0.005
    assert after[0]["penetration_depth_m"] < 0.7 * before[0]["penetration_depth_m"]
    assert np.abs(pose).max() < 0.5                        # still close to the captured (flat) pose


def make_box_seq(box, verts, hid, T):
    class S:  # the fields refine_references reads
        pass
    s = S()
    s.object_vertices = np.asarray(box.vertices, np.float32)
    s.object_faces = np.asarray(box.faces, np.int64)
    cb = np.zeros((T, 10475), np.int32)
    inside = box.contains(verts[hid])
    cb[0, hid[inside]] = 1
    s.contact_body = cb
    return s


def test_no_contact_is_skipped_and_counted(model, cfg, tmp_path):
    seq = make_sequence(model, T=160, contact=False, name="cube_lift")
    root = tmp_path / "grab"
    path = write_sequence(seq, root)
    back = read_sequence(path, root, model_path=model)
    with pytest.raises(NoContact, match="cube_lift"):
        preprocess_sequence(back, SmplxPoser(model), SmplxPoser(model), cfg.preprocess)


@pytest.mark.slow
def test_dataset_files_and_loader(model, cfg, tmp_path):
    """Two sequences (one train, one goal_test) + one without contact -> files, index, summary, Clips."""
    root = tmp_path / "grab"
    p1 = write_sequence(make_sequence(model, T=240, name="cylinder_lift", subject="s1"), root)
    p2 = write_sequence(make_sequence(model, T=240, name="mug_lift", subject="s2", scale=0.95, thumb=0.6), root)
    p3 = write_sequence(make_sequence(model, T=160, name="cube_pass", subject="s2", contact=False), root)
    out = tmp_path / "pre"
    out.mkdir()
    entries = [(p1, ["train"]), (p2, ["goal_test"]), (p3, ["train"])]
    summary = preprocess_dataset(entries, root, model, cfg, out, "synthetic")
    assert summary["skipped_no_contact"] == 1 and summary["sequences_used"] == 2
    assert summary["clips"]["train"] >= 1 and summary["clips"]["goal_test"] == 1 and summary["clips"]["s10_test"] == 0
    assert summary["feet_ground_error_mm"] < 1.0
    assert summary["max_clip_seconds"] <= 4.0
    idx = json.loads((out / "index.json").read_text())
    assert idx["data_source"] == "synthetic" and idx["policy_frame_step"] == 4
    clips = load_clips(out, "goal_test")
    c = clips[0]
    assert c.object_name == "mug" and c.split == "goal_test" and c.n_frames <= 480
    assert c.ref_frames[c.ref_best] >= c.first_contact
    np.testing.assert_allclose(np.diff(c.target_times), 1 / 15, atol=1e-6)
    c30 = c.at_policy_rate(4)
    assert c30.fps == 30.0 and c30.n_frames == -(-c.n_frames // 4)
    np.testing.assert_allclose(c30.joints[c30.target_frames, 21], c.wrist_target_pos, atol=1e-6)
    assert load_clips(out, "s10_test") == []
    stats = np.load(out / "pose_stats.npz")
    assert stats["euler_xyz_min"].shape == (55, 3) and np.all(stats["euler_xyz_min"] <= stats["euler_xyz_max"])
    # issue 18: the humanoid's limits (whole dataset + margin, joined with the anatomical ranges)
    # contain every pose of the test clip, whose thumb goes 0.6 rad beyond anything in train
    from scipy.spatial.transform import Rotation

    from fullbody_grasp.bodymodel.skeleton import JOINT_NAMES
    from fullbody_grasp.humanoid.limits import humanoid_limits

    assert summary["pose_stats_from"] == "all sequences (every split)"
    lim, src = humanoid_limits(list(JOINT_NAMES), cfg.humanoid, out / "pose_stats.npz")
    assert "joined with the anatomical" in src
    fp = np.concatenate([c.global_orient, c.body_pose, c.jaw_pose, c.leye_pose, c.reye_pose, c.left_hand_pose,
                         c.right_hand_pose], 1).reshape(c.n_frames, 55, 3)
    eul = Rotation.from_rotvec(fp.reshape(-1, 3)).as_euler("XYZ").reshape(fp.shape)[:, 1:]   # hinged joints
    assert np.abs(c.right_hand_pose[:, 36:45]).max() > 0.3            # the thumb really moves beyond train
    assert np.all(eul >= lim[1:, :, 0] - 1e-6) and np.all(eul <= lim[1:, :, 1] + 1e-6)
    with pytest.raises(ValueError, match="unknown split"):
        load_clips(out, "test")
