"""The generator's simulator grasp check (eval/grasp_check.py): a candidate whose object sits in
the closed hand is judged by the PD hold; the same candidate with its object moved 30 cm away
from the hand (nothing holds it) is rejected, and the dataset loop redraws and reports."""
import copy

import numpy as np
import pytest
import torch

from fullbody_grasp.config import load_config

torch.set_num_threads(1)
CFG = load_config("smoke")


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from fullbody_grasp.bodymodel.synthetic import write_synthetic_smplx
    return write_synthetic_smplx(tmp_path_factory.mktemp("bm"), seed=0)


@pytest.mark.slow
def test_object_away_from_the_hand_is_rejected(tmp_path, model_file):
    from fullbody_grasp.eval.grasp_check import GraspChecker
    from fullbody_grasp.data.synthetic import _generate_one

    row = _generate_one(model_file, CFG.data.synthetic, 0, CFG.sim.table_height, float(CFG.data.framerate),
                        tmp_path / "out", ("s1", "apple", "lift", 0))
    far = copy.deepcopy(row)
    far["motion"]["object_transl"] = np.asarray(far["motion"]["object_transl"]) + np.array([0.3, 0.0, 0.0])
    checker = GraspChecker(CFG, model_file, tmp_path / "work")
    items = checker.neutral_items(row)
    assert len(items) == 2 and all(np.isfinite(it[2]).all() for it in items)
    ok = checker.check([row, far])
    assert ok[1] is False
    assert checker.check_reasons([far])[0] in ("reference_frame_dropped_to_floor", "reference_frame_slipped_out_of_hand")
    assert isinstance(ok[0], bool)


def test_generator_never_checks_test_sequences_and_reports_rejections(tmp_path, monkeypatch):
    """The dataset loop (synthetic.generate_dataset) with stand-in generation and checker: test
    sequences are kept as generated, never checked; training candidates are checked, redrawn on
    failure, and the statistics count candidates, kept and the rejection reasons by kind."""
    from fullbody_grasp.data import synthetic

    sc = copy.deepcopy(CFG.data.synthetic)
    sc.workers = 1
    plan = synthetic.synthetic_plan(sc, 0)
    n_test = sum(synthetic.is_test_item(sc, it[0], it[1]) for it in plan)
    assert n_test == 12 and len(plan) == 16      # smoke: 8 s10 sequences (4 with a test object), 4 more goal_test, 4 training

    def fake_one(model_file, sc_, seed, th, fps, out_root, item, attempt=0):
        p = tmp_path / f"{item[0]}_{item[1]}_{item[3]}_{attempt}.npz"
        p.write_bytes(b"x")
        return {"path": p, "subject": item[0], "object": item[1], "attempt": attempt}

    checked = []

    class FakeChecker:
        protocol = "stand-in checker (test)"

        def check_reasons(self, rows):
            checked.extend(rows)
            # the first training object fails twice (slips, then drops), every other candidate holds
            return [("last_frame_slipped_out_of_hand" if r["attempt"] == 0 else "reference_frame_dropped_to_floor")
                    if r["object"] == first_train and r["subject"] == "s1" and r["attempt"] < 2 else None for r in rows]

    first_train = next(it[1] for it in plan if it[0] == "s1" and not synthetic.is_test_item(sc, it[0], it[1]))
    monkeypatch.setattr(synthetic, "_generate_one", fake_one)
    rep: dict = {}
    rows = synthetic.generate_dataset("m", sc, 0, 0.75, 120.0, tmp_path, checker=FakeChecker(), report=rep)
    assert all(not synthetic.is_test_item(sc, r["subject"], r["object"]) for r in checked)
    assert len(rows) == 16 and rep["kept"] == 16 and rep["kept_test"] == 12 and rep["kept_train"] == 4
    assert rep["candidates_checked"] == 4 + 2 and rep["candidates"] == 12 + 6
    assert rep["rejections"] == {"last_frame_slipped_out_of_hand": 1, "reference_frame_dropped_to_floor": 1}
    assert rep["test_selected_by_simulator"] is False and rep["acceptance_rate"] == pytest.approx(4 / 6)
    assert sum(1 for r in rows if r["grasp_check"]["checked"]) == 4


def test_the_check_holds_on_the_cpu_whatever_run_device_says(tmp_path, model_file, monkeypatch):
    """The gpu profile (run.device cuda) checks its training grasps on the CPU like the smoke profile: the
    dataset is the same bytes on a CPU machine and a GPU machine (docs/decisions.md "Data stages on the CPU")."""
    from fullbody_grasp.eval import grasp_check as G

    cfg = load_config("gpu")
    assert cfg.run.device == "cuda"
    seen = []

    def fake_hold(cfg_, hdir, odir, items, device, workers, close_offset_rad):
        seen.append(device)
        return [{"success": True, "first_floor_step": -1, "first_release_step": -1} for _ in items]

    monkeypatch.setattr(G, "kinematic_hold_parallel", fake_hold)
    checker = G.GraspChecker(cfg, model_file, tmp_path / "work")
    monkeypatch.setattr(checker, "humanoid", lambda: tmp_path / "h")
    monkeypatch.setattr(checker, "object", lambda name, v, f: tmp_path / name)
    monkeypatch.setattr(checker, "neutral_items", lambda r: [("apple", None, np.zeros(3), None)] * 2)
    row = {"object": "apple", "object_mesh": (None, None)}
    assert checker.check([row]) == [True] and seen == ["cpu"]
