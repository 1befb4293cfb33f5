"""The paper's data splits (Sec. 5.1): GOAL's object test split and IMoS's subject test split.

"We combine the object test-split from GOAL and the subject test-split from IMoS. Hence, our
training set contains all sequences from subjects S1-S9 and the object-split of GOAL." Read as:
``goal_test`` = every sequence (any subject) with a GOAL test object (apple, binoculars, camera,
mug, toothpaste); ``s10_test`` = every sequence of subject s10 (any object); ``train`` = the
rest, i.e. subjects s1-s9 with the training objects. A sequence of s10 with a test object is in
both test sets. The same rule applies to the synthetic stand-in (its objects carry the test
objects' names and its last subject is named s10).

Right-handed setting (GOAL, SAGA): only sequences whose first hand contact is made by the right
hand take part; the others get the split ``excluded``.
"""
from __future__ import annotations

import numpy as np

SPLITS = ("train", "goal_test", "s10_test")
# contact labels are SMPL-X joint + 1: right wrist 21 and right fingers 40-54; left wrist 20, fingers 25-39
RIGHT_HAND_LABELS = np.array([21 + 1] + list(range(40 + 1, 54 + 2)))
LEFT_HAND_LABELS = np.array([20 + 1] + list(range(25 + 1, 39 + 2)))


def splits_of(subject: str, object_name: str, goal_test_objects, imos_test_subject: str) -> list[str]:
    """The splits a sequence belongs to: ['goal_test'], ['s10_test'], both, or ['train']."""
    out = []
    if object_name in goal_test_objects:
        out.append("goal_test")
    if subject == imos_test_subject:
        out.append("s10_test")
    return out or ["train"]


def first_contact(contact_body: np.ndarray) -> tuple[int, str]:
    """(frame, hand) of the first hand contact in GRAB body labels (T, V): hand 'right',
    'left', 'both' (same frame) or 'none' (frame -1)."""
    r = np.isin(contact_body, RIGHT_HAND_LABELS).any(1)
    l_ = np.isin(contact_body, LEFT_HAND_LABELS).any(1)
    any_ = np.where(r | l_)[0]
    if len(any_) == 0:
        return -1, "none"
    f = int(any_[0])
    return f, ("both" if r[f] and l_[f] else "right" if r[f] else "left")


def is_right_handed(contact_body: np.ndarray) -> bool:
    """GOAL's right-handed setting: the right hand makes the first contact (alone or with the left)."""
    return first_contact(contact_body)[1] in ("right", "both")


def assign(entries: list[dict], goal_test_objects, imos_test_subject: str) -> list[dict]:
    """Add ``splits`` (list) and ``split`` ('train' | 'test' | 'excluded') to manifest entries
    holding ``subject``, ``object`` and ``right_handed``."""
    for e in entries:
        if not e.get("right_handed", True):
            e["splits"], e["split"] = [], "excluded"
            continue
        e["splits"] = splits_of(e["subject"], e["object"], goal_test_objects, imos_test_subject)
        e["split"] = "train" if e["splits"] == ["train"] else "test"
    return entries


def split_counts(entries: list[dict]) -> dict:
    return {s: sum(s in e["splits"] for e in entries) for s in SPLITS} | \
        {"excluded": sum(e["split"] == "excluded" for e in entries)}
