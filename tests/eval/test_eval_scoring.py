"""Phase split, smoothing, the hand region and one whole sequence scored end to end."""
import dataclasses
import json

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from fullbody_grasp.config import load_config
from fullbody_grasp.eval import results
from fullbody_grasp.eval.hand import HandMesh, hand_mesh_from_weights
from fullbody_grasp.eval.phases import first_contact_frame, interpenetration_frames, phase_ranges
from fullbody_grasp.eval.score import EvalSequence, aggregate, per_object, score_sequence
from fullbody_grasp.eval.smoothing import smooth_rotations, smooth_smplx_params, smooth_translation

EV = load_config("smoke", None).eval


def test_phase_split_and_interpenetration_frames():
    assert first_contact_frame(np.array([0, 0, 1, 1, 0], bool)) == 2
    assert first_contact_frame(np.zeros(4, bool)) is None
    r = phase_ranges(30, 10)
    assert r == {"approaching": (0, 11), "manipulation": (10, 30)}
    assert phase_ranges(30, None)["manipulation"] is None
    assert interpenetration_frames("approaching", 0, 11, 5).tolist() == [6, 7, 8, 9, 10]
    assert interpenetration_frames("manipulation", 10, 30, 5).tolist() == [10, 15, 20, 24, 29]
    assert interpenetration_frames("manipulation", 10, 13, 5).tolist() == [10, 11, 12]
    with pytest.raises(ValueError, match="outside"):
        phase_ranges(5, 7)


def test_smoothing_keeps_constants_and_reduces_noise():
    rng = np.random.default_rng(0)
    const = np.tile([0.1, -0.2, 0.3], (40, 1))
    assert smooth_translation(const, 2.0) == pytest.approx(const)
    assert smooth_rotations(const, 2.0) == pytest.approx(const, abs=1e-9)
    # rotations near pi (axis-angle wraps there): smoothing in 6D stays near the true rotation
    base = Rotation.from_rotvec([0, 0, np.pi - 0.01])
    noisy = [(Rotation.from_rotvec(rng.normal(0, 0.05, 3)) * base).as_rotvec() for _ in range(60)]
    sm = smooth_rotations(np.array(noisy), 2.0)
    err_raw = (Rotation.from_rotvec(noisy) * base.inv()).magnitude().mean()
    err_sm = (Rotation.from_rotvec(sm) * base.inv()).magnitude().mean()
    assert err_sm < 0.5 * err_raw
    p = smooth_smplx_params({"transl": const, "body_pose": np.zeros((40, 63)), "betas": np.ones(10)}, 2.0)
    assert p["body_pose"].shape == (40, 63) and p["betas"].tolist() == [1.0] * 10


def _sphere_hand():
    """A closed 'hand': an icosphere (no hole) as a HandMesh over its own vertices."""
    m = trimesh.creation.icosphere(subdivisions=2, radius=0.02)
    return np.asarray(m.vertices), HandMesh(np.arange(len(m.vertices)), np.asarray(m.faces), ())


def test_hand_region_from_weights_is_open_and_capped():
    m = trimesh.creation.box(extents=[1, 1, 1]).subdivide()
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    w = np.zeros((len(v), 55))
    w[:, 0] = 1.0
    w[v[:, 2] > 0.2, 0], w[v[:, 2] > 0.2, 45] = 0.0, 1.0   # top cap belongs to a right-finger joint
    hm = hand_mesh_from_weights(w, f, EV.hand_joint_ids)
    assert len(hm.vertex_ids) == 9 and [len(l) for l in hm.loops] == [8]   # the open top face
    hv, hf = hm.closed(v[hm.vertex_ids])
    assert trimesh.Trimesh(hv, hf, process=False).is_watertight
    with pytest.raises(ValueError, match="LBS"):
        hand_mesh_from_weights(np.eye(55)[np.zeros(len(v), int)], f, [21])


