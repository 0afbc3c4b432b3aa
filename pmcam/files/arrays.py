"""Long per-row arrays (toolpath rows, per-row results, trajectory samples): in memory
while short, on disk when long, and the chunks in which code walks them.

No frames or units: this is storage. Shapes are any ``(n, ...)``; n is the row count.

An array of more than ``LIMITS.memory_rows`` rows lives in a memory-mapped temporary
file (in ``$PMCAM_TMPDIR``, else the system's temporary directory) that has no name from
the start, so nothing is left behind even if the process is killed; its space is
allocated up front, so a full disk is a :class:`pmcam.errors.StorageError` (exit 2).
Its pages are page cache: the kernel writes them back and reclaims them, and
:func:`release` drops them from the process's resident set, which every walk through
:func:`chunks` does after each chunk. So the resident memory of a plan stays bounded
however many rows it has; the disk holds about 320 bytes a row.

Code walks long arrays ``LIMITS.chunk_rows`` rows at a time (:func:`chunks`). Per-row
arithmetic does not depend on where an array lives or on the chunk size (running sums
carry across chunks in the same order), so neither changes a result; tests plan with
both tiny and default limits and compare.
"""

from __future__ import annotations

import contextlib
import mmap
import os
import tempfile
import threading
import weakref
from dataclasses import dataclass, replace

import numpy as np

from pmcam.errors import StorageError


@dataclass(frozen=True)
class Limits:
    memory_rows: int = 1 << 18      # arrays with more rows than this go to disk
    chunk_rows: int = 8192          # rows walked at once


LIMITS = Limits()
_MAPS: "weakref.WeakSet[mmap.mmap]" = weakref.WeakSet()     # every live on-disk array's mapping
_MAPS_LOCK = threading.Lock()


@contextlib.contextmanager
def limits(**changes):
    """Run a block with other :class:`Limits` (tests use tiny ones)."""
    global LIMITS
    saved = LIMITS
    LIMITS = replace(LIMITS, **changes)
    try:
        yield LIMITS
    finally:
        LIMITS = saved


def _directory() -> str:
    return os.environ.get("PMCAM_TMPDIR") or tempfile.gettempdir()


@contextlib.contextmanager
def _room(nbytes: int):
    """OSError (a full or unwritable directory) as a :class:`StorageError`."""
    try:
        yield
    except OSError as exc:
        raise StorageError(_directory(), nbytes, exc.strerror or str(exc)) from None


def _temporary():
    with _room(0):
        return tempfile.TemporaryFile(prefix="pmcam-", suffix=".rows", dir=_directory())


def _mapped(handle, nbytes: int) -> mmap.mmap:
    """A shared mapping of the first ``nbytes`` of an open (unlinked) temporary file. The
    space is allocated first: a mapped page that the disk cannot hold would kill the
    process (SIGBUS) instead of raising."""
    with handle, _room(nbytes):
        handle.flush()
        size = os.fstat(handle.fileno()).st_size
        if size < nbytes:
            if hasattr(os, "posix_fallocate"):
                os.posix_fallocate(handle.fileno(), size, nbytes - size)
            else:
                handle.truncate(nbytes)
        mm = mmap.mmap(handle.fileno(), max(nbytes, 1))
    # Random access (a knot's pose, a kept sample) then maps the one page it reads, not
    # the 64 KB the kernel would fault in around it; the pages are in the page cache anyway.
    _advise(mm, "MADV_RANDOM")
    return mm


def _advise(mm: mmap.mmap, advice: str):
    """madvise where the system has it (not on Windows); it changes residency, not data."""
    if hasattr(mm, "madvise") and hasattr(mmap, advice):
        with contextlib.suppress(ValueError):      # closed meanwhile
            mm.madvise(getattr(mmap, advice))


def _view(mm: mmap.mmap, shape, dtype) -> np.ndarray:
    with _MAPS_LOCK:
        _MAPS.add(mm)
    count = int(np.prod(shape))
    return np.frombuffer(mm, dtype=dtype, count=count).reshape(shape)


