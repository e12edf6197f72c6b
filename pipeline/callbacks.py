"""Hydra callbacks of the pipeline apps (installed once, in ``conf/config.yaml``)."""

from __future__ import annotations

from pathlib import Path

from hydra.experimental.callback import Callback


class FreshOutputDir(Callback):
    """Refuse to start a run or a sweep in a directory that already holds one.

    Hydra writes ``.hydra/`` into the run directory before the task starts, so the
    refusal has to come earlier, here, for the refused run to touch nothing. Hydra
    turns an exception raised in a callback into a warning and carries on;
    SystemExit is no Exception, so it stops the run before any job starts.
    """

    def on_run_start(self, config, **kwargs) -> None:
        run_dir = Path(str(config.hydra.run.dir))
        if (run_dir / ".hydra").exists():
            raise SystemExit(f"error: run directory {run_dir} already holds a run; remove it or choose another "
                             "one with hydra.run.dir=...")

    def on_multirun_start(self, config, **kwargs) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        jobs = [p.parent for p in sweep_dir.glob("**/.hydra")] if sweep_dir.is_dir() else []
        if (sweep_dir / "multirun.yaml").exists() or jobs:
            raise SystemExit(f"error: sweep directory {sweep_dir} already holds a sweep ({len(jobs)} job dirs); "
                             "remove it or choose another one with hydra.sweep.dir=...")
