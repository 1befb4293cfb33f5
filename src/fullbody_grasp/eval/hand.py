"""The right-hand surface used by IV/ID/CR: a MANO-like region of the SMPL-X mesh.

MANO's SMPL-X vertex correspondence is a separate licensed file, so the region is derived from
the model itself: the vertices whose largest LBS weight belongs to a right-hand joint
(``cfg.eval.hand_joint_ids``: right wrist 21 and fingers 40-54), and the faces whose three
vertices are all in it. That surface is open at the wrist; ``HandMesh.closed`` caps every
boundary loop with a centroid fan each frame so inside tests see a closed surface.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import boundary_loops, cap_holes


@dataclass(frozen=True)
class HandMesh:
    vertex_ids: np.ndarray      # (H,) indices into the SMPL-X vertices
    faces: np.ndarray           # (F,3) indices into vertex_ids
    loops: tuple                # boundary loops (indices into vertex_ids)

    def closed(self, hand_vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(H,3) hand vertices of one frame -> (vertices incl. cap centres, faces incl. caps)."""
        return cap_holes(hand_vertices, self.faces, list(self.loops))


def hand_mesh_from_weights(lbs_weights: np.ndarray, faces: np.ndarray, joint_ids: list) -> HandMesh:
    """Hand region from the SMPL-X LBS weights (V, 55) and faces (F, 3)."""
    w = np.asarray(lbs_weights)
    sel = np.isin(w.argmax(axis=1), np.asarray(joint_ids))
    if not sel.any():
        raise ValueError(f"no vertex has its largest LBS weight on joints {joint_ids}: wrong weights array?")
    ids = np.flatnonzero(sel)
    remap = np.full(len(w), -1)
    remap[ids] = np.arange(len(ids))
    f = np.asarray(faces, dtype=np.int64)
    keep = sel[f].all(axis=1)
    local = remap[f[keep]]
    return HandMesh(vertex_ids=ids, faces=local, loops=tuple(boundary_loops(local)))
