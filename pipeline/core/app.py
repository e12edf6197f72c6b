"""What every stage shares: the Hydra entry point, one-line config errors, logging, folders, timings.

The config itself is made in :mod:`pipeline.core.composition`; sweep jobs' records are :mod:`pipeline.core.jobs`.

A stage is ``@stage("name", outputs=...)`` over a function of a :class:`Run`. Run by
DVC, the app reads ``params.yaml`` (``--config-dir . --config-name params``) and
``dvc.yaml`` gives it ``in_dir=`` / ``out_dir=`` / ``timings=``; run by hand, it composes
``conf/`` and writes only into its own (timestamped) Hydra run or sweep directory.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import sys
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Iterator, NoReturn

from pipeline import experiments
from pipeline.core import dep_links, numerics
from zpolicy import lifeline
from pipeline.core.composition import (  # noqa: F401  (CONF, ROOT, compose_config, load ...: pipeline.core.app's API too)
    CONF,
    ROOT,
    SECTIONS,
    _as_typed,
    _precheck,
    _register_resolvers,
    compose_config,
    default_variant,
    expand_shorthand,
    load,
)
from pipeline.core.config import ConfigError, RunConfig, plain
from pipeline.core.io import Folder, atomic_write, json_bytes
from pipeline.core.jobs import JOB_RECORD, _sweep_job, _write_job, resume_job  # noqa: F401  (pipeline.core.app.resume_job)

log = logging.getLogger("zpolicy")
_WHOLE_PIPELINE = ("report", "gym_metrics")  # stages that are not run per experiment
_NO_EXPERIMENT = ("gym_metrics",)  # ... and of those, the ones that type no experiment's section
# ... and those that type the experiments with code of their own only (the configured ones come in through
# their stages' outputs, so that a new configured plant changes none of this stage's params)
_OWN_CODE_ONLY = ("report",)


@dataclass
class Run:
    """One stage run: the typed config, its experiment object and its folders."""

    stage: str
    config: RunConfig
    sections: dict
    params: dict
    out: Folder
    inputs: Folder | None
    timings: Path | None
    job: dict | None = None  # a sweep job's number and overrides (None outside a multirun)

    @cached_property
    def experiment(self):
        name = self.config.exp
        return experiments.experiment_class(name)(self.sections[name], self.config.seed)

    @property
    def progress(self) -> bool:
        """Progress bars only when asked for and on a terminal (DVC logs get no escape codes)."""
        return bool(self.config.progress) and sys.stderr.isatty()

    def label(self) -> str:
        """``train@cartpole-reg``, ``evaluate@robot-enac``, ``render@robot``, ``report``: the stage module, @ the
        experiment (and learner, for the stages run once per learner)."""
        if self.stage in _WHOLE_PIPELINE:
            return self.stage
        if self.stage in ("train", "evaluate"):
            return f"{self.stage}@{self.config.exp}-{self.experiment.learner(self.config.variant)[0]}"
        return f"{self.stage}@{self.config.exp}"

    def require_inputs(self, what: str) -> Folder:
        if self.inputs is None:
            raise ConfigError(f"in_dir is not set: stage {self.stage} reads {what}; pass in_dir=<folder> "
                              "(e.g. in_dir=data/cartpole after `dvc repro`)")
        return self.inputs


def _output_folder(run: RunConfig, declared) -> Folder:
    if run.out_dir is not None:
        return Folder(Path(run.out_dir), declared)
    from hydra.core.hydra_config import HydraConfig

    return Folder(Path(HydraConfig.get().runtime.output_dir), declared)


def stage(name: str, outputs):
    """Turn ``fn(run)`` into the Hydra app of stage ``name``.

    ``outputs``: the file names the stage writes under ``out_dir``, or a function of the
    experiment class giving them. Every config mistake ends the app with one line
    ``error: <key>: <what>`` on stderr and exit status 2; a failed stage (``OSError``, such as an
    output folder that is not writable, found before any work; ``ValueError``; ``KeyError``) with
    ``error: <stage>: <what>`` and exit status 1 (``HYDRA_FULL_ERROR=1`` shows the traceback
    instead); Ctrl-C with ``interrupted: <stage@exp>; nothing written to <out_dir>`` and exit
    status 130, after removing the outputs the stage had written.
    """
    import hydra

    def decorate(fn):
        def task(cfg) -> None:
            if not logging.getLogger().handlers:
                logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout)
            start = time.perf_counter()
            _report_numerics(name)
            lifeline.watch_parent()  # no orphan when dvc, a launcher or the shell dies
            run = None
            try:
                run = _prepare(name, outputs, cfg)
                if run is None:
                    return  # a resumed sweep's job that had finished
                fn(run)
            except KeyboardInterrupt:
                _interrupted(name, run)
            except ConfigError as err:
                _fail(f"error: {_as_typed(str(err), _TYPED_AS)}", 2)
            except AttributeError as err:
                # a step the experiment does not configure (no method, no config section): one line, exit 2
                exp = None if run is None else run.__dict__.get("experiment")
                if exp is None or not (err.obj is exp or dataclasses.is_dataclass(err.obj)):
                    raise
                _fail(f"error: {name}: experiment {exp.name!r} does not configure this stage (it has no "
                      f"{err.name!r}); its stages: dvc.yaml's entries for {exp.name}", 2)
            except (OSError, ValueError, KeyError) as err:  # OSError: FileExistsError, PermissionError, ...
                if os.environ.get("HYDRA_FULL_ERROR") == "1":
                    raise
                _fail(f"error: {name}: {_one_line(err)} (HYDRA_FULL_ERROR=1 shows the traceback)", 1)
            _record_time(run, time.perf_counter() - start)
            if run.job is not None:
                _write_job(run.out.root, run.job, complete=True)

        task.__name__ = fn.__name__
        task.__doc__ = fn.__doc__

        def main():
            typed_as = {}
            try:
                argv, typed_as = expand_shorthand(sys.argv[1:])
                _TYPED_AS.update(typed_as)
                # the job is named after the stage (log file <stage>.log, outputs/<stage>/...)
                argv.append(f"hydra.job.name={name}")
                unset = mode_is_unset(argv)
                # the check composes what Hydra's run composes next (hydra.mode=RUN added where Hydra finds no
                # mode), so that Hydra's run is handed that composition (pipeline.core.composition_cache)
                _precheck([*argv, "hydra.mode=RUN"] if unset else argv)
            except ConfigError as err:
                _fail(f"error: {_as_typed(str(err), typed_as)}", 2)
            except KeyboardInterrupt:
                _interrupted(name, None)
            sys.argv = [sys.argv[0]] + argv
            _register_resolvers()
            try:
                with _no_mode_probe(unset):
                    hydra.main(config_path=str(CONF), config_name="config", version_base="1.3")(task)()
            except KeyboardInterrupt:  # before the task started (the task reports its own)
                _interrupted(name, None)

        main.__doc__ = fn.__doc__
        return main

    return decorate


_TYPED_AS: dict = {}


def mode_is_unset(argv: list, cwd: Path | None = None) -> bool:
    """Whether Hydra's probe of the run mode can only find none: no override names ``hydra.mode`` (or ``hydra``),
    and the primary config is ``conf/config`` (no ``hydra.mode`` in ``conf/``: tests/test_app_mode.py) or DVC's
    ``--config-dir <dir> --config-name params`` whose file has no ``hydra`` and no ``defaults`` key."""
    options = [a for a in argv if a.startswith("-")]
    if options not in ([], ["-m"], ["--multirun"]):
        dvc = len(argv) >= 4 and argv[0] == "--config-dir" and argv[2:4] == ["--config-name", "params"]
        if not (dvc and options in (["--config-dir", "--config-name"], ["--config-dir", "--config-name", "-m"])):
            return False
        from omegaconf import DictConfig, OmegaConf

        try:  # loaded as Hydra loads it next (pipeline.core.yaml_loader keeps it: Hydra's load is a copy)
            primary = OmegaConf.load(Path(cwd or os.getcwd()) / argv[1] / "params.yaml")
        except Exception:  # noqa: BLE001  (unreadable or malformed: Hydra reports it in its own words, probe kept)
            return False
        if not isinstance(primary, DictConfig) or "hydra" in primary or "defaults" in primary:
            return False
    keys = [a.split("=", 1)[0].lstrip("+~") for a in argv if not a.startswith("-")]
    return not any(k == "hydra" or k.startswith("hydra.mode") for k in keys)


@contextlib.contextmanager
def _no_mode_probe(unset: bool) -> Iterator[None]:
    """Hydra's probe of the run mode (``Hydra.get_mode`` composes the whole config in MULTIRUN mode to read
    ``hydra.mode``) answered "none" without composing where ``unset`` (:func:`mode_is_unset` of the arguments)
    shows it could find nothing else; Hydra then runs a single run, or a multirun with ``-m``, as after its own
    probe. Anywhere else the probe is Hydra's own."""
    from hydra._internal.hydra import Hydra

    if not unset:
        yield
        return
    probe = Hydra.get_mode
    Hydra.get_mode = _mode_unset  # type: ignore[method-assign]
    try:
        yield
    finally:
        Hydra.get_mode = probe  # type: ignore[method-assign]


