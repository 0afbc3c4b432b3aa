"""Rows parsed from a toolpath file into typed arrays, moved to :mod:`pmcam.files.arrays` a chunk
at a time (on disk for long files), and the column transforms applied a chunk at a time.
No frames or units: values are as the file gives them."""

from __future__ import annotations

import math
import os
from array import array

import numpy as np

from pmcam.files import arrays as store

_DTYPES = {"d": np.float64, "b": np.int8, "q": np.int64}

#: The largest magnitude a toolpath number may have, in any unit: beyond it a value is no
#: coordinate, feed or angle of any machine (and would overflow what is computed from it).
MAX_MAGNITUDE = 1e9
#: The slowest feed read, per minute in any unit (slower is no machining feed, and a plan
#: at it would take years).
MIN_FEED = 1e-6


def usable_feed(value: float) -> str | None:
    """Why ``value`` is no usable feed, or None."""
    problem = usable(value)
    if problem is None and value < MIN_FEED:
        return f"is not a feed (the feed must be at least {MIN_FEED:g} per minute)"
    return problem


def usable(value: float) -> str | None:
    """Why ``value`` is no usable toolpath number (not finite, or beyond MAX_MAGNITUDE),
    or None."""
    if not math.isfinite(value):
        return "is not a finite number"
    if abs(value) > MAX_MAGNITUDE:
        return f"is too large for a toolpath (magnitude over {MAX_MAGNITUDE:g})"
    return None


class Rows:
    """Values parsed row by row into compact typed arrays, moved every chunk of rows
    (``store.LIMITS.chunk_rows``) into :class:`pmcam.files.arrays.Builder` s, so a long file goes
    to disk as it is read."""

    def __init__(self, handle, progress=None):
        self.handle, self.progress = handle, progress
        self.size = os.fstat(handle.fileno()).st_size
        self.count = 0

    def columns(self, names, typecodes=None):
        """Start the named columns (typecodes of :mod:`array`, default "d"); their arrays."""
        typecodes = typecodes or {}
        self.codes = {n: typecodes.get(n, "d") for n in names}
        self.values = {n: array(c) for n, c in self.codes.items()}
        self.built = {n: store.Builder((), _DTYPES[c]) for n, c in self.codes.items()}
        return self.values           # (the same dict as its arrays move to the store)

    def row_done(self):
        self.rows_done(1)

    def rows_done(self, k: int):
        """k more rows parsed (never past the end of the chunk: :meth:`until_flush`)."""
        self.count += k
        if self.count % store.LIMITS.chunk_rows == 0:
            self._flush()

    def until_flush(self) -> int:
        """Rows until the current chunk is full."""
        return store.LIMITS.chunk_rows - self.count % store.LIMITS.chunk_rows

    def _flush(self):
        for n, code in self.codes.items():
            self.built[n].append(np.frombuffer(self.values[n], dtype=_DTYPES[code]))
            self.values[n] = array(code)
        if self.progress and self.size:          # the byte position of the buffered reader
            self.progress(min(1.0, self.handle.buffer.tell() / self.size))

    def finish(self) -> dict:
        self._flush()
        return {n: b.finish() for n, b in self.built.items()}


def stacked(columns: dict, names, transform=lambda v: v) -> np.ndarray:
    """(n, len(names)) array of the named columns, ``transform`` applied a chunk at a time."""
    return store.computed((len(columns[names[0]]), len(names)),
                          lambda a, b: transform(np.column_stack([columns[c][a:b] for c in names])))


def converted(values: np.ndarray, transform, dtype=float) -> np.ndarray:
    """``transform(values)`` computed a chunk at a time."""
    return store.computed(values.shape, lambda a, b: transform(values[a:b]), dtype)


def unit_rows(v):
    """Rows of v (k, 3) scaled to unit length; a row of unit length to two ulps is kept as it
    is (dividing it by its norm would move its last bits: a CSV written from unit axes reads
    back to the same numbers)."""
    norm = np.linalg.norm(v, axis=1)[:, None]
    return np.where(np.abs(norm - 1.0) <= 4.5e-16, v, v / norm)
