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
    assert isinstance(ok[0], bool)
