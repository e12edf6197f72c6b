"""Processes that end with their parent: no orphaned stage or training worker keeps running.

A process whose parent dies is re-parented (to init or a subreaper), so its parent pid
changes. :func:`watch_parent` starts one daemon thread that polls for that and ends the
process at once. Killing a pipeline's driver (``dvc``, a Hydra launcher, the stage that
started training workers) therefore ends everything below it within ``interval`` seconds
per level, instead of leaving work that writes results nobody is waiting for.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from typing import NoReturn

__all__ = ["watch_parent"]

_watching: list = []


def watch_parent(parent: int | None = None, interval: float = 0.5) -> None:
    """End this process (exit status 143, as after SIGTERM) soon after its parent dies.

    Parameters
    ----------
    parent : int, optional
        The pid the parent had when it started this process (a pool passes its own pid, so that
        a worker whose parent died while it was starting ends at once). Default: the current
        parent; then a process already re-parented to init (pid 1) is not watched.
    interval : float
        Seconds between polls.

    Idempotent: a second call does nothing.
    """
    if _watching:
        return
    if parent is None:
        parent = os.getppid()
        if parent == 1:
            return

    def stop() -> NoReturn:
        try:
            sys.stderr.write(f"zpolicy: process {os.getpid()}: parent {parent} ended; stopping\n")
            sys.stderr.flush()
        finally:
            os._exit(143)

    if os.getppid() != parent:
        stop()

    def poll() -> None:
        while True:
            time.sleep(interval)
            if os.getppid() != parent:
                stop()

    thread = threading.Thread(target=poll, name="zpolicy-watch-parent", daemon=True)
    # started with SIGINT blocked (a thread inherits its creator's mask), it never takes a Ctrl-C meant for the
    # main thread: the kernel hands a process's signal to a thread that does not block it, and while
    # :func:`zpolicy.parallel.train_parallel` starts its workers the main thread blocks and ignores SIGINT, so
    # that the signal waits for it instead of being dropped here
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        thread.start()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    _watching.append(thread)
