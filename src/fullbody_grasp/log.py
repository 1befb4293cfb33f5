"""One logger setup for every stage and tool; progress bars through tqdm."""
from __future__ import annotations

import logging
import os
import sys

_FMT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"


def setup_logging(level: str | int | None = None) -> logging.Logger:
    """Configure the root 'fullbody_grasp' logger once (level from $FBG_LOG_LEVEL, default INFO)."""
    level = level or os.environ.get("FBG_LOG_LEVEL", "INFO")
    logger = logging.getLogger("fullbody_grasp")
    if not logger.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter(_FMT, datefmt="%H:%M:%S"))
        logger.addHandler(handler)
        logger.propagate = False
    logger.setLevel(level)
    return logger


def get_logger(name: str) -> logging.Logger:
    setup_logging()
    return logging.getLogger(f"fullbody_grasp.{name}")


def progress(iterable=None, **kwargs):
    """tqdm progress bar to stderr, quiet when $FBG_NO_PROGRESS is set (CI logs stay short)."""
    from tqdm.auto import tqdm

    disable = bool(os.environ.get("FBG_NO_PROGRESS")) or kwargs.pop("disable", False)
    return tqdm(iterable, disable=disable, dynamic_ncols=True, file=sys.stderr, **kwargs)
