"""prepare_dataset's two paths: indexing a (tiny, fake) GRAB tree and the source selection; each bad input."""
from pathlib import Path

import numpy as np
import pytest

from conftest import load_stage
from fullbody_grasp.config import load_config
from fullbody_grasp.data.dataset import copy_object_meshes, index_grab
from fullbody_grasp.data.grab import write_sequence
from fullbody_grasp.data.splits import assign
from test_data_grab import fake_sequence


def _stage():
    return load_stage("prepare_dataset")


def _tree(root: Path):
    a = fake_sequence(seed=0)
    b = fake_sequence(seed=1)
    b.subject, b.object_name, b.name = "s10", "mug", "mug_pass_1"
    return write_sequence(a, root), write_sequence(b, root)


def test_index_grab_tree(tmp_path):
    pa, pb = _tree(tmp_path)
    entries = index_grab(tmp_path)
    assert [e["path"] for e in entries] == ["grab/s2/cube_lift_1.npz", "grab/s10/mug_pass_1.npz"]
    assert entries[0]["first_contact_frame"] == 3 and entries[0]["right_handed"]
    assign(entries, ["mug"], "s10")
    assert entries[0]["splits"] == ["train"] and entries[1]["splits"] == ["goal_test", "s10_test"]
    dest = tmp_path / "out"
    copied = copy_object_meshes(tmp_path, dest)
    assert {p.name for p in copied} == {"cube.ply", "mug.ply", "table.ply"}


def test_index_grab_no_contact(tmp_path):
    s = fake_sequence()
    s.contact_object[:] = 0
    p = write_sequence(s, tmp_path)
    with pytest.raises(ValueError, match=f"{p}.*no hand-object contact"):
        index_grab(tmp_path)


def test_index_grab_empty_or_missing(tmp_path):
    with pytest.raises(FileNotFoundError, match="grab_root"):
        index_grab(tmp_path)
    (tmp_path / "grab").mkdir()
    with pytest.raises(FileNotFoundError, match="no sequences"):
        index_grab(tmp_path)
    with pytest.raises(FileNotFoundError, match="tools"):
        copy_object_meshes(tmp_path, tmp_path / "out")


def test_source_selection():
    st = _stage()
    assert st.data_source(load_config("smoke")) == "synthetic"
    assert st.data_source(load_config("smoke", None, ["data.grab_root=/data/GRAB"])) == "grab"
    assert st.data_source(load_config("smoke", None, ["data.source=synthetic", "data.grab_root=/x"])) == "synthetic"
    with pytest.raises(ValueError, match="data.grab_root is not set"):
        st.data_source(load_config("smoke", None, ["data.source=grab"]))
    with pytest.raises(ValueError, match="data.source"):
        st.data_source(load_config("smoke", None, ["data.source=imagenet"]))
