"""Sweep jobs: the record each job of a Hydra multirun keeps in its directory, and resuming from it."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from pipeline.core.config import RunConfig
from pipeline.core.io import Folder, atomic_write, json_bytes

log = logging.getLogger("zpolicy")

JOB_RECORD = "job.json"  # in each sweep job's directory: its overrides, and whether it finished


def _sweep_job(run_cfg: RunConfig) -> dict | None:
    """The job's identity when this is a job of a Hydra multirun writing into its job directory."""
    if run_cfg.out_dir is not None:
        return None
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    hc = HydraConfig.get()
    if hc.mode != RunMode.MULTIRUN:
        return None
    from pipeline.core.callbacks import without_resume

    return {"num": int(hc.job.num), "overrides": without_resume(hc.overrides.task)}


def _write_job(folder: Path, job: dict, complete: bool) -> None:
    atomic_write(Path(folder) / JOB_RECORD, json_bytes({**job, "complete": complete}))


def resume_job(out: Folder, job: dict, resume: bool) -> bool:
    """Whether a sweep job runs: False when resuming and its directory holds its complete result.

    A job directory records the job's overrides when it starts and marks them complete when it
    finished (``job.json``). When resuming, a complete job with the same overrides and all of
    its outputs is kept; an incomplete one has its partial outputs (which it wrote itself)
    removed and runs again. A directory whose record names other overrides, or that holds
    outputs with no record, is refused: its results were not produced by this job.
    """
    record_path = out.root / JOB_RECORD
    present = [n for n in out.declared or () if (out.root / n).exists()]
    if not record_path.exists():
        if present:
            raise FileExistsError(f"{out.root} holds {', '.join(present)} but no {JOB_RECORD}: not written by this "
                                  "sweep's job; remove them or resume elsewhere")
        return True
    if not resume:
        return True  # fresh sweep: check_fresh refuses anything already there
    try:
        record = json.loads(record_path.read_text())
        old, complete = list(record["overrides"]), bool(record["complete"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ValueError(f"{record_path} is unreadable ({err}); remove the job directory {out.root} to rerun it") \
            from None
    if sorted(old) != sorted(job["overrides"]):
        raise ValueError(f"{out.root} holds the job {' '.join(old)}, but job {job['num']} of this sweep is "
                         f"{' '.join(job['overrides'])}; the sweep changed: start it in a new directory")
    if complete and len(present) == len(out.declared or ()):
        log.info("job %d (%s): complete, kept", job["num"], " ".join(old))
        return False
    for name in present:
        (out.root / name).unlink()
    log.info("job %d (%s): %s, running it again", job["num"], " ".join(old),
             "outputs missing" if complete else "did not finish")
    return True