def _mode_unset(self: object, config_name: str | None, overrides: list) -> None:
    """What ``Hydra.get_mode`` returns for a config that sets no ``hydra.mode``."""
    return None


def _report_numerics(stage_name: str) -> None:
    """One line: the pinned kernels the stage runs on, or, once, why the pin does not hold here."""
    current = numerics.state()
    problems = numerics.check(current)
    if problems:
        log.warning("warning: %s: numerics not pinned (%s); results may differ in the last digits from the "
                    "committed ones", stage_name, "; ".join(problems))
    else:
        log.info("numerics: %s", numerics.describe(current))


def _fail(message: str, status: int) -> NoReturn:
    """One line on stderr and the exit status; SystemExit passes through Hydra's error report."""
    print(message, file=sys.stderr, flush=True)
    raise SystemExit(status)


def _one_line(err: BaseException) -> str:
    """An error's message on one line; a KeyError's names its kind (its message is only the key)."""
    text = f"KeyError: {err}" if isinstance(err, KeyError) else str(err)
    return " ".join(text.split()) or type(err).__name__


def _interrupted(name: str, run: Run | None) -> NoReturn:
    """Ctrl-C: remove what the stage wrote, say so in one line, exit 130 (128 + SIGINT, as a shell does)."""
    if run is None:
        _fail(f"interrupted: {name}; nothing written", 130)
    run.out.discard()
    try:
        label = run.label()
    except (ConfigError, KeyError, ValueError):
        label = name
    _fail(f"interrupted: {label}; nothing written to {run.out.root}", 130)


