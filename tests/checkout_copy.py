"""A fresh copy of this checkout for tests that run the pipeline in isolation (e2e, sharing):
the files git tracks plus the untracked ones it does not ignore, as they are in the working tree,
committed into a new git repository."""
import shutil
import subprocess
from pathlib import Path

from fullbody_grasp.config.loader import REPO_ROOT


def git_commit(cwd: Path, msg: str, init: bool = False) -> None:
    if init:
        subprocess.run(["git", "init", "-q"], cwd=cwd, check=True, capture_output=True)
    subprocess.run(["git", "add", "-A"], cwd=cwd, check=True, capture_output=True)
    subprocess.run(["git", "-c", "user.email=ci@x", "-c", "user.name=ci", "commit", "-qm", msg], cwd=cwd, check=True,
                   capture_output=True)


def copy_checkout(dst: Path, extra: dict | None = None) -> Path:
    """Copy the checkout into ``dst``, write ``extra`` ({relative path: text}) and commit it all."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=REPO_ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for f in files:
        if (REPO_ROOT / f).is_file():
            (dst / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO_ROOT / f, dst / f)
    for rel, text in (extra or {}).items():
        (dst / rel).write_text(text)
    git_commit(dst, "copy", init=True)
    return dst