@pytest.mark.parametrize("backend", ["numpy", pytest.param("warp", marks=pytest.mark.slow)])
def test_score_sequence_constructed(backend):
    """A body whose 'hand' (sphere r = 2 cm, its 162 vertices) moves onto a 4 cm cube object:
    frames 0-9 approach from 1 m, frames 10-29 the sphere centre sits 1 cm inside the cube's
    +x face. The body's foot floats 5 mm and slides 2 cm/frame during manipulation only."""
    T, fps = 30, 30.0
    sv, hand = _sphere_hand()
    ov, of = np.asarray(trimesh.creation.box(extents=[0.04] * 3).vertices), np.asarray(
        trimesh.creation.box(extents=[0.04] * 3).faces)
    centre = np.zeros((T, 3))
    centre[:10, 0] = np.linspace(1.0, 0.5, 10)
    centre[10:, 0] = 0.03          # sphere (r 2 cm) centre 1 cm outside the face x = 2 cm: 1 cm overlap
    centre[:, 2] = 1.0             # everything 1 m up; the object placed there by its pose
    foot = np.zeros((T, 3))
    foot[:, 2] = 0.005
    foot[11:, 0] = 0.02 * np.arange(1, T - 10)
    body = np.concatenate([sv[None] + centre[:, None], foot[:, None]], axis=1)
    rot = np.tile(Rotation.from_rotvec([0, 0, np.pi / 2]).as_matrix(), (T, 1, 1))  # cube: symmetric
    seq = EvalSequence(name="c", object_name="cube", fps=fps, body_vertices=body, hand=hand,
                       object_vertices=ov, object_faces=of, object_rot=rot,
                       object_transl=np.tile([0.0, 0.0, 1.0], (T, 1)),
                       success={"approaching": True, "manipulation": False},
                       wrist=centre, targets=np.array([[0.03, 0, 1.0], [5, 5, 5]]), target_frames=np.array([12, 14]))
    ev = dataclasses.replace(EV, geometry_backend=backend)
    s = score_sequence(seq, ev)
    assert s["boundary"] == 10
    ap, ma = s["approaching"], s["manipulation"]
    assert ap["gd"] == pytest.approx(0.005) and ma["gd"] == pytest.approx(0.005)
    assert ap["fs"] == 0.0
    assert ma["fs"] == pytest.approx(19 / 19)           # frames 10..29: every step from 10 on slides 2 cm
    # manipulation: every IV frame has the same cap overlap (sphere cap of height 1 cm, r = 2 cm:
    # pi h^2 (3r - h) / 3 = 2.09 cm^3; voxel estimate within 35 %)
    cap = np.pi * 0.01 ** 2 * (3 * 0.02 - 0.01) / 3
    assert ma["iv"] == pytest.approx(cap, rel=0.35)
    assert 0 < ma["id"] <= 0.01 + 1e-9                 # deepest sphere vertex inside: at most 1 cm deep
    assert ap["iv"] > 0                                # last five approaching frames include the grasp frame
    assert ma["ttr_counts"] == [1, 2] and ma["ttr"] == 0.5
    assert 0 < ma["cr"] < 1 and ap["cr"] < ma["cr"]
    agg = aggregate([s, s], "manipulation")
    assert agg["gd"] == pytest.approx(5.0) and agg["fs"] == pytest.approx(100.0)
    assert agg["success"] == 0.0 and agg["ttr"] == 0.5 and agg["n_sequences"] == 2
    assert aggregate([s], "approaching")["success"] == 1.0
    po = per_object([s, s], ["cube", "cube"])
    assert po == {"cube": {"success": 0.0, "ttr": 0.5, "n_sequences": 2}}
    doc = results.metrics_doc("ours", "goal_test", "smoke", "synthetic",
                              {"approaching": aggregate([s], "approaching"), "manipulation": agg},
                              variant="full", per_object=po)
    assert results.validate(json.loads(json.dumps(doc)), "x")["provided"]


