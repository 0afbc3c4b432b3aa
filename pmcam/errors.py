"""pmcam's exception hierarchy, rooted at :class:`PmcamError`.

Every message is built in ``__init__`` and names what the user must fix: the file,
the line and column, the key or the constraint. The command-line front end maps
:class:`InputError` to exit status 2 and :class:`RefusedError` to exit status 1.
"""

from __future__ import annotations

import os


class PmcamError(Exception):
    """Root of every error pmcam raises on purpose."""


class InputError(PmcamError):
    """Unusable input or usage: a file that cannot be read or a value that makes no sense."""


class MachineFileError(InputError):
    """A machine file (TOML) with an unknown key, a wrong type or an impossible value."""

    def __init__(self, source: str | os.PathLike, key: str, problem: str):
        self.source = str(source)
        self.key = key
        self.problem = problem
        where = f"{self.source}: {key}" if key else self.source
        super().__init__(f"{where}: {problem}")


class ToolpathError(InputError):
    """A toolpath file that cannot be read: names file, line and (1-based) column."""

    def __init__(self, source: str | os.PathLike, line: int | None, column: int | None,
                 problem: str):
        self.source = str(source)
        self.line = line
        self.column = column
        self.problem = problem
        where = self.source
        if line is not None:
            where += f":{line}"
            if column is not None:
                where += f":{column}"
        super().__init__(f"{where}: {problem}")


class LogFileError(InputError):
    """A log file that is not MCAP, is truncated, or lacks what pmcam wrote into it."""

    def __init__(self, source: str | os.PathLike, problem: str):
        self.source = str(source)
        self.problem = problem
        super().__init__(f"{self.source}: {problem}")


class StorageError(InputError):
    """No room for the temporary files of long arrays (a usage problem: point
    ``PMCAM_TMPDIR`` at a directory with space)."""

    def __init__(self, directory: str, nbytes: int, reason: str):
        self.directory = directory
        size = f" {nbytes / 2 ** 20:.0f} MiB of" if nbytes >= 2 ** 20 else ""
        super().__init__(f"{directory}: cannot write{size} temporary row data ({reason}); "
                         "set PMCAM_TMPDIR to a writable directory with room")


class RefusedError(PmcamError):
    """A plan refused on its merits: a pose outside the workspace, a limit that cannot be met."""


class ForwardKinematicsError(PmcamError):
    """Newton's method on the constraint equations did not converge for some samples."""

    def __init__(self, failed: "list[int] | tuple[int, ...]", problem: str):
        self.failed = list(failed)
        shown = ", ".join(str(i) for i in self.failed[:10])
        more = f" and {len(self.failed) - 10} more" if len(self.failed) > 10 else ""
        super().__init__(f"forward kinematics failed at sample(s) {shown}{more}: {problem}")
