"""scripts/eval_store_prior.py refuses what it cannot measure with a message that names the folder and
the fix (exit 2), before importing the simulator: a folder without meta.json, and a checkpoint of a
stage that is not a prior."""
import importlib.util
import json
from pathlib import Path

from fullbody_grasp.rl.compact import COMPACT_VERSION

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("eval_store_prior", ROOT / "scripts" / "eval_store_prior.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_a_folder_without_meta_is_refused_with_its_name(tmp_path, capsys):
    rc = _script().main(["--store", str(tmp_path / "nothing"), "--results", str(tmp_path), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 2 and "nothing/meta.json missing" in err and "models/gpu/<stage>" in err
    assert not (tmp_path / "o.json").exists()


def test_a_hoi_checkpoint_is_refused(tmp_path, capsys):
    store = tmp_path / "hoi_full_stage1"
    store.mkdir()
    (store / "meta.json").write_text(json.dumps({"version": COMPACT_VERSION, "stage": "hoi1", "iteration": 3,
                                                 "mode": "resume"}))
    rc = _script().main(["--store", str(store), "--results", str(tmp_path), "--out", str(tmp_path / "o")])
    assert rc == 2 and "'hoi1' checkpoint" in capsys.readouterr().err
