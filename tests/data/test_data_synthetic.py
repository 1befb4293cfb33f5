"""Synthetic GRAB-format generator: kinematics against smplx, contacts from geometry, rigid
carrying, determinism, and the GRAB write -> read round trip of a generated sequence."""
from dataclasses import fields

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from fullbody_grasp.config import load_config
from fullbody_grasp.data import kinematics as K
from fullbody_grasp.data.grab import GrabSequence, read_sequence, write_sequence
from fullbody_grasp.data.objects import object_sdf
from fullbody_grasp.data.synthetic import (R_FINGERS, R_WRIST, generate_sequence, make_subject, subject_names,
                                           synthetic_plan)

torch.set_num_threads(1)
CFG = load_config("smoke")
SC = CFG.data.synthetic
H = CFG.sim.table_height


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    return write_synthetic_smplx(tmp_path_factory.mktemp("bm"), seed=0)


@pytest.fixture(scope="module")
def buf(model_file):
    return K.load_smplx_buffers(str(model_file))


@pytest.fixture(scope="module")
def subj(buf):
    return make_subject(buf, "s2", 0, SC.betas_std)


@pytest.fixture(scope="module")
def seq(buf, subj):
    return generate_sequence(buf, subj, "mug", "lift", 0, SC, 0, H, 120.0)


# ------------------------------------------------------------------ kinematics
def test_fk_and_subset_lbs_match_smplx(buf):
    from smplx.lbs import lbs
    fp = np.random.default_rng(0).normal(scale=0.3, size=(3, 165))
    vt = buf["v_template"].numpy()
    dirs = torch.cat([buf["shapedirs"], buf["expr_dirs"]], -1)
    v_ref, j_ref = lbs(torch.zeros(3, dirs.shape[-1]), torch.tensor(fp, dtype=torch.float32), buf["v_template"],
                       dirs, buf["posedirs"], buf["J_regressor"], buf["parents"], buf["weights"])
    J = buf["J_regressor"] @ buf["v_template"]
    _, pos = K.fk_joints(K.aa_to_mat_t(torch.tensor(fp, dtype=torch.float32).reshape(3, 55, 3)), J,
                         [int(p) for p in buf["parents"]], torch.zeros(3, 3))
    assert (pos - j_ref).abs().max() < 1e-5
    ids = np.arange(0, 10475, 11)
    np.testing.assert_allclose(K.smplx_vertices_subset(buf, vt, fp, ids), v_ref.numpy()[:, ids], atol=1e-5)
    np.testing.assert_allclose(K.smplx_vertices(buf, vt, fp), v_ref.numpy(), atol=1e-5)


