"""The synthetic SMPL-X model file: loads through smplx, poses sensibly, bad files fail clearly."""
import numpy as np
import pytest
import torch

from fullbody_grasp.bodymodel.model import REQUIRED_KEYS, create_body_model, validate_model_file
from fullbody_grasp.bodymodel.skeleton import JOINT_INDEX as JI, NUM_FACES, NUM_VERTICES, PARENTS, VERTEX_IDS
from fullbody_grasp.bodymodel.synthetic import build_synthetic_arrays, write_synthetic_smplx

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("bm")
    write_synthetic_smplx(d, seed=0)
    return d


@pytest.fixture(scope="module")
def arrays(model_dir):
    with np.load(model_dir / "smplx" / "SMPLX_NEUTRAL.npz") as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def body(model_dir):
    return create_body_model(model_dir, flat_hand_mean=True)


def test_file_has_real_shapes(arrays):
    assert arrays["v_template"].shape == (NUM_VERTICES, 3) and arrays["f"].shape == (NUM_FACES, 3)
    assert arrays["shapedirs"].shape == (NUM_VERTICES, 3, 400)
    assert arrays["posedirs"].shape == (NUM_VERTICES, 3, 486)
    assert arrays["f"].max() < NUM_VERTICES
    parents = arrays["kintree_table"][0].copy()
    parents[0] = -1
    assert np.array_equal(parents, PARENTS)
    np.testing.assert_allclose(arrays["weights"].sum(1), 1.0, atol=1e-9)
    comps = arrays["hands_componentsr"]
    np.testing.assert_allclose(comps @ comps.T, np.eye(45), atol=1e-9)


def test_forward_counts_and_rest_geometry(body, arrays):
    out = body()
    assert out.vertices.shape == (1, NUM_VERTICES, 3)
    assert out.joints.shape == (1, 127, 3)
    v = out.vertices[0].detach().numpy()
    height = v[:, 1].max() - v[:, 1].min()
    assert 1.6 < height < 1.85, height
    J = out.joints[0].detach().numpy()
    assert J[JI["left_hip"], 0] > 0 > J[JI["right_hip"], 0]          # SMPL-X: +x is the body's left
    assert J[JI["head"], 1] > J[JI["neck"], 1] > J[JI["pelvis"], 1] > J[JI["left_knee"], 1]
    # smplx's fixed vertex ids sit where their names say
    assert v[VERTEX_IDS["rindex"], 0] < J[JI["right_index3"], 0] < -0.75           # right fingertip beyond DIP
    assert v[VERTEX_IDS["lthumb"], 2] > J[JI["left_wrist"], 2] + 0.05              # thumb points forward
    assert v[VERTEX_IDS["LHeel"], 2] < J[JI["left_ankle"], 2] < v[VERTEX_IDS["LBigToe"], 2]
    assert v[VERTEX_IDS["nose"], 2] > 0.08 and abs(v[VERTEX_IDS["nose"], 0]) < 0.01
    assert v[VERTEX_IDS["lear"], 0] > 0.06 > -0.06 > v[VERTEX_IDS["rear"], 0]
    # the regressor reproduces the rest joints
    np.testing.assert_allclose(arrays["J_regressor"] @ arrays["v_template"], J[:55], atol=1e-3)


def test_betas_change_the_body(body):
    rest = body().vertices[0].detach().numpy()
    betas = torch.zeros(1, 10)
    betas[0, 0] = 2.0
    tall = body(betas=betas).vertices[0].detach().numpy()
    assert (tall[:, 1].max() - tall[:, 1].min()) - (rest[:, 1].max() - rest[:, 1].min()) > 0.05
    for k in range(1, 10):
        b = torch.zeros(1, 10)
        b[0, k] = 1.0
        d = np.linalg.norm(body(betas=b).vertices[0].detach().numpy() - rest, axis=1).max()
        assert d > 0.005, f"beta {k} moves vertices by only {d} m"


def test_lbs_bends_the_elbow(body, arrays):
    w = arrays["weights"]
    pose = torch.zeros(1, 63)
    pose[0, 3 * (JI["left_elbow"] - 1) + 1] = -np.pi / 2          # forearm swings forward (+z)
    out = body(body_pose=pose)
    rest = body().vertices[0].detach().numpy()
    v = out.vertices[0].detach().numpy()
    J = out.joints[0].detach().numpy()
    elbow, wrist = J[JI["left_elbow"]], J[JI["left_wrist"]]
    assert wrist[2] - elbow[2] > 0.2 and abs(wrist[0] - elbow[0]) < 0.01
    fore = w[:, JI["left_elbow"]] > 0.99
    upper = w[:, JI["left_shoulder"]] > 0.99
    # forearm moves rigidly (rotation by 90 deg about y around the elbow) and the upper arm stays
    R = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0]], float)  # R_y(-pi/2)
    np.testing.assert_allclose(v[fore], (rest[fore] - elbow) @ R.T + elbow, atol=2e-3)
    np.testing.assert_allclose(v[upper], rest[upper], atol=1e-6)
    # the crease stays near the joint: blended vertices lie within 8 cm of the elbow
    crease = (w[:, JI["left_elbow"]] > 0.2) & (w[:, JI["left_shoulder"]] > 0.2)
    assert crease.sum() > 20 and np.linalg.norm(v[crease] - elbow, axis=1).max() < 0.08


