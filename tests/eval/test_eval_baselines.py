"""The baselines' file format: round trip, clear errors, 'not provided' when absent."""
import numpy as np
import pytest

from fullbody_grasp.eval.baselines import (BaselineClip, baseline_dir, list_baseline_clips, read_baseline_clip,
                                           write_baseline_clip)


def _clip(T=6):
    rng = np.random.default_rng(0)
    params = {"transl": rng.normal(size=(T, 3)), "global_orient": rng.normal(size=(T, 3)),
              "body_pose": rng.normal(size=(T, 63)), "right_hand_pose": rng.normal(size=(T, 45)),
              "left_hand_pose": rng.normal(size=(T, 45)), "betas": np.zeros(10)}
    return BaselineClip("s10_mug_lift", "mug", 30.0, params, "neutral", rng.normal(size=(T, 3)), rng.normal(size=(T, 3)))


def test_round_trip(tmp_path):
    folder = baseline_dir("data/baselines", "goal", "goal_test", tmp_path)
    assert folder == tmp_path / "data/baselines/goal/goal_test"
    assert list_baseline_clips(folder) is None                    # absent: not provided
    folder.mkdir(parents=True)
    assert list_baseline_clips(folder) is None                    # empty: not provided
    c = _clip()
    write_baseline_clip(folder / "s10_mug_lift.npz", c)
    files = list_baseline_clips(folder)
    assert [f.name for f in files] == ["s10_mug_lift.npz"]
    r = read_baseline_clip(files[0])
    assert r.clip_id == "s10_mug_lift" and r.object_name == "mug" and r.fps == 30.0 and r.n_frames == 6
    assert r.params["body_pose"] == pytest.approx(c.params["body_pose"])
    assert r.object_transl == pytest.approx(c.object_transl)


def test_errors_name_the_file_and_key(tmp_path):
    c = _clip()
    p = tmp_path / "a.npz"
    arrays = dict(c.params, object_transl=c.object_transl, object_global_orient=c.object_global_orient,
                  fps=np.array(30.0))
    np.savez(p, **arrays)
    with pytest.raises(ValueError, match=r"a\.npz: missing keys \['object_name'\]"):
        read_baseline_clip(p)
    arrays["object_name"] = np.array("mug")
    arrays["body_pose"] = np.zeros((6, 21))                       # PCA-like, wrong width
    np.savez(p, **arrays)
    with pytest.raises(ValueError, match=r"'body_pose' has shape \(6, 21\), expected \(T, 63\)"):
        read_baseline_clip(p)
    arrays["body_pose"] = np.full((6, 63), np.nan)
    np.savez(p, **arrays)
    with pytest.raises(ValueError, match="NaN"):
        read_baseline_clip(p)
    with pytest.raises(FileNotFoundError, match="docs/baselines.md"):
        read_baseline_clip(tmp_path / "missing.npz")
