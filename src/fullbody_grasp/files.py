"""Readers that name their file when it is missing or broken.

``np.load`` of an empty ``.npz`` raises a bare ``EOFError``, ``json.loads`` a ``JSONDecodeError`` with a
line number but no file; these wrap every such failure into one ``FileReadError`` (a ``ValueError``,
so a stage's ``run_stage`` prints it as one line) that names the file, what is wrong and what to do.
"""
from __future__ import annotations

import json
import pickle
import zipfile
from pathlib import Path
from typing import Any, Optional

# what goes wrong when a file is empty, truncated or not what its name says
_DECODE_ERRORS = (EOFError, OSError, ValueError, zipfile.BadZipFile, pickle.UnpicklingError, UnicodeDecodeError,
                  KeyError, RuntimeError)


class FileReadError(ValueError):
    """A file exists but cannot be read as what it should be; the message names it and the fix."""


def _fix(path: Path, fix: Optional[str]) -> str:
    return fix or (f"regenerate it (delete {path} and rerun the stage that writes it: `snakemake {path}`), "
                   "or restore it from where it came")


def _missing(path: Path, what: str, fix: Optional[str]) -> FileNotFoundError:
    return FileNotFoundError(f"{path}: {what} not found; {_fix(path, fix)}")


def _broken(path: Path, what: str, e: BaseException, fix: Optional[str]) -> FileReadError:
    size = path.stat().st_size if path.is_file() else -1
    why = "the file is empty" if size == 0 else f"{type(e).__name__}: {' '.join(str(e).split()) or 'no detail'}"
    return FileReadError(f"{path}: cannot be read as {what} ({why}); {_fix(path, fix)}")


def read_json(path: Path | str, what: str = "JSON", fix: Optional[str] = None) -> Any:
    path = Path(path)
    if not path.is_file():
        raise _missing(path, what, fix)
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise FileReadError(f"{path}:{e.lineno}:{e.colno}: not valid JSON ({e.msg}); {_fix(path, fix)}") from e
    except _DECODE_ERRORS as e:
        raise _broken(path, what, e, fix) from e


def read_yaml(path: Path | str, what: str = "YAML", fix: Optional[str] = None) -> Any:
    import yaml

    from .config.loader import yaml_error_message   # lazy: files sits below config (config reads files through it)

    path = Path(path)
    if not path.is_file():
        raise _missing(path, what, fix)
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise FileReadError(yaml_error_message(path, e)) from e
    except _DECODE_ERRORS as e:
        raise _broken(path, what, e, fix) from e


def read_npz(path: Path | str, what: str = "a NumPy .npz archive", fix: Optional[str] = None,
             allow_pickle: bool = False) -> dict:
    """All arrays of an .npz, loaded (the archive is closed again), as a dict name -> array."""
    import numpy as np

    path = Path(path)
    if not path.is_file():
        raise _missing(path, what, fix)
    try:
        with np.load(path, allow_pickle=allow_pickle) as z:
            if not hasattr(z, "files"):
                raise ValueError("a single .npy array, not an .npz archive")
            return {k: z[k] for k in z.files}
    except _DECODE_ERRORS as e:
        raise _broken(path, what, e, fix) from e


def load_torch(path: Path | str, what: str = "a PyTorch checkpoint", fix: Optional[str] = None,
               map_location: Any = "cpu") -> Any:
    import torch

    path = Path(path)
    if not path.is_file():
        raise _missing(path, what, fix)
    try:
        return torch.load(path, map_location=map_location, weights_only=False)
    except _DECODE_ERRORS as e:
        raise _broken(path, what, e, fix) from e