def test_slerp_hand_computed():
    keys = np.array([[0, 0, 0.0], [0, 0, 1.0]])             # 0 -> 1 rad about z
    out = K.slerp_poses([0.0, 2.0], keys, [0.0, 0.5, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(out[:, 2], [0, 0.25, 0.5, 1.0, 1.0], atol=1e-9)
    assert K.smoothstep(0.5) == pytest.approx(0.5) and K.smoothstep(2.0) == 1.0


def test_ik_reaches_a_target(buf):
    J = (buf["J_regressor"] @ buf["v_template"]).numpy()
    par = [int(p) for p in buf["parents"]]
    target = J[R_WRIST] + np.array([0.15, -0.25, 0.2])       # right wrist moved down/forward, reachable
    R = Rotation.from_rotvec([0.3, 0.2, -0.4]).as_matrix()
    pose, err = K.solve_arm_ik(np.zeros((1, 165)), J, par, np.zeros((1, 3)), target[None], R[None],
                               (3, 6, 9, 14, 17, 19, 21), R_WRIST, np.array(SC.ik_mobility), 300, 0.05, 0.002, 0.05)
    assert err[0] < 0.003
    Rg, _ = K.fk_joints(K.aa_to_mat_t(torch.tensor(pose, dtype=torch.float32).reshape(1, 55, 3)),
                        torch.tensor(J), par, torch.zeros(1, 3))
    assert np.abs(Rg[0, R_WRIST].numpy() - R).max() < 0.05


# ------------------------------------------------------------------ subjects and plan
def test_subjects_and_plan():
    assert subject_names(3) == ["s1", "s2", "s10"]
    assert subject_names(10)[-1] == "s10" and len(set(subject_names(10))) == 10
    with pytest.raises(ValueError, match="n_subjects"):
        subject_names(1)
    plan = synthetic_plan(SC, 0)
    assert plan == synthetic_plan(SC, 0)
    subs = {p[0] for p in plan}
    assert subs == set(subject_names(SC.n_subjects))
    objs = {p[1] for p in plan}
    assert objs & set(SC.test_objects) and objs & set(SC.train_objects)   # both splits present


def test_subject_shape(buf, subj):
    assert subj.gender == "male"                                   # GRAB's s2
    d = np.abs(subj.vtemp - buf["v_template"].numpy()).max()
    assert d > 0.005                                               # betas reshape the template
    assert np.array_equal(make_subject(buf, "s2", 0, SC.betas_std).betas, subj.betas)


# ------------------------------------------------------------------ the generated sequence
# (marked slow: one 6 s sequence takes ~4 s of CPU, the determinism test generates two more)
@pytest.mark.slow
def test_sequence_shapes(seq):
    T = int(SC.seq_seconds * 120)
    assert seq.n_frames == T and seq.fullpose.shape == (T, 165) and seq.contact_body.shape == (T, 10475)
    assert seq.contact_object.shape == (T, len(seq.object_vertices))


@pytest.mark.slow
def test_contacts_after_grasp_not_while_walking(seq):
    g, w = seq.extras["grasp_frame"], seq.extras["walk_end_frame"]
    assert 0 < w < g < seq.n_frames - 60
    assert not seq.contact_body[: w].any() and not seq.contact_object[: w].any()
    assert (seq.contact_object[g:] > 0).any(1).all()               # every frame from the grasp on
    assert (seq.contact_body[g:] > 0).any(1).all()
    labels = set(np.unique(seq.contact_body[g:])) - {0}
    hand = {R_WRIST + 1} | {j + 1 for c in R_FINGERS.values() for j in c}
    assert labels <= hand
    fingers = {n for n, c in R_FINGERS.items() if set(j + 1 for j in c) & labels}
    assert len(fingers) >= 3                                        # a grasp, not a touch


def _hand_sdf_at_grasp(buf, seq, obj):
    """The right hand's vertex ids (palm and fingers), each one's owning joint, and its signed distance to
    ``obj``'s surface at the sequence's grasp frame (m; < 0 inside)."""
    g = seq.extras["grasp_frame"]
    owner = buf["weights"].numpy().argmax(1)
    ids = np.where(np.isin(owner, [R_WRIST] + [j for c in R_FINGERS.values() for j in c]))[0]
    v = K.smplx_vertices_subset(buf, seq.vtemp, seq.fullpose[[g]], ids)[0] + seq.transl[g]
    R = Rotation.from_rotvec(seq.object_global_orient[g]).as_matrix()
    return ids, owner[ids], object_sdf(obj, SC.object_pitch_m, SC.object_max_faces)((v - seq.object_transl[g]) @ R)


@pytest.mark.slow
def test_fingers_touch_without_deep_penetration(buf, seq):
    _, owner, d = _hand_sdf_at_grasp(buf, seq, "mug")
    assert d.min() > -0.006                                         # at most a few mm inside
    assert (d < SC.contact_m).sum() >= 10
    # issue 18: every finger that closed onto the object is in contact, a fraction of a mm deep
    # (no 2 mm gap), and the palm touches the surface (no backed-off palm)
    closure = seq.extras["closure"]
    vids = {n: np.where(np.isin(owner, j))[0] for n, j in R_FINGERS.items()}
    touching = [n for n in R_FINGERS if closure[n] < 1.0]
    assert len(touching) >= 3
    for n in touching:
        # the stop is 0.5 mm in at the first touching vertex; after the bisection's last step (and for
        # a thumb that bends three joints at once) the deepest vertex of the finger reaches ~2.7 mm
        assert -0.003 < d[vids[n]].min() < 0.0, (n, d[vids[n]].min())


@pytest.mark.slow
@pytest.mark.parametrize("obj", SC.train_objects)
def test_thumb_closes_onto_the_object_and_the_palm_touches(buf, subj, obj):
    """The open hand pre-shapes the thumb (``thumb_open``) before the wrist is backed off the object,
    so the palm, not a straight thumb, meets the surface, and the thumb then closes onto the object
    (issue 22: with a straight thumb the thumb touched first in most objects, held the palm 6-27 mm
    off and stopped at its first closure step, turning its joints at most 0.04 rad, so the hand prior's
    references never showed a moving thumb). Every training object, at its grasp frame."""
    seq = generate_sequence(buf, subj, obj, "lift", 0, SC, 0, H, 120.0)
    g = seq.extras["grasp_frame"]
    _, owner, d = _hand_sdf_at_grasp(buf, seq, obj)
    assert d[owner == R_WRIST].min() < SC.contact_m, "the palm is off the object"   # in contact (labels' 5 mm)
    assert seq.extras["closure"]["thumb"] < 1.0, "the thumb never reached the object"
    thumb = seq.fullpose[:, 120:165].reshape(-1, 15, 3)[:, [j - 40 for j in R_FINGERS["thumb"]]]
    ang = np.linalg.norm(thumb, axis=-1)                             # (T, 3) per thumb joint
    open_i = g - int(round(SC.close_seconds * 120.0))                 # the grasp pose, hand still open
    assert (np.abs(ang[g, 1:] - ang[open_i, 1:]) > 0.05).all(), "the thumb did not close"
    assert (np.abs(d[np.isin(owner, R_FINGERS["thumb"])].min()) < 0.003)       # touching, not deep in


def test_walk_is_foot_planted(buf, seq):
    """Ground-truth foot skating (the FS metric at 30 fps) of the walk <= 10 % (issue 18; the
    unplanted gait had 35-42 %), and the planted walk still covers most of the planned path."""
    from fullbody_grasp.eval.metrics import foot_skating

    w = seq.extras["walk_end_frame"]
    v = K.smplx_vertices(buf, seq.vtemp, np.ascontiguousarray(seq.fullpose[:w + 8:4])) + seq.transl[:w + 8:4, None]
    assert foot_skating(v, CFG.eval.foot_skate_m_per_frame, 30.0, CFG.eval.fs_reference_fps) <= 0.10
    assert np.abs(v[:, :, 2].min(1)).max() < 1e-3                   # a foot on the floor every frame
    assert np.linalg.norm(seq.transl[0, :2] - seq.transl[w, :2]) > 0.8


@pytest.mark.slow
def test_object_on_table_then_carried_rigidly(seq):
    g = seq.extras["grasp_frame"]
    ov = seq.object_vertices_world()
    np.testing.assert_allclose(ov[:g, :, 2].min(1), H, atol=1e-4)    # resting on the table top
    assert ov[-1, :, 2].min() > H + 0.05                           # lifted
    Rw = Rotation.from_rotvec(seq.extras["rhand"]["params"]["global_orient"]).as_matrix()
    pw = seq.extras["rhand"]["params"]["transl"]
    local = np.einsum("tji,tnj->tni", Rw[g:], ov[g:] - pw[g:, None])   # object in the wrist frame
    assert np.abs(local - local[0]).max() < 1e-4


@pytest.mark.slow
def test_walk_start_and_feet(buf, seq):
    p0, pe = seq.transl[0], seq.transl[seq.extras["walk_end_frame"]]
    assert 0.9 <= np.linalg.norm((p0 - pe)[:2]) <= 2.1
    v0 = K.smplx_vertices(buf, seq.vtemp, seq.fullpose[[0, -1]]) + seq.transl[[0, -1]][:, None]
    assert np.all(np.abs(v0[:, :, 2].min(1)) < 0.02)                # feet on the floor (z = 0)
    assert np.all(v0[:, :, 2].max(1) > 1.4)                        # upright, z up


@pytest.mark.slow
def test_determinism(buf, subj, seq):
    again = generate_sequence(buf, subj, "mug", "lift", 0, SC, 0, H, 120.0)
    for f in fields(GrabSequence):
        a, b = getattr(seq, f.name), getattr(again, f.name)
        if isinstance(a, np.ndarray):
            assert np.array_equal(a, b), f.name
    other = generate_sequence(buf, subj, "mug", "lift", 0, SC, 1, H, 120.0)
    assert not np.array_equal(other.transl, seq.transl)


@pytest.mark.slow
def test_round_trip_synthetic(tmp_path, model_file, seq):
    p = write_sequence(seq, tmp_path, model_path=model_file)
    back = read_sequence(p, tmp_path)
    for f in fields(GrabSequence):
        if f.name in ("path", "extras", "left_hand_pca", "right_hand_pca"):
            continue
        a, b = getattr(seq, f.name), getattr(back, f.name)
        if isinstance(a, np.ndarray):
            assert a.shape == b.shape and a.dtype == b.dtype, f.name
            assert np.array_equal(a, b), f.name
        else:
            assert a == b, f.name
    assert back.right_hand_pca.shape == (seq.n_frames, 24)
