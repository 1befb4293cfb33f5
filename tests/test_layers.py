"""The layer contract of pyproject.toml ([tool.importlinter], docs/DESIGN.md: data flows one way) holds for the
package, and fails on a planted back arrow (a copy of the package in which ``data`` imports ``eval``)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fullbody_grasp.config.loader import REPO_ROOT

LINT = Path(sys.executable).with_name("lint-imports")


def _lint(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the package under ``root/src`` with ``root/pyproject.toml``'s contract."""
    if not LINT.is_file():
        pytest.fail(f"{LINT} missing: install import-linter from environment.lock (make install)")
    env = {**os.environ, "PYTHONPATH": str(root / "src")}
    return subprocess.run([str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"], cwd=root, env=env,
                          capture_output=True, text=True)


def _copy(dst: Path) -> Path:
    shutil.copytree(REPO_ROOT / "src" / "fullbody_grasp", dst / "src" / "fullbody_grasp",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy2(REPO_ROOT / "pyproject.toml", dst / "pyproject.toml")
    return dst


def test_layer_contract_is_kept():
    r = _lint(REPO_ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "1 kept, 0 broken" in r.stdout


@pytest.mark.parametrize("low,high", [("data/splits.py", "eval"), ("tasks/hoi_terms.py", "rl.style"),
                                       ("report/latex.py", "pipeline.registry")])
def test_a_planted_back_arrow_breaks_the_contract(tmp_path, low, high):
    root = _copy(tmp_path)
    assert _lint(root).returncode == 0        # the copy itself is clean
    f = root / "src" / "fullbody_grasp" / low
    f.write_text(f.read_text() + f"\nfrom fullbody_grasp import {high.split('.')[0]}  # planted back arrow\n"
                 if "." not in high else
                 f.read_text() + f"\nfrom fullbody_grasp.{high.rsplit('.', 1)[0]} import {high.rsplit('.', 1)[1]}  # planted\n")
    r = _lint(root)
    assert r.returncode != 0
    assert "BROKEN" in r.stdout and f"fullbody_grasp.{low[:-3].replace('/', '.')}" in r.stdout, r.stdout



def test_function_level_imports_in_the_package_name_their_reason():
    """Imports of the package's own modules inside functions hide the graph from a reader: each left one says why
    (a ``# lazy: <reason>`` comment on its line or above its block of imports), e.g. it pulls warp or rsl_rl."""
    import ast

    bad = []
    for p in sorted((REPO_ROOT / "src" / "fullbody_grasp").rglob("*.py")):
        lines = p.read_text().splitlines()
        tree = ast.parse("\n".join(lines))
        for fn in [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]:
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("fullbody_grasp")):
                    i = node.lineno - 1
                    while i > 0 and lines[i - 1].strip().startswith(("from ", "import ")):
                        i -= 1                        # the first line of this block of imports
                    block = lines[max(i - 1, 0): node.end_lineno]
                    if not any("# lazy:" in ln for ln in block):
                        bad.append(f"{p.relative_to(REPO_ROOT)}:{node.lineno}")
    assert not bad, f"{len(bad)} function-level internal imports without a '# lazy: <reason>' comment: {bad[:10]}"