def on_disk(array: np.ndarray) -> bool:
    """True when ``array`` (or the array it views) is a mapped temporary file."""
    while isinstance(array, np.ndarray):
        array = array.base
    return isinstance(array, memoryview) and isinstance(array.obj, mmap.mmap)


def empty(shape, dtype=float, disk: bool | None = None) -> np.ndarray:
    """A new writable array, on disk when it has more than ``LIMITS.memory_rows`` rows
    (or as ``disk`` says, for arrays whose rows are large)."""
    shape = (shape,) if np.isscalar(shape) else tuple(shape)
    dtype = np.dtype(dtype)
    if not (shape[0] > LIMITS.memory_rows if disk is None else disk):
        return np.empty(shape, dtype)
    return _view(_mapped(_temporary(), int(np.prod(shape)) * dtype.itemsize), shape, dtype)


def computed(shape, rows, dtype=float) -> np.ndarray:
    """A new array (as :func:`empty`) whose rows a..b-1 are ``rows(a, b)``, computed a
    chunk at a time."""
    out = empty(shape, dtype)
    for a, b in chunks(0, len(out)):
        out[a:b] = rows(a, b)
    return out


def full(shape, value, dtype=float) -> np.ndarray:
    return computed(shape, lambda a, b: value, dtype)


def take(array: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``array[rows]`` (rows sorted) in memory, gathered a chunk of the array's rows at a
    time, so that a sparse pick from a long on-disk array does not make it resident."""
    out = np.empty((len(rows), *array.shape[1:]), array.dtype)
    for a, b in chunks(0, len(array)):
        i, j = np.searchsorted(rows, (a, b))
        out[i:j] = array[rows[i:j]]
    return out


def chunks(lo: int, hi: int, size: int | None = None):
    """(a, b) row ranges covering lo..hi-1, ``LIMITS.chunk_rows`` at a time; after each
    the pages of on-disk arrays leave the resident set."""
    size = size or LIMITS.chunk_rows
    for a in range(lo, hi, size):
        yield a, min(a + size, hi)
        release()


def release():
    """Drop the pages of every on-disk array from this process's resident set (their
    contents stay in the file; the next access reads them back)."""
    with _MAPS_LOCK:                # (batch jobs on Dask share a process between threads)
        maps = list(_MAPS)
    for mm in maps:
        _advise(mm, "MADV_DONTNEED")


class Builder:
    """Rows appended in blocks, of a known dtype and row shape; :meth:`finish` gives one
    array (in memory, or on disk once more than ``LIMITS.memory_rows`` rows came)."""

    def __init__(self, row_shape=(), dtype=float):
        self.row_shape, self.dtype = tuple(row_shape), np.dtype(dtype)
        self.blocks: list[np.ndarray] = []
        self.rows = 0
        self._file = None

    def append(self, block):
        block = np.ascontiguousarray(block, dtype=self.dtype).reshape((-1, *self.row_shape))
        if block.size == 0:
            return
        self.rows += len(block)
        if self._file is None:
            self.blocks.append(block)
            if self.rows > LIMITS.memory_rows:        # spill what came so far
                self._file = _temporary()
                for b in self.blocks:
                    self._write(b)
                self.blocks = []
        else:
            self._write(block)

    def _write(self, block):
        with _room(block.nbytes):
            self._file.write(memoryview(block).cast("B"))

    def finish(self) -> np.ndarray:
        shape = (self.rows, *self.row_shape)
        if self._file is None:
            if not self.blocks:
                return np.empty(shape, self.dtype)
            return np.concatenate(self.blocks) if len(self.blocks) > 1 else self.blocks[0].copy()
        nbytes = self.rows * int(np.prod(self.row_shape, dtype=int)) * self.dtype.itemsize
        return _view(_mapped(self._file, nbytes), shape, self.dtype)
