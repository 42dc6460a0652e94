"""Independent simulation jobs in spawned worker processes, results in job order.

The one process pool of the lab: the batch simulator's blocks of robots, the
reproduction's experiments and the benchmarks' cells all run through :func:`map_jobs`
(standard library only). Spawned, not forked: a child gets a fresh interpreter (no inherited
threads, locks or DDS participants of the parent). ``fn`` and the jobs must therefore be
picklable (a module-level function and plain data).
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor, as_completed
import multiprocessing
from typing import Callable, Sequence, TypeVar

__all__ = ["map_jobs"]

J = TypeVar("J")
R = TypeVar("R")


def map_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    workers: int,
    progress: Callable[[int], None] | None = None,
    weights: Sequence[int] | None = None,
) -> list[R]:
    """``[fn(j) for j in jobs]``, in ``workers`` spawned processes when ``workers > 1``.

    ``progress`` is called after each finished job (in the order they finish) with its
    weight: ``weights[i]`` for job ``i`` (robot-steps, say), 1 without weights.
    """
    def done_with(i: int) -> None:
        if progress is not None:
            progress(1 if weights is None else int(weights[i]))

    if workers <= 1:
        out = []
        for i, j in enumerate(jobs):
            out.append(fn(j))
            done_with(i)
        return out
    done: dict[int, R] = {}
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn")
    ) as pool:
        futs = {pool.submit(fn, j): i for i, j in enumerate(jobs)}
        for f in as_completed(futs):
            done[futs[f]] = f.result()
            done_with(futs[f])
    return [done[i] for i in range(len(jobs))]
