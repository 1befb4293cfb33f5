"""Procedural objects: watertight, positive volume, one-hand sizes; the SDF mesher on a sphere."""
import numpy as np
import pytest
import trimesh

from fullbody_grasp.config import load_config
from fullbody_grasp.data import sdf_mesh as S
from fullbody_grasp.data.objects import available_objects, object_mesh, object_sdf, surface_points, table_mesh

CFG = load_config("smoke")
SC = CFG.data.synthetic


def test_config_objects_exist():
    for name in list(SC.train_objects) + list(SC.test_objects):
        assert name in available_objects()
    assert set(CFG.data.goal_test_objects) <= set(SC.test_objects)
    assert len(SC.train_objects) >= 5


@pytest.mark.parametrize("name", list(SC.test_objects) + list(SC.train_objects))
def test_object_watertight_and_sized(name):
    m = object_mesh(name, SC.object_pitch_m, SC.object_max_faces)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume > 0 and m.body_count == 1
    assert len(m.faces) <= 1.5 * SC.object_max_faces
    assert 0.02 <= m.extents.max() <= 0.20          # graspable with one hand: a few cm to ~15 cm
    np.testing.assert_allclose(m.bounds.mean(0), 0, atol=1e-6)   # origin at the bounding-box centre
    sdf = object_sdf(name, SC.object_pitch_m, SC.object_max_faces)
    assert np.abs(sdf(m.vertices)).max() < SC.object_pitch_m   # the mesh lies on the SDF's zero set


def test_sphere_volume_hand_computed():
    v, f = S.mesh_sdf(S.sphere([0, 0, 0], 0.04), [-0.05] * 3, [0.05] * 3, 0.002)
    m = trimesh.Trimesh(v, f, process=False)
    assert m.is_watertight
    assert m.volume == pytest.approx(4 / 3 * np.pi * 0.04 ** 3, rel=0.01)


def test_mesher_rejects_clipped_shape():
    with pytest.raises(ValueError, match="grid boundary"):
        S.mesh_sdf(S.sphere([0, 0, 0], 0.1), [-0.01] * 3, [0.01] * 3, 0.002)


def test_unknown_object():
    with pytest.raises(ValueError, match="unknown synthetic object 'teapot'"):
        object_mesh("teapot")


def test_table_top_at_zero():
    t = table_mesh(SC.table_size)
    assert t.is_watertight
    assert t.bounds[1, 2] == pytest.approx(0.0) and t.bounds[0, 2] == pytest.approx(-SC.table_size[2])


def test_surface_points_cover_faces():
    m = object_mesh("cube")
    p = surface_points(m.vertices, m.faces)
    assert len(p) > 3 * len(m.vertices)
    # every face centroid is a sample: the nearest-sample distance to any centroid is 0
    from scipy.spatial import cKDTree
    d, _ = cKDTree(p).query(m.triangles_center)
    assert d.max() < 1e-6
