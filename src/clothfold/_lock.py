"""A portable exclusive lock on an open file (advisory between cooperating processes).

POSIX (Linux, macOS): ``fcntl.flock(fd, LOCK_EX)`` on the whole file, released with ``LOCK_UN``.
Windows: ``msvcrt.locking`` of one byte at :data:`WINDOWS_LOCK_OFFSET`, past the end of any file
clothfold locks, so readers that do not lock are never blocked; the file position is restored.
Both block until the lock is acquired, and both exclude other open file objects of the same file,
in this process or another.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
from collections.abc import Iterator
from typing import Any

from .errors import InvalidInputError

__all__ = ["WINDOWS_LOCK_OFFSET", "locked"]

WINDOWS_LOCK_OFFSET = 2**31 - 2
"""Byte offset of the one-byte region locked on Windows (beyond the end of the locked CSVs)."""

_RETRY_ERRNOS = (errno.EDEADLK, errno.EACCES)
"""``msvcrt.locking(LK_LOCK)`` gives up after 10 tries (one a second) with one of these."""


def _fileno(fh: Any) -> int:
    try:
        fd = fh.fileno()
    except (AttributeError, OSError, ValueError) as exc:
        raise InvalidInputError(
            f"fh: expected an open file object with a file descriptor, got {fh!r} ({exc})"
        ) from None
    if not isinstance(fd, int) or fd < 0:
        raise InvalidInputError(f"fh: expected a file descriptor >= 0, got {fd!r}")
    return fd


@contextlib.contextmanager
def _locked_posix(fd: int) -> Iterator[None]:
    import fcntl

    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)


def _at_lock_byte(fd: int, msvcrt: Any, mode: int) -> None:
    """``msvcrt.locking(fd, mode, 1)`` at :data:`WINDOWS_LOCK_OFFSET`; the position is kept."""
    position = os.lseek(fd, 0, os.SEEK_CUR)
    os.lseek(fd, WINDOWS_LOCK_OFFSET, os.SEEK_SET)
    try:
        msvcrt.locking(fd, mode, 1)
    finally:
        os.lseek(fd, position, os.SEEK_SET)


@contextlib.contextmanager
def _locked_windows(fd: int, msvcrt: Any) -> Iterator[None]:
    while True:
        try:
            _at_lock_byte(fd, msvcrt, msvcrt.LK_LOCK)
            break
        except OSError as exc:  # still held by another process after LK_LOCK's own retries
            if exc.errno not in _RETRY_ERRNOS:
                raise
    try:
        yield
    finally:
        _at_lock_byte(fd, msvcrt, msvcrt.LK_UNLCK)


def locked(fh: Any) -> contextlib.AbstractContextManager[None]:
    r"""Hold an exclusive lock on the open file ``fh`` for a ``with`` block.

    Blocks until no other open file object of the same file holds the lock (another process, or
    another ``open`` of the file in this one). Flush what you wrote before the block ends.

    Parameters
    ----------
    fh : file object
        An open file (anything with ``fileno()``), e.g. from ``open(path, "a")``.

    Returns
    -------
    contextlib.AbstractContextManager
        Acquires the lock on entry, releases it on exit (also on an exception).

    Raises
    ------
    InvalidInputError
        If ``fh`` has no file descriptor (closed, or not a file).

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryFile("w+") as fh, locked(fh):
    ...     _ = fh.write("one row\\n")
    """
    fd = _fileno(fh)
    if sys.platform == "win32":  # pragma: no cover - tested with a stand-in msvcrt on Linux
        import msvcrt

        return _locked_windows(fd, msvcrt)
    return _locked_posix(fd)
