"""The carried data pack (issue 22): a GPU call refuses data that the current tree would not build."""
import json
import shutil
import subprocess
import tarfile

import pytest

from fullbody_grasp.config.loader import REPO_ROOT, load_config, to_dict
from fullbody_grasp.pipeline import data_pack as D


def _fake_results(root, commit="0" * 40, drop=None):
    """The data stages' folders with provenance as the current smoke config resolves it (``drop``: a
    (folder, section, key) the provenance lacks, as in a folder built before that key existed)."""
    cfg = json.loads(json.dumps(to_dict(load_config("smoke", None))))
    for s in D._stages("smoke"):
        name = D._folder_name(s)
        f = root / name
        f.mkdir(parents=True)
        c = json.loads(json.dumps(cfg))
        if drop and drop[0] == name:
            del c[drop[1]][drop[2]]
        (f / "provenance.json").write_text(json.dumps({"profile": "smoke", "git_commit": commit, "config": c}))
        (f / "payload.bin").write_bytes(name.encode())
    return root


def test_pack_then_check_round_trip_and_a_config_change_is_named(tmp_path, monkeypatch):
    monkeypatch.setattr(D, "_code_changed_since", lambda commit, paths, root: [])
    res = _fake_results(tmp_path / "res")
    man = D.pack(res, "smoke", tmp_path / "data.tar.xz")
    assert set(man["stages"]) == {"build_humanoid", "prepare_body_model", "prepare_dataset", "prepare_objects",
                                  "preprocess"}
    unp = tmp_path / "gpu"
    with tarfile.open(tmp_path / "data.tar.xz") as t:
        t.extractall(unp, filter="data")
    assert sorted(p.name for p in unp.iterdir()) == sorted([*D.CARRIED, D.MANIFEST, D.NOTE])
    assert (unp / "humanoid" / "payload.bin").read_bytes() == b"humanoid"
    assert D.check(unp)["stages"] == man["stages"]
    with pytest.raises(SystemExit) as e:
        D.check(unp, overrides=["humanoid.finger_effort_limit=0.2"])
    msg = str(e.value)
    assert "build_humanoid: config humanoid.finger_effort_limit: 0.1 -> 0.2" in msg
    assert "prepare_objects" not in msg            # it does not read the humanoid section
    assert "data_pack pack" in msg


def test_a_code_change_names_the_stages_that_depend_on_it(tmp_path):
    root = tmp_path / "tree"
    for s in D._stages("smoke"):
        for d in D._code_deps(s):
            src, dst = REPO_ROOT / d, root / d
            if not dst.exists():
                dst.parent.mkdir(parents=True, exist_ok=True)
                (shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__")) if src.is_dir()
                 else shutil.copy(src, dst))
    before = D.fingerprint("smoke", root)
    assert D.compare(before, D.fingerprint("smoke", REPO_ROOT)) == []
    with open(root / "src/fullbody_grasp/humanoid/mjcf.py", "a") as f:
        f.write("\n# a change\n")
    assert D.compare(before, D.fingerprint("smoke", root)) == [
        "build_humanoid: code src/fullbody_grasp/humanoid changed since the pack",
        "prepare_dataset: code src/fullbody_grasp/humanoid changed since the pack"]


def test_pack_refuses_a_folder_built_before_a_config_key_existed(tmp_path, monkeypatch):
    monkeypatch.setattr(D, "_code_changed_since", lambda commit, paths, root: [])
    res = _fake_results(tmp_path / "res", drop=("humanoid", "humanoid", "finger_effort_limit"))
    with pytest.raises(SystemExit) as e:
        D.pack(res, "smoke", tmp_path / "data.tar.xz")
    assert "humanoid: config humanoid.finger_effort_limit: '(absent)' -> 0.1" in str(e.value)
    assert not (tmp_path / "data.tar.xz").exists()


def test_carried_data_without_a_manifest_is_refused(tmp_path):
    (tmp_path / D.NOTE).write_text("old pack\n")
    with pytest.raises(SystemExit, match=D.MANIFEST):
        D.check(tmp_path)


def test_code_changed_since_reads_git(tmp_path):
    g = lambda *a: subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *a], cwd=tmp_path,
                                  check=True, capture_output=True, text=True).stdout.strip()
    g("init", "-q")
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "x.py").write_text("1\n")
    (tmp_path / "b.py").write_text("1\n")
    g("add", ".")
    g("commit", "-qm", "one")
    head = g("rev-parse", "HEAD")
    assert D._code_changed_since(head, ["a", "b.py"], tmp_path) == []
    (tmp_path / "a" / "x.py").write_text("2\n")
    assert D._code_changed_since(head, ["a", "b.py"], tmp_path) == ["a/x.py"]
    assert D._code_changed_since(head, ["b.py"], tmp_path) == []
    assert D._code_changed_since(head + "-dirty", ["b.py"], tmp_path) != []


def test_worker_counts_are_not_part_of_the_fingerprint_but_their_neighbours_are(tmp_path, monkeypatch):
    """A folder built with 2 worker processes (the 2-core machine) packs and checks as the gpu profile's
    14-worker build would; a key beside them that does change the files is still named."""
    monkeypatch.setattr(D, "_code_changed_since", lambda commit, paths, root: [])
    res = _fake_results(tmp_path / "res")
    for name in ("dataset", "preprocessed"):
        prov = json.loads((res / name / "provenance.json").read_text())
        prov["config"]["data"]["synthetic"]["workers"] = 7
        prov["config"]["preprocess"]["workers"] = 7
        (res / name / "provenance.json").write_text(json.dumps(prov))
    assert D.stale(res, "smoke") == []
    D.pack(res, "smoke", tmp_path / "data.tar.xz")
    unp = tmp_path / "gpu"
    with tarfile.open(tmp_path / "data.tar.xz") as t:
        t.extractall(unp, filter="data")
    D.check(unp, overrides=["data.synthetic.workers=5", "preprocess.workers=3"])
    with pytest.raises(SystemExit, match="data.synthetic.grasp_check_attempts: 5 -> 4"):
        D.check(unp, overrides=["data.synthetic.grasp_check_attempts=4"])


def test_leave_out_drops_the_named_files_and_says_so(tmp_path, monkeypatch):
    """The raw sequences (dataset/grab) are not read on the GPU: a pack may leave them out, and its note and
    manifest name what is missing; everything else (provenance included) still travels and checks."""
    monkeypatch.setattr(D, "_code_changed_since", lambda commit, paths, root: [])
    res = _fake_results(tmp_path / "res")
    raw = res / "dataset" / "grab" / "s1"
    raw.mkdir(parents=True)
    (raw / "apple_lift_1.npz").write_bytes(b"raw")
    (res / "preprocessed" / "s10_test.npz").write_bytes(b"clips")
    man = D.pack(res, "smoke", tmp_path / "data.tar.xz", leave_out=("dataset/grab", "preprocessed/s10_*.npz"))
    with tarfile.open(tmp_path / "data.tar.xz") as t:
        names = t.getnames()
        t.extractall(tmp_path / "gpu", filter="data")
    assert not any(n.startswith("dataset/grab") or n.endswith("s10_test.npz") for n in names)
    assert "dataset/provenance.json" in names and "preprocessed/payload.bin" in names
    assert man["left_out"] == ["dataset/grab", "preprocessed/s10_*.npz"]
    assert "Left out of the pack (not read by the GPU stages): dataset/grab" in (tmp_path / "gpu" / D.NOTE).read_text()
    D.check(tmp_path / "gpu")
