"""Which DVC remote ``fbg push`` / ``fbg pull`` would use, read from DVC's config files directly (no
``dvc`` process and no stage registry), so that a missing remote is told in milliseconds, before any
hashing."""
from __future__ import annotations

import os
import re
from pathlib import Path

from ..config.loader import REPO_ROOT


# DVC config files, in DVC's own order of precedence (later wins): system, global, repo, local
def _dvc_config_files(root: Path) -> list[Path]:
    xdg = Path(os.environ.get("XDG_CONFIG_HOME", Path.home() / ".config"))
    return [Path("/etc/xdg/dvc/config"), xdg / "dvc" / "config", root / ".dvc" / "config",
            root / ".dvc" / "config.local"]


def dvc_remotes(root: Path) -> tuple[list[str], str | None]:
    """(remote names, default remote) from DVC's config files, read directly (no `dvc` process, so a
    missing remote is told in milliseconds). Reads the INI-like format `dvc remote add` writes."""
    names: list[str] = []
    default = None
    for f in _dvc_config_files(root):
        try:
            text = f.read_text()
        except OSError:
            continue
        section = ""
        for line in text.splitlines():
            line = line.strip()
            m = re.match(r"^\[\s*'?\s*(.*?)\s*'?\s*\]$", line)
            if m:
                section = m.group(1)
                r = re.match(r'^remote\s+"(.+)"$', section)
                if r and r.group(1) not in names:
                    names.append(r.group(1))
                continue
            kv = re.match(r"^(\w+)\s*=\s*(.*)$", line)
            if kv and section == "core" and kv.group(1) == "remote":
                default = kv.group(2).strip().strip("'\"") or None
    return names, default


class NoRemote(RuntimeError):
    """No DVC remote is configured (or the named one is unknown); the message says how to add one."""


def check_remote(remote: str | None, root: Path) -> str:
    """The remote push/pull will use; raises NoRemote at once when there is none."""
    names, default = dvc_remotes(root)
    fix = "add one: `dvc remote add -d NAME URL` (e.g. a folder: `dvc remote add -d local /data/fbg-remote`; README: Sharing results)"
    if remote:
        if remote not in names:
            raise NoRemote(f"no DVC remote named '{remote}' in {root / '.dvc' / 'config'} (known: "
                           f"{', '.join(names) or 'none'}); {fix}")
        return remote
    if not default:
        known = f"remotes {', '.join(names)} exist but none is the default: pass --remote NAME or `dvc remote default NAME`" \
            if names else fix
        raise NoRemote(f"no default DVC remote set for {root}; {known}")
    if default not in names:
        raise NoRemote(f"the default DVC remote '{default}' is not defined in {root / '.dvc' / 'config'}; {fix}")
    return default


def workflow_root(start: Path | None = None) -> Path:
    """The checkout to act on: the current directory (or a parent) holding a Snakefile and dvc.yaml,
    else the one this package was imported from. (An installed package may come from another
    checkout than the one the user stands in, e.g. a copy of the repository using the same venv.)"""
    here = Path(start or Path.cwd()).resolve()
    for d in [here, *here.parents]:
        if (d / "Snakefile").is_file() and (d / "dvc.yaml").is_file():
            return d
    return REPO_ROOT
