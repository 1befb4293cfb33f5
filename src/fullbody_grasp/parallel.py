"""One process pool per worker count, kept for the life of the process (issue 27: prepare_dataset
used one of the CI machine's two cores).

``map_ordered(fn, args_list, workers)`` runs ``fn(*args)`` for every tuple, in worker processes
when ``workers`` > 1, and returns the results in input order, so the output never depends on the
worker count (each job must be a pure function of its arguments: every draw seeded by them).
The pool is reused across calls (the synthetic generator's redraws, the grasp check's attempts):
its processes import torch, warp and the kernels once. Workers are spawned (no fork of a process
holding warp/torch state) and inherit the environment, the pinned numerics included
(``determinism.py``); each sets ``torch.set_num_threads(1)``.
"""
from __future__ import annotations

import atexit

_POOLS: dict = {}


def _init_worker() -> None:
    import torch

    import fullbody_grasp  # noqa: F401  (pins the numerical code paths before anything loads)

    torch.set_num_threads(1)


def pool(workers: int):
    """The shared ``ProcessPoolExecutor`` of ``workers`` spawned processes."""
    if workers not in _POOLS:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        _POOLS[workers] = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                              initializer=_init_worker)
    return _POOLS[workers]


def map_ordered(fn, args_list: list, workers: int, progress=None, desc: str = "") -> list:
    """``[fn(*a) for a in args_list]``, spread over ``workers`` processes when > 1; ``progress``
    (tqdm-like) wraps the iteration if given."""
    if workers <= 1 or len(args_list) <= 1:
        it = progress(args_list, desc=desc) if progress else args_list
        return [fn(*a) for a in it]
    futs = [pool(workers).submit(fn, *a) for a in args_list]
    it = progress(futs, total=len(futs), desc=desc) if progress else futs
    return [f.result() for f in it]


def shutdown() -> None:
    for p in _POOLS.values():
        p.shutdown(wait=True, cancel_futures=True)
    _POOLS.clear()


atexit.register(shutdown)
