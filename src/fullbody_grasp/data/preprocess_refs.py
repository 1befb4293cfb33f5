"""Preprocessing, part 2: hand pose references, target trajectories and sliding windows.

Supp. "Preprocessing": the hand pose reference is the frame with the most hand-object contacts
within a time window after the first hand-object contact; several references near it add variety.
Root and wrist position targets are taken every 1/15 s from the first contact frame; reference
motions are at most 4 s long; a window shifted over the motion gives several target sets.

Choices where the paper is silent (config ``preprocess``; the report lists them):

* *contact count*: the number of object vertices GRAB labels as touched by a right-hand joint
  (``contact.object`` label k = SMPL-X joint k - 1, right wrist or right finger joints).
* *neighbouring references*: ``ref +- k * reference_neighbour_stride`` frames, k = 1..n, kept
  only where the hand still touches the object (count > 0) and inside the sequence.
* *windows*: a window is a clip of ``window_seconds`` (<= ``max_clip_seconds``) that must contain
  some approach before the first contact (HOI training starts the character in the approach
  phase) and the best reference frame. Window starts step back from the first contact by
  ``window_stride_seconds``: ``s_k = f0 - k * stride`` (k >= 1), so that every target lands on a
  frame of the 30 Hz policy grid (stride and target step are multiples of the 4-frame policy step).
  Training uses every window; a test sequence gives one clip starting ``test_approach_seconds``
  before the first contact (rounded to whole target steps, clamped at the sequence start).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from .preprocess_align import R_HAND_JOINTS


def frames_per(seconds: float, fps: float, what: str) -> int:
    """``seconds * fps`` as a whole number of frames; a non-integral product is a config error."""
    n = seconds * fps
    if abs(n - round(n)) > 1e-6 or round(n) <= 0:
        raise ValueError(f"preprocess.{what} = {seconds} s is not a positive whole number of frames at "
                         f"{fps} Hz ({n:.4f}); choose a multiple of 1/{fps:g} s")
    return int(round(n))


def hand_contact_counts(contact_object: np.ndarray, hand_joints=R_HAND_JOINTS) -> np.ndarray:
    """Per frame, how many object vertices touch the right hand: labels ``j + 1`` for hand joints j."""
    labels = np.asarray(hand_joints, np.int64) + 1
    return np.isin(np.asarray(contact_object), labels).sum(axis=1).astype(np.int64)


def first_contact_frame(counts: np.ndarray) -> Optional[int]:
    """First frame with any hand-object contact, or None."""
    nz = np.flatnonzero(np.asarray(counts) > 0)
    return int(nz[0]) if nz.size else None


def reference_frame(counts: np.ndarray, first: int, window_frames: int, step: int = 1) -> int:
    """Frame among ``first, first + step, ... <= first + window_frames`` with the most contacts
    (earliest on ties). ``step`` keeps the reference on the policy's frame grid."""
    hi = min(len(counts), first + window_frames + 1)
    cand = np.arange(first, hi, step)
    return int(cand[np.argmax(np.asarray(counts)[cand])])


def neighbour_references(counts: np.ndarray, ref: int, n: int, stride: int) -> np.ndarray:
    """The reference plus ``ref +- k*stride`` (k = 1..n) that lie in the sequence and have contact."""
    cand = [ref] + [ref + s * k * stride for k in range(1, n + 1) for s in (-1, 1)]
    ok = [f for f in cand if 0 <= f < len(counts) and counts[f] > 0]
    return np.array(sorted(set(ok)), np.int64)


def window_starts(first: int, ref: int, window_frames: int, stride_frames: int, align: int) -> list[int]:
    """Training window starts ``first - k*stride`` (k >= 1, >= 0) whose window holds ``ref``.
    Without room for a full stride of approach: the earliest start on the target grid."""
    starts = [first - k * stride_frames for k in range(1, first // stride_frames + 1)]
    starts = [s for s in starts if ref < s + window_frames]
    if not starts:
        s = first % align
        starts = [s if ref < s + window_frames else first]
    return sorted(starts)


def eval_clip_start(first: int, ref: int, approach_frames: int, window_frames: int, align: int) -> int:
    """The one test clip's start: ``approach_frames`` before the first contact, rounded down to
    whole target steps so the targets stay on the grid, clamped to the sequence, holding ``ref``."""
    k = min(first, approach_frames) // align
    s = first - k * align
    while ref >= s + window_frames and s + align <= first:
        s += align
    return s


def target_frames(first: int, end: int, step: int) -> np.ndarray:
    """Target frames ``first, first + step, ...`` before ``end`` (sequence frame numbers)."""
    return np.arange(first, end, step, dtype=np.int64)


def object_frame(points: np.ndarray, R_obj: np.ndarray, t_obj: np.ndarray) -> np.ndarray:
    """World points (..., 3) into the object's frame: ``R^T (p - t)``."""
    return (np.asarray(points) - t_obj) @ np.asarray(R_obj)


def relative_rotation(R_obj: np.ndarray, R: np.ndarray) -> np.ndarray:
    """A world rotation (..., 3, 3) expressed in the object frame: ``R_obj^T R``."""
    return np.swapaxes(np.asarray(R_obj), -1, -2) @ np.asarray(R)