def test_same_seed_same_file():
    a, b = build_synthetic_arrays(3), build_synthetic_arrays(3)
    for k in a:
        assert np.array_equal(a[k], b[k]), k


def test_missing_path(tmp_path):
    with pytest.raises(FileNotFoundError, match="smplx_model_dir"):
        validate_model_file(tmp_path / "nowhere")


def _fake(**replace):
    shapes = {k: tuple(10 if s is None else s for s in shp) for k, shp in REQUIRED_KEYS.items()}
    arrs = {k: np.zeros(s, dtype=np.uint8) for k, s in shapes.items()}
    arrs.update(replace)
    return arrs


def test_missing_key(tmp_path):
    arrs = _fake()
    del arrs["J_regressor"]
    np.savez(tmp_path / "SMPLX_NEUTRAL.npz", **arrs)
    with pytest.raises(ValueError, match="J_regressor"):
        validate_model_file(tmp_path)


def test_wrong_shape(tmp_path):
    np.savez(tmp_path / "m.npz", **_fake(v_template=np.zeros((6890, 3))))
    with pytest.raises(ValueError, match=r"v_template.*\(6890, 3\)"):
        validate_model_file(tmp_path / "m.npz")


def test_truncated_npz(tmp_path, model_dir):
    good = (model_dir / "smplx" / "SMPLX_NEUTRAL.npz").read_bytes()
    bad = tmp_path / "smplx" / "SMPLX_NEUTRAL.npz"
    bad.parent.mkdir()
    bad.write_bytes(good[: len(good) // 3])
    with pytest.raises(ValueError, match="corrupt or truncated"):
        validate_model_file(tmp_path)


def test_render_is_byte_stable(body, arrays, tmp_path):
    from fullbody_grasp.bodymodel.render import render_body_model

    a = render_body_model(body, tmp_path / "a.png", grasp_dir=arrays["hands_componentsr"][0]).read_bytes()
    b = render_body_model(body, tmp_path / "b.png", grasp_dir=arrays["hands_componentsr"][0]).read_bytes()
    assert a == b and len(a) > 10000


def test_resolve_model_dir(model_dir, tmp_path):
    from fullbody_grasp.bodymodel.model import resolve_model_dir
    from fullbody_grasp.config import load_config

    cfg = load_config("smoke", None)
    cfg.data.smplx_model_dir = None
    path, source = resolve_model_dir(cfg, synthetic_dir=model_dir)
    assert source == "synthetic" and path.name == "SMPLX_NEUTRAL.npz"
    cfg.data.smplx_model_dir = str(model_dir)
    assert resolve_model_dir(cfg)[1] == "smplx"
    cfg.data.smplx_model_dir = None
    with pytest.raises(FileNotFoundError, match="prepare_body_model"):
        resolve_model_dir(cfg, synthetic_dir=tmp_path)


def test_face_index_out_of_range(tmp_path):
    f = np.zeros((NUM_FACES, 3), dtype=np.int64)
    f[0, 0] = NUM_VERTICES
    np.savez(tmp_path / "m.npz", **_fake(f=f))
    with pytest.raises(ValueError, match="key 'f'"):
        validate_model_file(tmp_path / "m.npz")


def test_constructor_builds_absolute_hands_by_default(model_dir, arrays):
    """Issue 18: the one constructor adds no hand mean (poses are absolute everywhere); smplx's
    own default would put the file's mean on top of a zero (flat) hand pose."""
    import torch

    assert np.abs(arrays["hands_meanr"]).max() > 0.05          # the file has a hand mean to add
    default = create_body_model(model_dir)
    z = dict(right_hand_pose=torch.zeros(1, 45), left_hand_pose=torch.zeros(1, 45))
    flat = create_body_model(model_dir, flat_hand_mean=True)(**z).joints[0, 40:55]
    with_mean = create_body_model(model_dir, flat_hand_mean=False)(**z).joints[0, 40:55]
    got = default(**z).joints[0, 40:55]
    assert torch.allclose(got, flat, atol=1e-6)
    assert (with_mean - flat).norm(dim=1).max() > 0.005         # > 5 mm: the error it avoids
