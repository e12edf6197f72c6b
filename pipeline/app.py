"""What every stage shares: the Hydra entry point, one-line config errors, logging, folders, timings.

A stage is ``@stage("name", outputs=...)`` over a function of a :class:`Run`. Run by
DVC, the app reads ``params.yaml`` (``--config-dir . --config-name params``) and
``dvc.yaml`` gives it ``in_dir=`` / ``out_dir=`` / ``timings=``; run by hand, it composes
``conf/`` and writes only into its own (timestamped) Hydra run or sweep directory.
"""

from __future__ import annotations

import json
import logging
import os
import re
import sys
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from pipeline import experiments
from zpolicy import lifeline
from pipeline.config import ConfigError, RunConfig, plain, typed
from pipeline.io import ROOT, Folder, atomic_write, json_bytes

CONF = ROOT / "conf"
SECTIONS = ("plant", "policy", "learner", "learners", "train", "demo", "imitate", "generalise", "anchor",
            "evaluate")
_SHORT = re.compile(r"^([+~]{0,2})(" + "|".join(SECTIONS) + r")([.=])")
log = logging.getLogger("zpolicy")
_WHOLE_PIPELINE = ("report",)  # stages that are not run per experiment


def default_variant(exp: str, argv: list) -> str | None:
    """The learner a hand run trains: ``variant=`` if given, else the experiment's first learner."""
    for arg in argv:
        if arg.startswith("variant=") and arg.split("=", 1)[1] not in ("", "null"):
            return arg.split("=", 1)[1]
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"exp={exp}"])
    names = list(cfg[exp]["learners"]) if exp in cfg and "learners" in cfg[exp] else []
    return names[0] if names else None


def expand_shorthand(argv: list) -> tuple[list, dict]:
    """``learner.alpha=0`` means ``<exp>.learners.<variant>.alpha=0``, ``policy.sigma=1`` ``<exp>.policy.sigma=1``.

    Returns the expanded arguments and a map from each expanded key to the one typed.
    """
    exp = "cartpole"
    for arg in argv:
        if arg.startswith("exp="):
            exp = arg.split("=", 1)[1]
    out, typed_as = [], {}
    variant = None
    for arg in argv:
        match = _SHORT.match(arg)
        if not match:
            out.append(arg)
            continue
        prefix = f"{exp}."
        if match.group(2) == "learner":
            variant = variant or default_variant(exp, argv)
            if variant is not None and any(c in variant for c in ",()[]*"):
                raise ConfigError(f"{arg.split('=', 1)[0]}: the learner. shorthand needs one variant, got "
                                  f"variant={variant}; with a sweep over variants write the full keys "
                                  f"{exp}.learners.<name>.<key>")
            prefix = f"{exp}.learners.{variant}"
            new = _SHORT.sub(lambda m: f"{m.group(1)}{prefix}{m.group(3)}", arg)
        else:
            new = _SHORT.sub(lambda m: f"{m.group(1)}{prefix}{m.group(2)}{m.group(3)}", arg)
        out.append(new)
        typed_as[new.split("=", 1)[0].lstrip("+~")] = arg.split("=", 1)[0].lstrip("+~")
    return out, typed_as


def _precheck(argv: list) -> None:
    """Compose and type a single run's config before Hydra starts, so that a mistake is one line and
    Hydra creates no run directory. A multirun's jobs are checked by each job (``task``)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    parser = OverridesParser.create()
    takes_value = ("--config-dir", "-cd", "--config-name", "-cn", "--config-path", "-cp", "--info", "-i",
                   "--experimental-rerun", "--package", "-p")
    for i, arg in enumerate(argv):
        if arg.startswith("-") or (i > 0 and argv[i - 1] in takes_value):
            continue
        try:
            parser.parse_overrides([arg])
        except HydraException as err:
            raise ConfigError(f"override {arg!r} is malformed: {' '.join(str(err).split())}") from None
    if any(a.startswith("-") for a in argv):
        return  # multirun, --help, --cfg, --config-dir ...: Hydra's own handling
    overrides = [a for a in argv if not a.startswith(("hydra.", "hydra/", "+hydra", "~hydra"))]
    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            cfg = compose(config_name="config", overrides=overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as err:
        text = " ".join(str(err).split())
        unknown = re.match(r"Could not override '([^']+)'", text)
        if unknown:
            text = (f"{unknown.group(1)} is not a config key (`python -m pipeline.<stage> --help`; README, "
                    "\"Configuration reference\")")
        raise ConfigError(text) from None
    load(cfg)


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
        return experiments.get(name)(self.sections[name], self.config.seed)

    @property
    def progress(self) -> bool:
        """Progress bars only when asked for and on a terminal (DVC logs get no escape codes)."""
        return bool(self.config.progress) and sys.stderr.isatty()

    def label(self) -> str:
        """``train@cartpole-reg``, ``render@robot``, ``report``: the stage module, @ the experiment (and learner,
        for the stages run once per learner)."""
        if self.stage in _WHOLE_PIPELINE:
            return self.stage
        if self.stage in ("train", "evaluate"):
            return f"train@{self.config.exp}-{self.experiment.learner(self.config.variant)[0]}"
        return f"{self.stage}@{self.config.exp}"

    def require_inputs(self, what: str) -> Folder:
        if self.inputs is None:
            raise ConfigError(f"in_dir is not set: stage {self.stage} reads {what}; pass in_dir=<folder> "
                              "(e.g. in_dir=data/cartpole after `dvc repro`)")
        return self.inputs


def load(cfg) -> tuple[RunConfig, dict]:
    """The whole composed config, typed: the run keys and every experiment's section."""
    root = plain(cfg)
    if not isinstance(root, dict):
        raise ConfigError(f"the config must be a mapping, got {type(root).__name__}")
    names = experiments.names()
    unknown = sorted(set(root) - set(RunConfig.__dataclass_fields__) - set(names))
    if unknown:
        raise ConfigError(f"{unknown[0]} is not a config key (top-level keys: "
                          f"{', '.join(list(RunConfig.__dataclass_fields__) + names)})")
    run = typed(RunConfig, {k: v for k, v in root.items() if k not in names}, "")
    missing = [n for n in names if n not in root]
    if missing:
        raise ConfigError(f"{missing[0]} is missing: the config has no section for experiment {missing[0]!r}")
    if run.exp not in names:
        raise ConfigError(f"exp must be one of {', '.join(names)}, got {run.exp!r}")
    sections = {n: experiments.get(n).parse(root[n], n) for n in names}
    if run.variant is not None and run.variant not in sections[run.exp].learners:
        raise ConfigError(f"variant {run.variant!r} is not one of {run.exp}.learners: "
                          f"{', '.join(sections[run.exp].learners)}")
    return run, sections


