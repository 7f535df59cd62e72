"""A process pool that leaves nothing running behind it when the run is interrupted."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

__all__ = ["process_pool"]


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.25)
    os._exit(1)  # the parent was killed (SIGKILL): an orphaned worker would wait forever


def _init_worker(parent: int) -> None:
    """In a worker: SIGTERM ends it at once, SIGINT is the parent's; it dies with the parent."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


@contextmanager
def process_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """A :class:`~concurrent.futures.ProcessPoolExecutor` of ``jobs`` workers.

    On a normal exit it waits for the submitted work, as the executor does. On any exception,
    ``KeyboardInterrupt`` (or a SIGTERM turned into one by the CLI) included, it cancels what has
    not started and terminates the workers instead of waiting for episodes that may take minutes,
    so that nothing runs (or writes) after the caller has stopped. A worker whose parent is
    killed outright (SIGKILL, no cleanup) exits within a quarter second by itself.
    """
    before = {p.pid for p in multiprocessing.active_children()}
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_init_worker, initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        for p in multiprocessing.active_children():
            if p.pid not in before:
                p.terminate()
        for p in multiprocessing.active_children():
            if p.pid not in before:
                p.join(timeout=5.0)
        raise
    pool.shutdown(wait=True)
