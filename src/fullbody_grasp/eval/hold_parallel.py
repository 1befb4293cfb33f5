"""``hold.kinematic_hold`` spread over processes, object by object (issue 27: the synthetic
generator's grasp check ran every object's hold scene one after the other on one core).

``kinematic_hold`` builds one scene per object and holds that object's items in it; the
objects are independent, so whole objects go to workers (largest first, to the least loaded) and
each worker runs ``kinematic_hold`` on its objects' items: the same scenes with the same
worlds, so the same result as one process, returned in item order.
"""
from __future__ import annotations

from .hold import kinematic_hold


def _objects_to_workers(items: list, workers: int) -> list:
    """Partition item indices into <= ``workers`` groups of whole objects, balanced by item count."""
    by_obj: dict = {}
    for i, it in enumerate(items):
        by_obj.setdefault(it[0], []).append(i)
    groups = [[] for _ in range(min(workers, len(by_obj)))]
    for _, idx in sorted(by_obj.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        min(groups, key=len).extend(idx)
    return [sorted(g) for g in groups if g]


def kinematic_hold_parallel(cfg, humanoid_dir, objects_dir, items: list, device: str = "cpu",
                            workers: int = 1, close_offset_rad: float | None = None) -> list:
    """``kinematic_hold`` (one result per item, in order) with the objects split over ``workers``
    processes (CPU only; on a GPU, or with one worker or one object, it is the plain call)."""
    groups = _objects_to_workers(items, workers)
    if workers <= 1 or len(groups) <= 1 or str(device) != "cpu":
        return kinematic_hold(cfg, humanoid_dir, objects_dir, items, device, close_offset_rad)
    from ..parallel import map_ordered   # lazy: the process pool only when several workers hold objects

    parts = map_ordered(kinematic_hold, [(cfg, humanoid_dir, objects_dir, [items[i] for i in g], device,
                                          close_offset_rad) for g in groups], workers)
    out: list = [None] * len(items)
    for g, res in zip(groups, parts):
        for i, r in zip(g, res):
            out[i] = r
    return out


def kinematic_success_parallel(cfg, humanoid_dir, objects_dir, items: list, device: str = "cpu",
                               workers: int = 1, close_offset_rad: float | None = None) -> list:
    """Success (bool) per item of ``kinematic_hold_parallel``."""
    return [r["success"] for r in kinematic_hold_parallel(cfg, humanoid_dir, objects_dir, items, device, workers,
                                                          close_offset_rad)]
