"""Hydra callbacks of the pipeline apps (installed once, in ``conf/config.yaml``)."""

from __future__ import annotations

import fcntl
import os
import socket
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import OmegaConf

CLAIM = ".claim"  # the lock file a run or sweep holds in its directory while it runs
_held: list = []  # open claim files: the lock lasts as long as the process


def claim(folder: Path, what: str) -> None:
    """Take ``folder`` for this process: an exclusive ``flock`` on ``folder/.claim``, held until exit.

    The kernel drops the lock when the process ends, however it ends, so a killed run
    leaves no stale claim. Raises SystemExit (one line) when another live process holds it, or
    when the folder cannot be created or written into.
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / CLAIM, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as err:
        raise SystemExit(f"error: {what} directory {folder} is not writable ({err.strerror or err}); choose another "
                         f"one with hydra.{what}.dir=...") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 4096, 0).decode(errors="replace").strip() or "another process"
        os.close(fd)
        raise SystemExit(f"error: {what} directory {folder} is in use by {holder}; wait for it or choose another "
                         "directory") from None
    _held.append(fd)


def _sign(fd: int) -> None:
    """Write who holds the claim into it (after the checks: a refused run changes nothing)."""
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}: {' '.join(sys.argv)}\n".encode(), 0)


def without_resume(overrides) -> list:
    """The overrides that define the jobs: all but ``resume=``."""
    return [str(o) for o in overrides if not str(o).lstrip("+~").startswith("resume=")]


class FreshOutputDir(Callback):
    """Claim the run or sweep directory, and refuse one that already holds a run or sweep.

    Hydra writes ``.hydra/`` into the run directory before the task starts, so both have to
    happen earlier, here, for a refused run to touch nothing. The claim (:func:`claim`) makes
    the check and the start one step: two runs started together cannot both pass it. Hydra
    turns an exception raised in a callback into a warning and carries on; SystemExit is no
    Exception, so it stops the run before any job starts.

    A sweep started again with ``resume=true`` and the same overrides is taken up where it
    stopped: each job with a complete result is kept, the others run again
    (:func:`pipeline.core.app.resume_job`).
    """

    def on_run_start(self, config, **kwargs) -> None:
        if config.get("resume"):
            raise SystemExit("error: resume=true resumes a sweep (-m); a single run has nothing to resume")
        if config.hydra.output_subdir is None:
            return  # a DVC stage: Hydra writes nothing into the run directory (outputs go to out_dir)
        run_dir = Path(str(config.hydra.run.dir))
        claim(run_dir, "run")
        if (run_dir / ".hydra").exists():
            raise SystemExit(f"error: run directory {run_dir} already holds a run; remove it or choose another "
                             "one with hydra.run.dir=...")
        _sign(_held[-1])

    def on_multirun_start(self, config, **kwargs) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        held = sweep_dir.is_dir() and ((sweep_dir / "multirun.yaml").exists()
                                       or any(sweep_dir.glob("**/.hydra")))
        claim(sweep_dir, "sweep")
        if not held:
            _sign(_held[-1])
            return
        jobs = [p.parent for p in sweep_dir.glob("**/.hydra")]
        if not config.get("resume"):
            raise SystemExit(f"error: sweep directory {sweep_dir} already holds a sweep ({len(jobs)} job dirs); add "
                             "resume=true to rerun the jobs that did not finish, or remove it, or choose another "
                             "one with hydra.sweep.dir=...")
        before = sweep_dir / "multirun.yaml"
        if not before.exists():
            raise SystemExit(f"error: sweep directory {sweep_dir} has job dirs but no multirun.yaml; it was not "
                             "started by a sweep and cannot be resumed")
        old = without_resume(OmegaConf.load(before).hydra.overrides.task)
        new = without_resume(config.hydra.overrides.task)
        if sorted(old) != sorted(new):
            raise SystemExit(f"error: the sweep in {sweep_dir} was started with the overrides {' '.join(old)}, not "
                             f"{' '.join(new)}; resume it with the same overrides, or start a new sweep elsewhere")
        _sign(_held[-1])
        print(f"resuming the sweep in {sweep_dir} ({len(jobs)} job dirs): jobs with a complete result are kept",
              file=sys.stderr, flush=True)
