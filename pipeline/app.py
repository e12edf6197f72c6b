"""What every stage shares: the Hydra entry point, one-line config errors, logging, folders, timings.

A stage is ``@stage("name", outputs=...)`` over a function of a :class:`Run`. Run by
DVC, the app reads ``params.yaml`` (``--config-dir . --config-name params``) and
``dvc.yaml`` gives it ``in_dir=`` / ``out_dir=`` / ``timings=``; run by hand, it composes
``conf/`` and writes only into its own (timestamped) Hydra run or sweep directory.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import re
import sys
import time
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from pipeline import experiments, numerics
from zpolicy import lifeline
from pipeline.config import ConfigError, RunConfig, plain, typed
from pipeline.io import ROOT, Folder, atomic_write, json_bytes

CONF = ROOT / "conf"
SECTIONS = ("plant", "policy", "learner", "learners", "train", "demo", "imitate", "generalise", "anchor",
            "evaluate")
_SHORT = re.compile(r"^([+~]{0,2})(" + "|".join(SECTIONS) + r")([.=])")
log = logging.getLogger("zpolicy")
_WHOLE_PIPELINE = ("report", "gym_metrics")  # stages that are not run per experiment
_NO_EXPERIMENT = ("gym_metrics",)  # ... and of those, the ones that type no experiment's section
# ... and those that type the experiments with code of their own only (the configured ones come in through
# their stages' outputs, so that a new configured plant changes none of this stage's params)
_OWN_CODE_ONLY = ("report",)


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
            # re.sub calls the lambda at once, in this iteration: no late binding
            new = _SHORT.sub(lambda m: f"{m.group(1)}{prefix}{m.group(3)}", arg)  # noqa: B023
        else:
            # re.sub calls the lambda at once, in this iteration: no late binding
            new = _SHORT.sub(lambda m: f"{m.group(1)}{prefix}{m.group(2)}{m.group(3)}", arg)  # noqa: B023
        out.append(new)
        typed_as[new.split("=", 1)[0].lstrip("+~")] = arg.split("=", 1)[0].lstrip("+~")
    return out, typed_as


def _precheck(argv: list) -> None:
    """Compose and type a single run's config before Hydra starts, so that a mistake is one line and
    Hydra creates no run directory. A multirun's jobs are checked by each job (``task``)."""
    takes_value = ("--config-dir", "-cd", "--config-name", "-cn", "--config-path", "-cp", "--info", "-i",
                   "--experimental-rerun", "--package", "-p")
    _check_overrides([arg for i, arg in enumerate(argv)
                      if not (arg.startswith("-") or (i > 0 and argv[i - 1] in takes_value))])
    if any(a.startswith("-") for a in argv):
        return  # multirun, --help, --cfg, --config-dir ...: Hydra's own handling
    overrides = [a for a in argv if not a.startswith(("hydra.", "hydra/", "+hydra", "~hydra"))]
    load(compose_config(overrides))