def _output_folder(run: RunConfig, declared) -> Folder:
    if run.out_dir is not None:
        return Folder(Path(run.out_dir), declared)
    from hydra.core.hydra_config import HydraConfig

    return Folder(Path(HydraConfig.get().runtime.output_dir), declared)


def stage(name: str, outputs):
    """Turn ``fn(run)`` into the Hydra app of stage ``name``.

    ``outputs``: the file names the stage writes under ``out_dir``, or a function of the
    experiment class giving them. Every config mistake ends the app with one line
    ``error: <key>: <what>`` on stderr and exit status 2; a failed stage with exit 1.
    """
    import hydra

    def decorate(fn):
        def task(cfg) -> None:
            if not logging.getLogger().handlers:
                logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stdout)
            start = time.perf_counter()
            lifeline.watch_parent()  # no orphan when dvc, a launcher or the shell dies
            try:
                run = _prepare(name, outputs, cfg)
                if run is None:
                    return  # a resumed sweep's job that had finished
                fn(run)
            except ConfigError as err:
                _fail(f"error: {_as_typed(str(err), _TYPED_AS)}", 2)
            except (FileExistsError, FileNotFoundError, ValueError) as err:
                if os.environ.get("HYDRA_FULL_ERROR") == "1":
                    raise
                _fail(f"error: {name}: {err} (HYDRA_FULL_ERROR=1 shows the traceback)", 1)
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
                _precheck(argv)
            except ConfigError as err:
                _fail(f"error: {_as_typed(str(err), typed_as)}", 2)
            # the job is named after the stage (log file <stage>.log, outputs/<stage>/...)
            sys.argv = [sys.argv[0]] + argv + [f"hydra.job.name={name}"]
            hydra.main(config_path=str(CONF), config_name="config", version_base="1.3")(task)()

        main.__doc__ = fn.__doc__
        return main

    return decorate


_TYPED_AS: dict = {}


def _fail(message: str, status: int):
    """One line on stderr and the exit status; SystemExit passes through Hydra's error report."""
    print(message, file=sys.stderr, flush=True)
    raise SystemExit(status)


def _prepare(name: str, outputs, cfg) -> Run | None:
    run_cfg, sections = load(cfg)
    exp_cls = experiments.get(run_cfg.exp)
    declared = outputs(exp_cls) if callable(outputs) else outputs
    out = _output_folder(run_cfg, declared)
    job = _sweep_job(run_cfg)
    if job is not None and not resume_job(out, job, run_cfg.resume):
        return None
    out.check_fresh()
    if job is not None:
        _write_job(out.root, job, complete=False)
    inputs = Folder(Path(run_cfg.in_dir), hint="run `dvc repro` first") if run_cfg.in_dir else None
    timings = Path(run_cfg.timings) if run_cfg.timings else None
    return Run(name, run_cfg, sections, plain(cfg), out, inputs, timings, job)


# ------------------------------------------------------------------------------------------ sweep jobs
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
    from pipeline.callbacks import without_resume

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


def _as_typed(text: str, typed_as: dict) -> str:
    """Name the key as the user typed it too (``learner.alpha``) when the shorthand expanded it."""
    for full, short in typed_as.items():
        if short == full or full not in text:
            continue
        if f"'{full}=" in text:  # a quoted override: show it as typed, and its full key
            text = text.replace(f"'{full}=", f"'{short}=", 1)
            return text.replace(" is malformed:", f" is malformed (full key {full}):", 1)
        return re.sub(re.escape(full) + r"(?![=\w])", f"{full} (given as {short})", text, count=1)
    return text


def _record_time(run: Run, seconds: float) -> None:
    """Wall time: logged, and written where no stage reads it and DVC hashes nothing."""
    label = run.label()
    log.info("%s: %.1f s", label, seconds)
    finished = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime())
    record = {"stage": label, "seconds": round(seconds, 3), "finished": finished}
    if run.timings is not None:
        run.timings.mkdir(parents=True, exist_ok=True)
        atomic_write(run.timings / f"{label}.json", json_bytes(record))
    elif run.config.out_dir is None:
        atomic_write(run.out.root / "timings.json", json_bytes(record))


def read_timings(folder: Path) -> list[dict]:
    """Every timing record in ``folder`` (``make timings``)."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*.json"))]

