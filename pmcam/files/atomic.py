"""Atomic file output: every file pmcam writes goes to a temporary name in the same
directory and is renamed only when complete, so a failed run never leaves a partial
file under the final name. No frames or units: this is storage of finished results.
"""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pmcam.files import arrays as store


def _umask() -> int:
    """The process's umask (read by setting it, so set back at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextmanager
def atomic_output(path: str | os.PathLike, mode: str = "w"):
    """Open a temporary file beside ``path``; rename it to ``path`` only on success. The file
    gets the mode an ordinary ``open`` would give it (0666 less the umask), not the private
    0600 of a temporary file: a log written by a CAM server is read by whoever replays it."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent or ".")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode) as handle:
            yield handle
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_csv(path, header: list[str], columns: list[np.ndarray], formats: list[str] | None = None) -> None:
    """Columns (each (n,)) as CSV with a header row, written atomically, a chunk of rows
    at a time (the setpoints of a long job are millions of rows)."""
    formats = formats or ["%.10g"] * len(columns)
    with atomic_output(path) as handle:
        handle.write(",".join(header) + "\n")
        for a, b in store.chunks(0, len(columns[0])):
            np.savetxt(handle, np.column_stack([c[a:b] for c in columns]), delimiter=",", fmt=formats)


def write_json(path, data) -> None:
    """``data`` as indented JSON (no NaN or infinity), written atomically."""
    with atomic_output(path) as handle:
        json.dump(data, handle, indent=2, allow_nan=False)
        handle.write("\n")

