"""GRAB reader/writer: exact round trip, and a clear error for each bad input."""
from dataclasses import fields

import numpy as np
import pytest
import trimesh

from fullbody_grasp.data.grab import (GrabSequence, axis_angle_to_pca, list_sequences, pca_to_axis_angle,
                                      read_npz_dict, read_sequence, rigid_transform, validate_sequence,
                                      write_sequence)


def fake_sequence(T=7, seed=0) -> GrabSequence:
    """A small random sequence in GrabSequence form (no body model needed)."""
    r = np.random.default_rng(seed)
    f = lambda *s: r.normal(size=s).astype(np.float32)  # noqa: E731
    box = trimesh.creation.box((0.05, 0.06, 0.07))
    table = trimesh.creation.box((1.0, 0.6, 0.05))
    n = len(box.vertices)
    cb = np.zeros((T, 10475), np.int32)
    cb[3:, 8079] = 41
    co = np.zeros((T, n), np.int32)
    co[3:, 0] = 41
    return GrabSequence(
        subject="s2", gender="male", object_name="cube", intent="lift", framerate=120.0,
        transl=f(T, 3), global_orient=f(T, 3), body_pose=f(T, 63), jaw_pose=f(T, 3), leye_pose=f(T, 3),
        reye_pose=f(T, 3), left_hand_pose=f(T, 45), right_hand_pose=f(T, 45), expression=f(T, 10),
        vtemp=f(10475, 3), vtemp_faces=r.integers(0, 10475, (20908, 3)),
        object_transl=f(T, 3), object_global_orient=f(T, 3),
        object_vertices=np.asarray(box.vertices, np.float32), object_faces=np.asarray(box.faces, np.int64),
        table_transl=f(T, 3), table_global_orient=f(T, 3),
        table_vertices=np.asarray(table.vertices, np.float32), table_faces=np.asarray(table.faces, np.int64),
        contact_body=cb, contact_object=co, betas=f(10), name="cube_lift_1",
        left_hand_pca=f(T, 24), right_hand_pca=f(T, 24))


def assert_same(a: GrabSequence, b: GrabSequence):
    for fl in fields(GrabSequence):
        if fl.name in ("path", "extras"):
            continue
        x, y = getattr(a, fl.name), getattr(b, fl.name)
        if isinstance(x, np.ndarray):
            assert x.shape == y.shape and x.dtype == y.dtype, fl.name
            np.testing.assert_array_equal(x, y, err_msg=fl.name)
        else:
            assert x == y, fl.name


def test_round_trip_exact(tmp_path):
    s = fake_sequence()
    p = write_sequence(s, tmp_path)
    assert p == tmp_path / "grab" / "s2" / "cube_lift_1.npz"
    assert (tmp_path / "tools/subject_meshes/male/s2.ply").is_file()
    assert np.load(tmp_path / "tools/subject_meshes/male/s2_betas.npy").shape == (1, 10)
    with np.load(p, allow_pickle=True) as z:       # GRAB's layout: every key a 0-d object array
        assert all(z[k].shape == () and z[k].dtype == object for k in z.files)
        assert z["body"].item()["params"]["fullpose"].shape == (7, 165)
    back = read_sequence(p, tmp_path)
    assert_same(s, back)
    assert list_sequences(tmp_path) == [p]


def test_pca_conversion_inverse():
    r = np.random.default_rng(1)
    comps, mean = r.normal(size=(45, 45)), r.normal(size=45)
    pose = r.normal(size=(5, 45)).astype(np.float32)
    pca = axis_angle_to_pca(pose, comps, mean, 45)
    np.testing.assert_allclose(pca_to_axis_angle(pca, comps, mean), pose, atol=1e-4)


def test_rigid_transform_hand_computed():
    v = np.array([[1.0, 0.0, 0.0]])
    out = rigid_transform(v, np.array([[0, 0, np.pi / 2]]), np.array([[0, 0, 1.0]]))
    np.testing.assert_allclose(out[0, 0], [0, 1, 1], atol=1e-6)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        read_sequence(tmp_path / "nope.npz", tmp_path)
    with pytest.raises(FileNotFoundError, match="grab_root"):
        list_sequences(tmp_path)


def test_truncated_npz(tmp_path):
    p = write_sequence(fake_sequence(), tmp_path)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="corrupt or truncated"):
        read_npz_dict(p)
    p.write_bytes(b"garbage")
    with pytest.raises(ValueError, match="cube_lift_1.npz"):
        read_sequence(p, tmp_path)


