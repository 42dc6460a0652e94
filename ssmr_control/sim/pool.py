"""Independent simulation jobs in spawned worker processes, results in job order.

Spawned, not forked: a child gets a fresh interpreter (no inherited threads, locks or DDS
participants of the parent). ``fn`` and the jobs must therefore be picklable (a module-level
function and plain data).
"""

from __future__ import annotations

from typing import Callable, Sequence, TypeVar

__all__ = ["map_jobs"]

J = TypeVar("J")
R = TypeVar("R")


def map_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    workers: int,
    progress: Callable[[int], None] | None = None,
) -> list[R]:
    """``[fn(j) for j in jobs]``, in ``workers`` spawned processes when ``workers > 1``.

    ``progress`` is called with 1 after each finished job (in the order they finish).
    """
    if workers <= 1:
        out = []
        for j in jobs:
            out.append(fn(j))
            if progress is not None:
                progress(1)
        return out
    from concurrent.futures import ProcessPoolExecutor, as_completed
    import multiprocessing

    done: dict[int, R] = {}
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn")
    ) as pool:
        futs = {pool.submit(fn, j): i for i, j in enumerate(jobs)}
        for f in as_completed(futs):
            done[futs[f]] = f.result()
            if progress is not None:
                progress(1)
    return [done[i] for i in range(len(jobs))]