def compose_config(overrides=()):
    """``conf/`` composed with ``overrides`` (Hydra's compose API: no run directory, no logging set up).

    Raises
    ------
    ConfigError
        One line for what Hydra or OmegaConf refused: an option a group does not have (naming the
        group and its options), a key the config does not have, a malformed override.
    """
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    overrides = list(overrides)
    _check_overrides(overrides)
    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return compose(config_name="config", overrides=overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as err:
        raise ConfigError(_composition_error(err, overrides)) from None


def _check_overrides(overrides: list) -> None:
    """Raise ConfigError quoting the first override Hydra's grammar does not parse."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    for arg in overrides:
        try:
            parser.parse_overrides([arg])
        except HydraException as err:
            raise ConfigError(f"override {arg!r} is malformed: {' '.join(str(err).split())}") from None


def _group_options(group: str) -> list:
    """The options of the config group ``group`` of ``conf/`` (its YAML files), [] if it is none."""
    folder = CONF / group
    return sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []


def _composition_error(err: Exception, overrides: list) -> str:
    """Hydra's or OmegaConf's error as one line naming the key (or group) as typed."""
    from hydra.errors import MissingConfigException

    text = " ".join(str(err).split())
    typed_keys = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    missing = getattr(err, "missing_cfg_file", None) if isinstance(err, MissingConfigException) else None
    if missing and "/" in missing:
        group, option = missing.rsplit("/", 1)
        key = next((k for k in typed_keys if k.split("@", 1)[0] == group), group)
        options = list(err.options or []) or _group_options(group)
        return f"{key}: no option {option!r}" + (f"; options: {', '.join(options)}" if options else "")
    unknown = re.match(r"Could not override '([^']+)'", text)
    if unknown:
        key = unknown.group(1)
        if "No match in the defaults list" in text and _group_options(key):
            return (f"{key}: a config group with no default here; add one with +{key}=<option> (options: "
                    f"{', '.join(_group_options(key))})")
        return (f"{key} is not a config key (`python -m pipeline.<stage> --help`; README, "
                "\"Configuration reference\")")
    return text.split(" Config search path:", 1)[0]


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


def load(cfg, only_run_experiment: bool = False, no_experiment: bool = False,
         own_code_only: bool = False) -> tuple[RunConfig, dict]:
    """The whole composed config, typed: the run keys and every experiment's section.

    With ``only_run_experiment``, only the section of ``exp`` is typed (and only its module
    imported): what a stage of one experiment runs on, so that its import closure, and so its
    ``dvc.yaml`` deps, hold no other experiment's code. The others are checked by
    ``python -m pipeline.compose --check`` (``make repro``) and by every hand run.
    """
    root = plain(cfg)
    if not isinstance(root, dict):
        raise ConfigError(f"the config must be a mapping, got {type(root).__name__}")
    fields = set(RunConfig.__dataclass_fields__)
    # the experiments are the sections of the composed config (a mapping with a plant), not a list read from conf/
    names = [k for k, v in root.items() if k not in fields and isinstance(v, dict) and "plant" in v]
    unknown = sorted(set(root) - fields - set(names))
    if unknown:
        raise ConfigError(f"{unknown[0]} is not a config key (top-level keys: "
                          f"{', '.join(list(RunConfig.__dataclass_fields__) + names)}; an experiment's section "
                          "has a plant)")
    run = typed(RunConfig, {k: v for k, v in root.items() if k not in names}, "")
    if run.exp not in names:
        raise ConfigError(f"exp must be one of {', '.join(names)}, got {run.exp!r}")
    wanted = [n for n in names if (not only_run_experiment or n == run.exp)
              and not (own_code_only and experiments.is_configured(n))]
    sections = {} if no_experiment else {n: experiments.experiment_class(n).parse(root[n], n) for n in wanted}
    configured = [n for n in names if experiments.is_configured(n)]
    for n in configured:
        if n not in run.configured:
            raise ConfigError(f"configured.{n} is missing: conf/experiment/{n}.yaml has no module of its own, so its "
                              f"defaults list must begin with `- /registry@_global_.configured.{n}: configured` "
                              "(dvc.yaml's model stages run over the keys of configured)")
    for n, entry in run.configured.items():
        if n not in configured:
            raise ConfigError(f"configured.{n}: {n!r} is not an experiment without a module of its own "
                              f"({', '.join(configured) or 'there is none'}); its registry line names another "
                              "experiment")
        if entry != {"kind": "configured"}:
            raise ConfigError(f"configured.{n} must be the registry entry {{kind: configured}} "
                              f"(conf/registry/configured.yaml), got {entry!r}")
    if run.variant is not None and run.exp in sections and run.variant not in sections[run.exp].learners:
        raise ConfigError(f"variant {run.variant!r} is not one of {run.exp}.learners: "
                          f"{', '.join(sections[run.exp].learners)}")
    return run, sections


def _output_folder(run: RunConfig, declared) -> Folder:
    if run.out_dir is not None:
        return Folder(Path(run.out_dir), declared)
    from hydra.core.hydra_config import HydraConfig

    return Folder(Path(HydraConfig.get().runtime.output_dir), declared)


def _help_experiments(*, _root_) -> str:
    """``${zpolicy_experiments:}`` in ``--help``: every experiment of the registry and its learners."""
    rows = []
    for n in experiments.names():
        section = _root_.get(n) or {}
        learners = ", ".join(section.get("learners", {}) or {}) or "none"
        kind = "configured, conf/experiment/" + n + ".yaml" if experiments.is_configured(n) else "its own module"
        rows.append(f"{n} ({kind}; learners {learners})")
    return "\n".join(f"{'':29}{r}" for r in rows).lstrip()


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("zpolicy_experiments"):
        OmegaConf.register_new_resolver("zpolicy_experiments", _help_experiments)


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
                _precheck(argv)
            except ConfigError as err:
                _fail(f"error: {_as_typed(str(err), typed_as)}", 2)
            except KeyboardInterrupt:
                _interrupted(name, None)
            # the job is named after the stage (log file <stage>.log, outputs/<stage>/...)
            sys.argv = [sys.argv[0]] + argv + [f"hydra.job.name={name}"]
            _register_resolvers()
            try:
                hydra.main(config_path=str(CONF), config_name="config", version_base="1.3")(task)()
            except KeyboardInterrupt:  # before the task started (the task reports its own)
                _interrupted(name, None)

        main.__doc__ = fn.__doc__
        return main

    return decorate


_TYPED_AS: dict = {}


def _report_numerics(stage_name: str) -> None:
    """One line: the pinned kernels the stage runs on, or, once, why the pin does not hold here."""
    current = numerics.state()
    problems = numerics.check(current)
    if problems:
        log.warning("warning: %s: numerics not pinned (%s); results may differ in the last digits from the "
                    "committed ones", stage_name, "; ".join(problems))
    else:
        log.info("numerics: %s", numerics.describe(current))


def _fail(message: str, status: int):
    """One line on stderr and the exit status; SystemExit passes through Hydra's error report."""
    print(message, file=sys.stderr, flush=True)
    raise SystemExit(status)


def _one_line(err: BaseException) -> str:
    """An error's message on one line; a KeyError's names its kind (its message is only the key)."""
    text = f"KeyError: {err}" if isinstance(err, KeyError) else str(err)
    return " ".join(text.split()) or type(err).__name__


def _interrupted(name: str, run: Run | None):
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
    record = {"stage": label, "seconds": round(seconds, 3), "finished": finished, "numerics": numerics.state()}
    if run.timings is not None:
        run.timings.mkdir(parents=True, exist_ok=True)
        atomic_write(run.timings / f"{label}.json", json_bytes(record))
    elif run.config.out_dir is None:
        atomic_write(run.out.root / "timings.json", json_bytes(record))


def read_timings(folder: Path) -> list[dict]:
    """Every timing record in ``folder`` (``make timings``)."""
    return [json.loads(p.read_text()) for p in sorted(Path(folder).glob("*.json"))]

