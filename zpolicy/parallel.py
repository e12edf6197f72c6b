"""Learning runs (seeds) split over processes: :func:`train_parallel`, the same numbers as one :func:`train`."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import signal  # the standard library's (SIGINT), not scipy.signal
import threading
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .controllers import SumController
from .history import History
from .learn import StartSampler, train
from .learner_config import LearnerConfig
from .lifeline import watch_parent
from .plants.base import Plant

if TYPE_CHECKING:  # python-control is slow to import: _worker imports it when it rebuilds a plant_ss
    from collections.abc import Iterator
    from typing import Any

    import control

    # one worker's job, as train_parallel builds it: train's positional arguments, then trial_starts, the plant_ss
    # matrices (A, B, C, D, dt) or None, nthread, progress, position
    _Job = tuple[Plant, SumController, ArrayLike, ArrayLike, LearnerConfig, int, list[int], StartSampler | None,
                 tuple[Any, ...] | None, int, bool, int]

__all__ = ["train_parallel"]


def _worker(args: _Job) -> History:
    ss = args[-4]
    if ss is not None:  # python-control's StateSpace does not pickle: its matrices travel
        import control

        ss = control.ss(*ss)
    return train(*args[:-5], trial_starts=args[-5], plant_ss=ss, nthread=args[-3], progress=args[-2],
                 position=args[-1])


def _start_worker(parent: int) -> None:
    """A training worker ignores Ctrl-C (its parent ends it) and ends with its parent (:func:`watch_parent`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch_parent(parent)


# The workers never render. ``import mujoco`` without MUJOCO_GL loads GLFW, whose loader asks a python
# child process for each candidate library's version: a worker ended while importing (Ctrl-C, another
# worker's error) left that child writing into a closed pipe (a BrokenPipeError traceback on the
# terminal), and it cost every worker ~0.1 s.
_WORKER_ENV = {"MUJOCO_GL": "disable"}


@contextlib.contextmanager
def _environment(values: dict[str, str]) -> Iterator[None]:
    """``os.environ`` with ``values`` while the pool spawns its workers (they inherit it), then as it was."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def train_parallel(plant: Plant, controller: SumController, theta0: ArrayLike, start: ArrayLike,
                   cfg: LearnerConfig, root_seed: int, seed_indices: Iterable[int], workers: int = 2,
                   progress: bool = False, trial_starts: StartSampler | None = None,
                   plant_ss: control.StateSpace | None = None) -> History:
    """:func:`train` with the seeds split over ``workers`` processes (one MuJoCo thread each).

    The result equals a single-process :func:`train` of the same seeds, since every
    seed draws from its own streams.

    The workers ignore SIGINT: a Ctrl-C (sent by the terminal to the whole process group)
    interrupts this process only, which then terminates the workers and raises
    ``KeyboardInterrupt``, so that the caller reports it once and no worker prints a traceback.
    Any other error in a worker also ends the others at once and is raised here.
    """
    seed_indices = [int(s) for s in seed_indices]
    workers = max(1, min(int(workers), len(seed_indices)))
    if workers == 1:
        return train(plant, controller, theta0, start, cfg, root_seed, seed_indices, 1, progress,
                     trial_starts=trial_starts, plant_ss=plant_ss)
    chunks = [list(c) for c in np.array_split(seed_indices, workers) if len(c)]
    ctx = mp.get_context("spawn")
    ss = None if plant_ss is None else (plant_ss.A, plant_ss.B, plant_ss.C, plant_ss.D, plant_ss.dt)
    jobs = [(plant, controller, theta0, start, cfg, root_seed, c, trial_starts, ss, 1, progress, p)
            for p, c in enumerate(chunks)]
    # the workers end with this process (a killed stage leaves no orphan that keeps training)
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_start_worker,
                                  initargs=(os.getpid(),))
    try:
        # map starts the workers now, with SIGINT ignored and blocked in this thread. Ignored: the workers inherit
        # SIG_IGN (it stays across exec), so no Ctrl-C interrupts one before its initializer runs (a worker's
        # mask is not inherited: a spawned Python starts with none). Blocked: a Ctrl-C meant for this process
        # waits (Linux never drops a blocked signal as ignored) and is delivered once the handler is back, so
        # it is not lost. The handler is put back only where Python set it (signal.signal works in the main
        # thread only; None is a handler not set from Python): elsewhere the initializer alone ignores SIGINT.
        # Left open: a signal between the two calls below (microseconds), and one taken by a thread started
        # before this that does not block SIGINT (zpolicy.lifeline's watcher blocks it).
        previous = signal.getsignal(signal.SIGINT)
        ignore = previous is not None and threading.current_thread() is threading.main_thread()
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        if ignore:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            with _environment(_WORKER_ENV):
                results = pool.map(_worker, jobs)
        finally:
            if ignore:
                signal.signal(signal.SIGINT, previous)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a pending Ctrl-C is delivered here
        parts = list(results)
    except BaseException:
        # interrupted, or a worker failed: end the other workers now rather than wait for their training
        # (the executor has no public call for it before Python 3.14's terminate_workers)
        for process in list((pool._processes or {}).values()):
            process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return History.concatenate(parts)
