"""Object preparation: decimation, mass from volume x density, CoACD hulls (cached), the stage."""
import json

import numpy as np
import pytest
import trimesh

from conftest import load_stage
from fullbody_grasp.config import load_config
from fullbody_grasp.objects import convex_decompose, decimate, mass_properties, prepare_object, table_box


@pytest.fixture(scope="module")
def cfg():
    return load_config("smoke")


def test_mass_of_box_is_volume_times_density():
    box = trimesh.creation.box(extents=(0.1, 0.2, 0.05))
    mp = mass_properties(box, 500.0)
    assert mp["volume_m3"] == pytest.approx(0.1 * 0.2 * 0.05)
    assert mp["mass"] == pytest.approx(0.5)                          # 1e-3 m^3 x 500 kg/m^3
    # I_xx of a box about its centre: m (b^2 + c^2) / 12
    assert mp["inertia"][0][0] == pytest.approx(0.5 * (0.2 ** 2 + 0.05 ** 2) / 12)
    assert np.allclose(mp["com"], 0.0, atol=1e-12)


def test_open_mesh_weighs_its_hull():
    cyl = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    open_mesh = trimesh.Trimesh(cyl.vertices, cyl.faces[:-4], process=False)
    assert not open_mesh.is_watertight
    mp = mass_properties(open_mesh, 1000.0)
    assert mp["mass_from"] == "convex_hull"
    assert mp["volume_m3"] == pytest.approx(cyl.volume, rel=1e-6)


def test_decimate_reduces_faces_and_keeps_watertight():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)     # 5120 faces
    dec, rep = decimate(sphere, 500)
    assert rep["faces_in"] == 5120
    assert 400 <= rep["faces_out"] <= 520
    assert rep["watertight_out"] and dec.is_watertight
    assert dec.volume == pytest.approx(sphere.volume, rel=0.03)


def test_coacd_hulls_of_a_nonconvex_object_are_cached(cfg, tmp_path):
    from fullbody_grasp.data.objects import object_mesh

    mug = object_mesh("mug", pitch=0.004, max_faces=1500)      # handle + open top: not convex
    hulls = convex_decompose(mug, cfg.objects, cache_dir=tmp_path)
    assert 2 <= len(hulls) <= cfg.objects.coacd_max_convex_hull
    assert all(h.is_convex and len(h.vertices) <= cfg.objects.max_hull_vertices for h in hulls)
    assert sum(h.volume for h in hulls) < mug.convex_hull.volume
    cached = convex_decompose(mug, cfg.objects, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    assert all(np.allclose(h.vertices, c.vertices) for h, c in zip(hulls, cached))


def test_prepare_object_files(cfg, tmp_path):
    src = tmp_path / "cylinder.ply"
    trimesh.creation.cylinder(radius=0.03, height=0.2, sections=64).export(src)
    info = prepare_object(src, tmp_path / "out", cfg)
    on_disk = json.loads((tmp_path / "out" / "info.json").read_text())
    assert on_disk["mass"] == pytest.approx(np.pi * 0.03 ** 2 * 0.2 * cfg.sim.object_density, rel=0.02)
    assert on_disk["extents"] == pytest.approx([0.06, 0.06, 0.2], abs=1e-3)
    for h in info["collision_hulls"]:
        assert trimesh.load(tmp_path / "out" / h).is_convex
    assert (tmp_path / "out" / "visual.ply").exists()


def test_table_box(tmp_path):
    t = trimesh.creation.box(extents=(1.2, 0.8, 0.04))
    t.apply_translation((0.0, 0.0, -0.02))      # top face at z = 0 (as the synthetic table)
    t.export(tmp_path / "table.ply")
    tb = table_box(tmp_path / "table.ply")
    assert tb["extents"] == pytest.approx([1.2, 0.8, 0.04])
    assert tb["top_center_local"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


def test_stage_writes_objects_and_fails_clearly_without_dataset(cfg, tmp_path, monkeypatch):
    mod = load_stage("prepare_objects")
    monkeypatch.setattr(mod, "results_dir", lambda c: tmp_path)
    with pytest.raises(FileNotFoundError, match="prepare_dataset"):
        mod.main(["--profile", "smoke"])
    mdir = tmp_path / "dataset" / mod.MESH_DIR
    mdir.mkdir(parents=True)
    trimesh.creation.box(extents=(0.05, 0.05, 0.1)).export(mdir / "cube.ply")
    trimesh.creation.box(extents=(1.0, 0.6, 0.04)).export(mdir / "table.ply")
    (tmp_path / "dataset" / "manifest.json").write_text(json.dumps({"data_source": "synthetic"}))
    mod.main(["--profile", "smoke"])
    out = tmp_path / "objects"
    man = json.loads((out / "manifest.json").read_text())
    assert man["data_source"] == "synthetic" and list(man["objects"]) == ["cube"]
    assert man["objects"]["cube"]["mass"] == pytest.approx(0.05 * 0.05 * 0.1 * cfg.sim.object_density)
    assert json.loads((out / "table.json").read_text())["extents"] == pytest.approx([1.0, 0.6, 0.04])
    assert json.loads((out / "provenance.json").read_text())["data_source"] == "synthetic"
