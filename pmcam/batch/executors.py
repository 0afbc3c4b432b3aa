"""Where parallel work runs (the ``--jobs`` and ``--scheduler`` of the commands): in this
process, on a pool of processes, or on an existing Dask distributed cluster. Results come back
in the order given, so what a run computes does not depend on where it ran."""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Mapper:
    """``map(f, *iterables) -> list`` over ``workers`` workers (1: in this process)."""
    map: Callable
    workers: int


@contextlib.contextmanager
def mapper(jobs: int | None = None, scheduler: str | None = None):
    """A :class:`Mapper` for the context: on the Dask scheduler at ``scheduler`` where given,
    else on ``jobs`` processes (None or 0: all cores; 1: in this process)."""
    if scheduler:
        from distributed import Client
        with Client(scheduler) as client:
            yield Mapper(lambda f, *xs: client.gather(client.map(f, *[list(x) for x in xs], pure=False)),
                         max(1, sum(client.ncores().values())))
        return
    jobs = jobs or os.cpu_count() or 1
    if jobs <= 1:
        yield Mapper(lambda f, *xs: list(map(f, *xs)), 1)
        return
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        yield Mapper(lambda f, *xs: _chunked(pool, jobs, f, *xs), jobs)


def _chunked(pool, jobs: int, f, *xs) -> list:
    """``pool.map`` in chunks of about a quarter of each worker's share: f is pickled once a
    chunk, not once an item (a placement search's objective carries 320 kB, and one
    generation maps 128 items)."""
    xs = [list(x) for x in xs]
    count = min(map(len, xs)) if xs else 0
    return list(pool.map(f, *xs, chunksize=max(1, count // (4 * jobs))))
