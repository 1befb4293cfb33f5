"""The file format for the kinematic baselines' outputs (GOAL, IMoS), and its reader.

GOAL and IMoS are external models: we score the sequences they generated with our own metric
code, and never print a number we did not compute. Their outputs go in (docs/baselines.md)::

    <cfg.eval.baselines_dir>/<name>/<split>/<clip_id>.npz     name: goal | imos

one file per test clip, plain arrays (``np.savez``; no pickles), T frames:

    transl (T,3)  global_orient (T,3)  body_pose (T,63)  right_hand_pose (T,45)   SMPL-X, axis-angle,
    left_hand_pose (T,45)                                                           full (not PCA) hands, absolute (no hand mean added: flat_hand_mean=True)
    object_transl (T,3)  object_global_orient (T,3)    object pose: world = v @ R^T + t
    object_name ()  str        the object's name in our dataset (its mesh comes from there)
    fps ()  float              frame rate of the sequence
    optional: betas (10,) (default zeros: the neutral body), gender () str (default 'neutral'),
              jaw_pose, leye_pose, reye_pose (T,3), expression (T,10)

World frame z-up, floor at z = 0 (GRAB's). ``list_baseline_clips`` returns None when the folder is
absent or empty: the baseline's rows then read "not provided".
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from ..files import read_npz

REQUIRED = {"transl": 3, "global_orient": 3, "body_pose": 63, "right_hand_pose": 45, "left_hand_pose": 45,
            "object_transl": 3, "object_global_orient": 3}
OPTIONAL_PER_FRAME = {"jaw_pose": 3, "leye_pose": 3, "reye_pose": 3, "expression": 10}
FIX = "see docs/baselines.md for the format"


@dataclass
class BaselineClip:
    clip_id: str
    object_name: str
    fps: float
    params: dict            # SMPL-X parameters: name -> (T, k) float64 (betas: (10,))
    gender: str
    object_transl: np.ndarray        # (T,3)
    object_global_orient: np.ndarray  # (T,3) axis-angle

    @property
    def n_frames(self) -> int:
        return self.params["transl"].shape[0]


def baseline_dir(baselines_dir: str | Path, name: str, split: str, repo_root: Optional[Path] = None) -> Path:
    root = Path(baselines_dir)
    if not root.is_absolute() and repo_root is not None:
        root = repo_root / root
    return root / name / split


def list_baseline_clips(folder: Path) -> Optional[list[Path]]:
    """The clip files of one baseline and split, sorted; None when there are none (not provided)."""
    folder = Path(folder)
    if not folder.is_dir():
        return None
    files = sorted(folder.glob("*.npz"))
    return files or None


def read_baseline_clip(path: Path) -> BaselineClip:
    """Read and check one clip; ValueError naming the file, the key and what was expected."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: baseline clip not found; {FIX}")
    z = read_npz(path, "a baseline clip (a plain .npz: no object arrays or pickles)",
                 f"rewrite it with np.savez (plain arrays); {FIX}")
    keys = set(z)
    missing = sorted((set(REQUIRED) | {"object_name", "fps"}) - keys)
    if missing:
        raise ValueError(f"{path}: missing keys {missing}; {FIX}")
    T = z["transl"].shape[0] if z["transl"].ndim == 2 else -1
    params = {}
    for k, width in {**REQUIRED, **{k: w for k, w in OPTIONAL_PER_FRAME.items() if k in keys}}.items():
        a = np.asarray(z[k], dtype=np.float64)
        if a.shape != (T, width) or T < 1:
            raise ValueError(f"{path}: '{k}' has shape {a.shape}, expected (T, {width}) with T = "
                             f"{T if T > 0 else 'the frame count'} (the frames of 'transl'); {FIX}")
        if not np.isfinite(a).all():
            raise ValueError(f"{path}: '{k}' has NaN or inf values")
        params[k] = a
    betas = np.asarray(z["betas"], dtype=np.float64) if "betas" in keys else np.zeros(10)
    if betas.ndim != 1:
        raise ValueError(f"{path}: 'betas' has shape {betas.shape}, expected (n_betas,)")
    params["betas"] = betas
    fps = float(z["fps"])
    if not fps > 0:
        raise ValueError(f"{path}: 'fps' = {fps}, expected a positive frame rate")
    obj_t, obj_r = params.pop("object_transl"), params.pop("object_global_orient")
    gender = str(z["gender"]) if "gender" in keys else "neutral"
    return BaselineClip(clip_id=path.stem, object_name=str(z["object_name"]), fps=fps, params=params,
                        gender=gender, object_transl=obj_t, object_global_orient=obj_r)


def write_baseline_clip(path: Path, clip: BaselineClip) -> None:
    """Write a clip in the documented format (for converters and tests)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: v for k, v in clip.params.items()}
    np.savez(path, **arrays, object_transl=clip.object_transl, object_global_orient=clip.object_global_orient,
             object_name=np.array(clip.object_name), fps=np.array(float(clip.fps)), gender=np.array(clip.gender))
