"""``fbg metrics``: the metrics files DVC tracks, grouped per stage and readable at 120 columns.

``dvc metrics show`` prints every metric of every file as one row per file with a column per key
(about 150 columns for the smoke job). This prints one block per stage (its metrics file, then its
numbers as ``key value`` pairs, several per line), the same files and values DVC reads.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Optional

from ..files import read_json

WIDTH = 120


def flatten(doc, prefix: str = "") -> dict:
    """{dotted.key: number | bool | None} of a metrics document (strings and lists left out, as DVC does)."""
    out = {}
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(doc, (int, float)) or doc is None:
        out[prefix[:-1]] = doc
    return out


def _fmt(v) -> str:
    if v is None:
        return "--"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def block(title: str, values: dict, width: int = WIDTH) -> list[str]:
    """Lines: the title, then ``key value`` cells in aligned columns that fit ``width``."""
    cells = [f"{k} {_fmt(v)}" for k, v in values.items()]
    if not cells:
        return [title, "  (no numbers)"]
    w = min(max(len(c) for c in cells) + 2, width - 2)
    per = max(1, (width - 2) // w)
    lines = [title]
    for i in range(0, len(cells), per):
        lines.append("  " + "".join(c.ljust(w) for c in cells[i:i + per]).rstrip())
    return lines


def metrics_report(stages: Iterable, root: Path, only: Optional[str] = None, width: int = WIDTH) -> list[str]:
    """The grouped lines for the concrete stages' metrics files under ``root`` (missing files say so)."""
    lines: list[str] = ["(--: null in the file, i.e. not applicable or not computed; `dvc metrics show FILE` for one file)",
                        ""]
    for cs in stages:
        if only and only not in cs.rule:
            continue
        for m in cs.metrics:
            f = root / m
            head = f"{cs.rule}: {m}"
            if not f.is_file():
                lines += [head, f"  not measured yet (run `snakemake {m}`)", ""]
                continue
            lines += block(head, flatten(read_json(f, "a metrics file")), width) + [""]
    return lines