def _rewrite(p, mutate):
    d = read_npz_dict(p)
    mutate(d)
    from fullbody_grasp.data.grab import _obj
    np.savez(p, **{k: _obj(v) for k, v in d.items()})


def test_missing_key(tmp_path):
    p = write_sequence(fake_sequence(), tmp_path)
    _rewrite(p, lambda d: d["contact"].pop("object"))
    with pytest.raises(ValueError, match=r"missing key 'contact.object'"):
        read_sequence(p, tmp_path)
    _rewrite(p, lambda d: d.pop("table"))
    with pytest.raises(ValueError, match=r"missing key 'table'"):
        read_sequence(p, tmp_path)


def test_wrong_shape(tmp_path):
    p = write_sequence(fake_sequence(), tmp_path)
    _rewrite(p, lambda d: d["body"]["params"].update(body_pose=np.zeros((7, 60))))
    with pytest.raises(ValueError, match=r"body.params.body_pose' has shape"):
        read_sequence(p, tmp_path)


def test_zero_frames(tmp_path):
    p = write_sequence(fake_sequence(), tmp_path)
    _rewrite(p, lambda d: d.update(n_frames=0))
    with pytest.raises(ValueError, match="n_frames = 0"):
        read_sequence(p, tmp_path)


def test_missing_mesh(tmp_path):
    p = write_sequence(fake_sequence(), tmp_path)
    (tmp_path / "tools/object_meshes/contact_meshes/cube.ply").unlink()
    with pytest.raises(FileNotFoundError, match="cube.ply"):
        read_sequence(p, tmp_path)


def test_no_contact_and_nan():
    s = fake_sequence()
    validate_sequence(s)
    s.contact_object[:] = 0
    with pytest.raises(ValueError, match="no hand-object contact"):
        validate_sequence(s)
    s = fake_sequence()
    s.transl[2, 1] = np.nan
    with pytest.raises(ValueError, match="'transl' holds NaN"):
        validate_sequence(s)


def test_object_pose_follows_grab_row_vector_convention(tmp_path):
    """SPEC decision 9: a GRAB file's object vertices are ``v @ R + t`` (row vectors, GRAB's
    tools/objectmodel.py). The object pose of the file is written here by the test itself (not by
    our writer); the reader's world vertices must match v @ R + t to < 1 mm, and differ from the
    column-vector reading R v + t (the old bug) by far more."""
    from scipy.spatial.transform import Rotation

    s = fake_sequence(T=5, seed=3)
    p = write_sequence(s, tmp_path)
    with np.load(p, allow_pickle=True) as z:
        d = {k: z[k] for k in z.files}
    r = np.random.default_rng(7)
    aa = Rotation.random(5, random_state=11).as_rotvec().astype(np.float32)   # large rotations
    t = r.normal(size=(5, 3)).astype(np.float32)
    obj = d["object"].item()
    obj["params"] = {"transl": t, "global_orient": aa}
    tab = d["table"].item()
    tab["params"] = {"transl": t[::-1].copy(), "global_orient": aa[::-1].copy()}
    d["object"], d["table"] = np.array(obj, dtype=object), np.array(tab, dtype=object)
    np.savez_compressed(p, **d)

    seq = read_sequence(p, tmp_path)
    v = np.asarray(s.object_vertices, np.float64)
    R = Rotation.from_rotvec(aa).as_matrix()
    expect = np.einsum("nj,tjk->tnk", v, R) + t[:, None]                      # v @ R + t
    got = seq.object_vertices_world()
    assert np.abs(got - expect).max() < 1e-3
    wrong = np.einsum("tij,nj->tni", R, v) + t[:, None]                       # R v + t
    assert np.abs(wrong - expect).max() > 0.02
    vt = np.asarray(s.table_vertices, np.float64)
    expect_t = np.einsum("nj,tjk->tnk", vt, R[::-1]) + t[::-1, None]
    assert np.abs(seq.table_vertices_world() - expect_t).max() < 1e-3
    # and our writer writes the same convention back
    p2 = write_sequence(seq, tmp_path / "again")
    with np.load(p2, allow_pickle=True) as z:
        np.testing.assert_allclose(z["object"].item()["params"]["global_orient"], aa, atol=1e-6)