def test_metrics_file_errors(tmp_path):
    p = tmp_path / "metrics.json"
    assert results.load(p) is None
    p.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        results.load(p)
    p.write_text(json.dumps({"schema": results.SCHEMA, "method": "ours", "split": "goal_test",
                             "profile": "smoke", "provided": True, "phases": {"approach": {}}}))
    with pytest.raises(ValueError, match="unknown phase"):
        results.load(p)
    nd = results.not_provided_doc("goal", "goal_test", "smoke", "no files")
    assert results.validate(nd, "x")["provided"] is False


@pytest.mark.slow
def test_warp_backend_agrees_with_numpy():
    """The BVH path (warp, float32) and the numpy reference agree on inside flags away from the
    surface and on distances to within float32 rounding."""
    from fullbody_grasp.eval import geometry_warp
    from fullbody_grasp.eval.geometry import boundary_loops, surface_distance, winding_number

    m = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    pts = np.random.default_rng(1).uniform(-0.07, 0.07, (3000, 3))
    w = winding_number(pts, v, f)
    ins = geometry_warp.inside(pts, v, f, 0.5)
    clear = np.abs(w - 0.5) > 0.05
    assert (ins[clear] == (w[clear] > 0.5)).all()
    d_np = surface_distance(pts[:300], v, f, backend="numpy")
    d_wp = surface_distance(pts[:300], v, f, backend="warp")
    assert d_wp == pytest.approx(d_np, abs=1e-6)
    # an open mesh (a cap removed): same inside answers where the winding number is clear of 0.5
    keep = v[f][:, :, 2].min(axis=1) < 0.04
    w2 = winding_number(pts, v, f[keep])
    ins2 = geometry_warp.inside(pts, v, f[keep], 0.5)
    clear2 = np.abs(w2 - 0.5) > 0.05
    assert (ins2[clear2] == (w2[clear2] > 0.5)).all() and len(boundary_loops(f[keep])) == 1


def test_rollout_that_never_touches_fails_and_cannot_be_bold():
    """A 'hand' that stays 1 m from the object: IV/ID 0 over what it did (one approaching phase),
    but success False even when the simulator flag says True, n_touched 0, and the tables do not
    bold its (unbeatable) IV/ID; a row that touched keeps its bold."""
    from fullbody_grasp.report.latex import Column, Row, _best, _row_cells, bold_eligible

    T = 12
    sv, hand = _sphere_hand()
    box = trimesh.creation.box(extents=[0.04] * 3)
    centre = np.tile([1.0, 0.0, 1.0], (T, 1))
    seq = EvalSequence(name="far", object_name="cube", fps=30.0, body_vertices=sv[None] + centre[:, None], hand=hand,
                       object_vertices=np.asarray(box.vertices), object_faces=np.asarray(box.faces),
                       object_rot=np.tile(np.eye(3), (T, 1, 1)), object_transl=np.tile([0.0, 0.0, 1.0], (T, 1)),
                       success={"approaching": True, "manipulation": True})
    s = score_sequence(seq, EV)
    assert s["touched"] is False and s["manipulation"] is None
    ap = s["approaching"]
    assert ap["iv"] == 0.0 and ap["id"] == 0.0 and ap["success"] is False
    agg = aggregate([s], "approaching")
    assert agg["success"] == 0.0 and agg["n_touched"] == 0 and agg["n_sequences"] == 1
    assert not bold_eligible(agg) and bold_eligible({"iv": 1.0})      # kinematic rows (no key) stay eligible
    col = Column("iv", "IV", 2, "lower")
    far, near = Row(["far"], {**agg, "iv": 0.0}), Row(["near"], {"iv": 2.0, "n_touched": 3})
    assert _best(col, [far, near]) == 2.0
    assert _row_cells(far, [col], {"iv": 2.0}, False) == ["0.00"]
    assert _row_cells(near, [col], {"iv": 2.0}, False) == [r"\textbf{2.00}"]
