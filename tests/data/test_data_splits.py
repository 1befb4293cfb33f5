"""Splits follow the paper's rule (GOAL object split + IMoS S10 subject split); manifest helpers."""
import json

import numpy as np
import pytest

from fullbody_grasp.config import load_config
from fullbody_grasp.data.dataset import load_manifest, sequence_paths
from fullbody_grasp.data.splits import assign, first_contact, split_counts, splits_of

D = load_config("smoke").data


@pytest.mark.parametrize("subject,obj,expected", [
    ("s1", "cube", ["train"]), ("s9", "stapler", ["train"]), ("s3", "mug", ["goal_test"]),
    ("s10", "cube", ["s10_test"]), ("s10", "apple", ["goal_test", "s10_test"]),
])
def test_splits_rule(subject, obj, expected):
    assert splits_of(subject, obj, D.goal_test_objects, D.imos_test_subject) == expected


def test_every_goal_object_is_test_for_every_subject():
    for s in [f"s{i}" for i in range(1, 11)]:
        for o in D.goal_test_objects:
            assert "goal_test" in splits_of(s, o, D.goal_test_objects, D.imos_test_subject)
            assert "train" not in splits_of(s, o, D.goal_test_objects, D.imos_test_subject)


def test_first_contact_and_right_handed_rule():
    cb = np.zeros((5, 10475), np.int32)
    assert first_contact(cb) == (-1, "none")
    cb[2, 100] = 20 + 1          # left wrist (joint 20) first
    cb[3, 200] = 40 + 1          # then right index
    assert first_contact(cb) == (2, "left")
    entries = assign([{"subject": "s1", "object": "cube", "right_handed": False},
                      {"subject": "s1", "object": "cube", "right_handed": True}], D.goal_test_objects, "s10")
    assert entries[0]["split"] == "excluded" and entries[0]["splits"] == []
    assert entries[1]["split"] == "train"
    assert split_counts(entries) == {"train": 1, "goal_test": 0, "s10_test": 0, "excluded": 1}


def test_manifest_paths(tmp_path):
    m = {"data_source": "synthetic", "grab_root": ".", "sequences": [
        {"path": "grab/s1/cube_lift_1.npz", "splits": ["train"], "split": "train"},
        {"path": "grab/s10/mug_lift_1.npz", "splits": ["goal_test", "s10_test"], "split": "test"}]}
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    man = load_manifest(tmp_path)
    assert sequence_paths(man, "train") == [tmp_path.resolve() / "grab/s1/cube_lift_1.npz"]
    assert len(sequence_paths(man, "s10_test")) == 1 and len(sequence_paths(man, "all")) == 2
    with pytest.raises(ValueError, match="unknown split"):
        sequence_paths(man, "val")


def test_manifest_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="prepare_dataset"):
        load_manifest(tmp_path)
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_manifest(tmp_path)
