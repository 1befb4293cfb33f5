"""The phase split of a sequence (Sec. 5.3): *approaching* until the grasp, *manipulation* after.

The boundary is the grasp frame b: the first frame in which the hand touches the object
(``first_contact_frame``; contact = any hand vertex within 5 mm of the object, or the
simulator's finger-object contact flag). Approaching = frames [0, b] (it ends with the grasp, as
GOAL's outputs do), manipulation = frames [b, T) (it starts from the grasp, as IMoS's do). A
sequence without contact is all approaching. Kinematic baselines cover one phase each
(``cfg.eval.baselines``).
"""
from __future__ import annotations

import numpy as np

PHASES = ("approaching", "manipulation")


def first_contact_frame(contact: np.ndarray) -> int | None:
    """Index of the first True in a per-frame contact flag (T,), or None."""
    idx = np.flatnonzero(np.asarray(contact, bool))
    return int(idx[0]) if idx.size else None


def phase_ranges(n_frames: int, boundary: int | None) -> dict:
    """{'approaching': (start, stop), 'manipulation': (start, stop) or None}, half-open ranges."""
    if boundary is None:
        return {"approaching": (0, n_frames), "manipulation": None}
    if not 0 <= boundary < n_frames:
        raise ValueError(f"phase boundary {boundary} outside the sequence of {n_frames} frames")
    return {"approaching": (0, boundary + 1), "manipulation": (boundary, n_frames)}


def interpenetration_frames(phase: str, start: int, stop: int, n: int) -> np.ndarray:
    """Frames at which IV/ID are averaged (supp. Metric details): the last ``n`` frames of the
    approaching phase, ``n`` evenly spaced frames (first to last, rounded) of the manipulation
    phase; fewer when the phase is shorter than ``n`` frames."""
    if stop <= start:
        return np.zeros(0, dtype=int)
    if phase == "approaching":
        return np.arange(max(start, stop - n), stop)
    if phase == "manipulation":
        return np.unique(np.round(np.linspace(start, stop - 1, min(n, stop - start))).astype(int))
    raise ValueError(f"unknown phase '{phase}', expected one of {PHASES}")
