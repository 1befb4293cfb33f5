"""Issue-25 contact-settings plumbing: the bench's rows reach the config, '@peak' rows are sized
from a measured peak, and the new sim keys reach the template world (without building a Scene)."""
import sys
from pathlib import Path

import pytest

from fullbody_grasp.config import load_config

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "stages"))


def test_issue25_rows_are_known_settings_and_apply():
    import bench_contacts as bc

    cfg = load_config("smoke")
    assert set(bc.ISSUE25) <= set(bc.SETTINGS) and bc.ISSUE25[0] == "baseline"
    peak = bc.peak_overrides({"contacts_per_world_max": 125, "efc_rows_per_world_max": 121})
    assert peak == {"nconmax": 160, "njmax": 152}        # 1.25 x, rounded up to 8
    for name in bc.ISSUE25:
        c = bc.with_sim(cfg, bc.SETTINGS[name], peak)
        for k, v in bc.SETTINGS[name].items():
            assert getattr(c.sim, k) == (peak[k] if v == "@peak" else v), (name, k)
    assert bc.with_sim(cfg, bc.SETTINGS["baseline"]).sim == cfg.sim
    with pytest.raises(ValueError, match="--peak"):
        bc.with_sim(cfg, bc.SETTINGS["ncon_peak"])
    with pytest.raises(KeyError, match="unknown sim key"):
        bc.with_sim(cfg, {"nconmaxx": 3})


def test_defaults_unchanged():
    s = load_config("smoke").sim
    assert (s.max_hull_vertices, s.contact_margin, s.njmax_rows_per_contact) == (64, 0.0, 4)
    assert (s.cone, s.impratio, s.tolerance, s.body_self_collision) == ("elliptic", 10.0, 1e-8, True)


def test_hull_vertex_limit_and_margin_reach_the_template(tmp_path):
    from fullbody_grasp.config import replace
    from fullbody_grasp.sim.builder import build_template
    from fullbody_grasp.sim.testing import hand_mjcf, primitive_object

    cfg = load_config("smoke")
    hum = hand_mjcf(tmp_path / "h" / "humanoid.xml", n_fingers=2, root_z=0.3).parent
    obj = tmp_path / "o" / "box"
    primitive_object(obj, cfg, "box", size=(0.04, 0.04, 0.1))
    c = replace(cfg, sim=replace(cfg.sim, max_hull_vertices=12, contact_margin=0.002))
    b, info = build_template(c, hum, obj, work_dir=tmp_path / "w")
    hulls = [s for s in range(b.shape_count) if b.shape_body[s] == info.object_body]
    assert hulls and all(b.shape_source[s].maxhullvert == 12 for s in hulls)
    assert all(b.shape_margin[s] == pytest.approx(0.002) for s in range(b.shape_count))
    with pytest.raises(ValueError, match="max_hull_vertices"):
        build_template(replace(cfg, sim=replace(cfg.sim, max_hull_vertices=3)), hum, obj, work_dir=tmp_path / "w1")
