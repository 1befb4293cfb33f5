"""Find, validate and load an SMPL-X model file (the user's real one or the synthetic stand-in).

``validate_model_file`` checks what ``smplx.create(model_type='smplx', ext='npz')`` reads (NOTES.md
"SMPL-X model file"): every required key, its shape and that the file is a readable npz, and
raises an error that names the file, the key and the fix. ``create_body_model`` is the one place
the project builds an ``smplx.SMPLX`` (``use_pca=False``: hand poses are 45 axis-angle values per
hand; ``flat_hand_mean=True`` by default: every hand pose in this project is absolute (GRAB's
``fullpose``, ``GrabSequence``, ``data.Clip``, the simulator's joint mapping, the baseline format),
and smplx's own default (False) would add the file's hand mean, ~0.15 rad per finger joint, on top:
hand joints 15 mm off and penetration inflated (issue 18). Pass ``flat_hand_mean=False`` only for
poses stored relative to the mean).
"""
from __future__ import annotations

import zipfile
from pathlib import Path
from typing import Optional

import numpy as np

from .skeleton import NUM_FACES, NUM_JOINTS, NUM_LANDMARKS, NUM_VERTICES
from ..config.loader import REPO_ROOT

MODEL_FILE = Path("smplx") / "SMPLX_NEUTRAL.npz"
V, F, NJ = NUM_VERTICES, NUM_FACES, NUM_JOINTS
# key -> expected shape; None = any size on that axis
REQUIRED_KEYS: dict[str, tuple] = {
    "v_template": (V, 3), "f": (F, 3), "shapedirs": (V, 3, None), "posedirs": (V, 3, (NJ - 1) * 9),
    "J_regressor": (NJ, V), "weights": (V, NJ), "kintree_table": (2, NJ),
    "hands_componentsl": (45, 45), "hands_componentsr": (45, 45), "hands_meanl": (45,), "hands_meanr": (45,),
    "lmk_faces_idx": (NUM_LANDMARKS,), "lmk_bary_coords": (NUM_LANDMARKS, 3),
}
FIX = ("point data.smplx_model_dir at a folder holding smplx/SMPLX_NEUTRAL.npz from "
       "https://smpl-x.is.tue.mpg.de (SMPL-X v1.1, npz), or unset it to use the synthetic stand-in")


def model_file(model_dir: Path | str) -> Path:
    """``folder/smplx/SMPLX_NEUTRAL.npz`` (smplx's layout), ``folder/SMPLX_NEUTRAL.npz``, or the file."""
    p = Path(model_dir)
    if p.suffix == ".npz":
        return p
    for cand in (p / MODEL_FILE, p / MODEL_FILE.name):
        if cand.is_file():
            return cand
    return p / MODEL_FILE


_VALIDATED: set = set()   # (path, size, mtime_ns) of files that passed, in this process


def validate_model_file(path: Path | str) -> Path:
    """Check an SMPL-X npz; returns its path or raises FileNotFoundError/ValueError saying what to fix.
    A file that passed is not read again in this process while its size and mtime stay (the check
    reads all 45 MB: preprocessing builds one body model per subject from the same file)."""
    path = model_file(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: SMPL-X model file not found; {FIX}")
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    if key in _VALIDATED:
        return path
    try:
        with np.load(path, allow_pickle=True) as npz:
            keys = set(npz.files)
            missing = [k for k in REQUIRED_KEYS if k not in keys]
            if missing:
                raise ValueError(f"{path}: missing key(s) {missing} of an SMPL-X model file; {FIX}")
            for key, shape in REQUIRED_KEYS.items():
                arr = npz[key]
                ok = arr.ndim == len(shape) and all(s is None or s == a for s, a in zip(shape, arr.shape))
                if not ok:
                    want = tuple("*" if s is None else s for s in shape)
                    raise ValueError(f"{path}: key '{key}' has shape {arr.shape}, expected {want}; {FIX}")
                if arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
                    raise ValueError(f"{path}: key '{key}' holds NaN or inf values; {FIX}")
            f = npz["f"]
            if f.size and (int(f.min()) < 0 or int(f.max()) >= V):
                raise ValueError(f"{path}: key 'f' indexes vertex {int(f.max())}, outside 0..{V - 1}; {FIX}")
            if npz["shapedirs"].shape[2] < 10:
                raise ValueError(f"{path}: key 'shapedirs' has {npz['shapedirs'].shape[2]} directions, "
                                 f"smplx needs at least 10; {FIX}")
    except (zipfile.BadZipFile, EOFError, OSError) as e:
        raise ValueError(f"{path}: not a readable .npz (corrupt or truncated: {e}); "
                         f"download it again, or {FIX}") from e
    _VALIDATED.add(key)
    return path


def resolve_model_dir(cfg, synthetic_dir: Optional[Path] = None) -> tuple[Path, str]:
    """(model file, data source): the user's validated file when ``cfg.data.smplx_model_dir`` is
    set ('smplx'), else the synthetic file under ``synthetic_dir`` (default
    ``results/<profile>/body_model``, written by the prepare_body_model stage) ('synthetic')."""
    if cfg.data.smplx_model_dir:
        return validate_model_file(cfg.data.smplx_model_dir), "smplx"
    if synthetic_dir is None:
        synthetic_dir = REPO_ROOT / "results" / cfg.profile / "body_model"
    f = model_file(synthetic_dir)
    if not f.is_file():
        raise FileNotFoundError(f"{f}: synthetic SMPL-X model not written yet; run the prepare_body_model "
                                f"stage (snakemake results/{cfg.profile}/body_model), or set data.smplx_model_dir")
    return validate_model_file(f), "synthetic"


def create_body_model(model_dir: Path | str, batch_size: int = 1, device: str = "cpu", **kw):
    """An ``smplx.SMPLX`` from a model folder or file (validated first), on ``device``.

    Extra keyword arguments go to ``smplx.create`` (e.g. ``num_betas``, ``v_template``);
    ``use_pca`` defaults to False and ``flat_hand_mean`` to True (absolute hand poses, see above)."""
    import smplx

    path = validate_model_file(model_dir)
    kw.setdefault("use_pca", False)
    kw.setdefault("flat_hand_mean", True)
    kw.setdefault("num_betas", 10)
    model = smplx.create(str(path), model_type="smplx", ext="npz", gender="neutral",
                         batch_size=batch_size, **kw)
    return model.to(device)