def _prepare(name: str, outputs, cfg) -> Run | None:
    if os.environ.get("DVC_ROOT"):  # run by DVC, whose code deps of this stage are deps/<group>/'s links
        found = dep_links.problems(Path(os.environ["DVC_ROOT"]))
        if found:
            raise ValueError(found[0] + (f" (and {len(found) - 1} more)" if len(found) > 1 else ""))
    run_cfg, sections = load(cfg, only_run_experiment=name not in _WHOLE_PIPELINE, no_experiment=name in _NO_EXPERIMENT,
                             own_code_only=name in _OWN_CODE_ONLY)
    declared = outputs(experiments.experiment_class(run_cfg.exp)) if callable(outputs) else outputs
    out = _output_folder(run_cfg, declared)
    out.check_writable()  # before any work: a stage that cannot write would lose it all at the end
    job = _sweep_job(run_cfg)
    if job is not None and not resume_job(out, job, run_cfg.resume):
        return None
    out.check_fresh()
    if job is not None:
        _write_job(out.root, job, complete=False)
    inputs = Folder(Path(run_cfg.in_dir), hint="run `dvc repro` first") if run_cfg.in_dir else None
    timings = Path(run_cfg.timings) if run_cfg.timings else None
    return Run(name, run_cfg, sections, plain(cfg), out, inputs, timings, job)


def _record_time(run: Run, seconds: float) -> None:
    """Wall time: logged, and written where no stage reads it and DVC hashes nothing."""
    label = run.label()
    log.info("%s: %.1f s", label, seconds)
    finished = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime())
    record = {"stage": label, "seconds": round(seconds, 3), "finished": finished, "numerics": numerics.state()}
    if run.timings is not None:
        run.timings.mkdir(parents=True, exist_ok=True)
        atomic_write(run.timings / f"{label}.json", json_bytes(record))
    elif run.config.out_dir is None:
        atomic_write(run.out.root / "timings.json", json_bytes(record))


def read_timings(folder: Path) -> list[dict]:
    """Every timing record in ``folder`` (``make timings``)."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*.json"))]

