"""Read a Hydra sweep directory: the jobs it asked for, the jobs it holds, and their state.

A sweep directory holds ``multirun.yaml`` (written by Hydra's basic sweeper before any job
starts) and one directory per job with ``.hydra/{config,hydra,overrides}.yaml``,
``summary.json``, ``history.npz``, ``train.log`` and, when the stage measured it,
``timings.json`` (``{"stage": ..., "seconds": ...}``).

Every job gets a status:

- ``ok``;
- ``missing``: no job directory, or no readable ``summary.json`` (the job failed or its
  result was removed);
- ``stale``: the job's ``.hydra/overrides.yaml`` differs from what the sweep asked for,
  or disagrees with its ``summary.json``;
- ``extra``: a job directory the sweep did not ask for.

The expected jobs are expanded from ``multirun.yaml`` in the basic sweeper's order, so a job
that never wrote its outputs is listed, never dropped.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import HydraException


@dataclass
class Job:
    """One job of a sweep, as expected by ``multirun.yaml`` and as found on disk."""

    num: int | None
    expected: list[str] | None       # overrides the sweep asked for (None: not in multirun.yaml)
    dir: Path | None = None
    overrides: list[str] | None = None  # the job's .hydra/overrides.yaml (else the expected ones)
    summary: dict | None = None
    history: dict | None = None
    timings: dict | None = None
    status: str = "ok"
    note: str = ""
    same_as: int | None = None       # first earlier job with bit-identical results


def read_yaml(path: Path):
    with open(path) as fh:
        return yaml.safe_load(fh)


def parse_overrides(overrides: list[str]) -> list:
    """Hydra's own parse of command-line overrides (without a config loader)."""
    return OverridesParser.create().parse_overrides(list(overrides))


def overrides_dict(overrides: list[str]) -> dict[str, str]:
    """``key -> value string`` in Hydra's normalisation (so ``1e-4`` and ``0.0001`` agree)."""
    return {o.get_key_element(): o.get_value_element_as_str() for o in parse_overrides(overrides)}


def expand_sweep(overrides: list[str]) -> list[list[str]]:
    """The override lists of jobs 0..N-1, in the order of Hydra's basic sweeper.

    Parameters
    ----------
    overrides : list of str
        The ``hydra.sweeper.params`` entries as ``key=value`` first, then the command-line
        task overrides.

    Returns
    -------
    list of list of str
        One list per job; the cartesian product of the swept values, first key slowest.

    Raises
    ------
    ValueError
        For a sweep the basic sweeper cannot enumerate reproducibly (``interval``,
        ``shuffle``) or one that needs Hydra's config loader (``glob``).

    Notes
    -----
    A key given twice keeps the position of its first occurrence and the value of its last,
    as in the sweeper's ordered dict.
    """
    choices: dict[str, list[str]] = {}
    try:
        parsed = parse_overrides(overrides)
        for o in parsed:
            key = o.get_key_element()
            if not o.is_sweep_override():
                choices[key] = [f"{key}={o.get_value_element_as_str()}"]
                continue
            if getattr(o.value(), "shuffle", False):
                raise ValueError(f"{key}: a shuffled sweep has no reproducible job order")
            choices[key] = [f"{key}={v}" for v in o.sweep_string_iterator()]
    except HydraException as err:
        raise ValueError(f"cannot expand the sweep {overrides}: {err}") from err
    return [list(job) for job in itertools.product(*choices.values())]


def _multirun_hydra(sweep_dir: Path) -> dict | None:
    path = Path(sweep_dir) / "multirun.yaml"
    if not path.exists():
        return None
    return (read_yaml(path) or {}).get("hydra") or {}


def expected_jobs(sweep_dir: Path) -> list[list[str]] | None:
    """The override lists the sweep asked for, or None when ``multirun.yaml`` cannot tell."""
    hydra = _multirun_hydra(sweep_dir)
    if hydra is None:
        return None
    sweeper = hydra.get("sweeper") or {}
    if "basic_sweeper" not in str(sweeper.get("_target_", "basic_sweeper")):
        return None  # another sweeper (optuna, ...) chooses its jobs itself
    params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
    params += list((hydra.get("overrides") or {}).get("task") or [])
    try:
        return expand_sweep(params)
    except ValueError:
        return None


def sweep_command(sweep_dir: Path) -> str:
    """The command line that launched the sweep, from ``multirun.yaml`` ('' if unknown)."""
    hydra = _multirun_hydra(sweep_dir)
    if hydra is None:
        return ""
    over = hydra.get("overrides") or {}
    name = (hydra.get("job") or {}).get("name") or "<app>"
    # hydra.mode and hydra.job.name are set by Hydra and by the stage app, not typed by the user
    args = [a for a in (over.get("hydra") or []) if not a.startswith(("hydra.mode=", "hydra.job.name="))]
    args += list(over.get("task") or [])
    quoted = [f"'{a}'" if any(c in a for c in " ,[]()") else a for a in args]
    return " ".join([f"python -m pipeline.stages.{name} -m", *quoted])


def job_dirs(sweep_dir: Path) -> list[tuple[int | None, Path]]:
    """``(job num, directory)`` for every directory with a ``.hydra/hydra.yaml`` record."""
    found = []
    for record in sorted(Path(sweep_dir).glob("**/.hydra/hydra.yaml")):
        if ".submitit" in record.parts:
            continue
        job_dir = record.parent.parent
        num: int | None
        try:
            num = int(read_yaml(record)["hydra"]["job"]["num"])
        except (KeyError, TypeError, ValueError):
            num = int(job_dir.name) if job_dir.name.isdigit() else None
        found.append((num, job_dir))
    return sorted(found, key=lambda item: (item[0] is None, item[0] or 0, str(item[1])))


def _equal(want, got) -> bool:
    if isinstance(want, (list, tuple)) or isinstance(got, (list, tuple)):
        return (isinstance(want, (list, tuple)) and isinstance(got, (list, tuple)) and len(want) == len(got)
                and all(_equal(a, b) for a, b in zip(want, got)))
    numbers = (int, float)
    if isinstance(want, numbers) and isinstance(got, numbers) and not isinstance(want, bool):
        return math.isclose(float(want), float(got), rel_tol=1e-12, abs_tol=0.0)
    return str(want) == str(got)


def stale_reason(overrides: list[str], summary: dict) -> str:
    """Why a job's overrides disagree with its ``summary.json`` ('' if they agree).

    Checked: ``seed``, ``exp``, ``variant``, ``<exp>.train.runs``, ``<exp>.policy.<field>``
    and ``<exp>.learners.<variant>.<field>`` when ``<variant>`` is the job's variant.
    """
    exp, variant = summary.get("experiment"), summary.get("variant")
    learner, policy = summary.get("learner") or {}, summary.get("policy") or {}
    for o in parse_overrides(overrides):
        key, want = o.get_key_element().lstrip("+~"), o.value()
        parts = key.split(".")
        if key in ("seed", "variant"):
            got = summary.get(key)
        elif key == "exp":
            got = exp
        elif key == f"{exp}.train.runs":
            got = summary.get("runs")
        elif len(parts) == 3 and parts[:2] == [exp, "policy"]:
            got = policy.get(parts[2])
        elif len(parts) == 4 and parts[:3] == [exp, "learners", variant]:
            got = learner.get(parts[3])
        else:
            continue
        if not _equal(want, got):
            return f"{key}={want} in .hydra/overrides.yaml but {got!r} in summary.json"
    return ""


def _load_history(path: Path) -> dict | None:
    if not path.exists():
        return None
    with np.load(path) as history:
        return {k: history[k] for k in history.files}


def _read(job: Job) -> None:
    """Fill in what the job's directory holds, and its status."""
    if job.dir is None:
        job.status, job.note, job.overrides = "missing", "no job directory (the job never started)", job.expected
        return
    notes = [job.note] if job.note else []
    recorded = job.dir / ".hydra" / "overrides.yaml"
    job.overrides = list(read_yaml(recorded) or []) if recorded.exists() else job.expected
    if job.expected is not None and job.overrides is not None \
            and overrides_dict(job.overrides) != overrides_dict(job.expected):
        job.status = "stale"
        notes.append(f"overrides {job.overrides} differ from the sweep's {job.expected}")
    try:
        job.summary = json.loads((job.dir / "summary.json").read_text())
    except FileNotFoundError:
        notes.append("summary.json not found (the job failed or its result was removed)")
    except (OSError, ValueError) as err:
        notes.append(f"summary.json unreadable: {err}")
    if job.summary is None:
        if job.status != "extra":
            job.status = "missing"
        job.note = "; ".join(notes)
        return
    try:
        job.history = _load_history(job.dir / "history.npz")
        if job.history is None:
            notes.append("history.npz not found")
    except (OSError, ValueError) as err:
        notes.append(f"history.npz unreadable: {err}")
    timings = job.dir / "timings.json"
    if timings.exists():
        try:
            job.timings = json.loads(timings.read_text())
        except (OSError, ValueError) as err:
            notes.append(f"timings.json unreadable: {err}")
    if job.status == "ok" and job.overrides is not None:
        why = stale_reason(job.overrides, job.summary)
        if why:
            job.status = "stale"
            notes.append(why)
    job.note = "; ".join(notes)


def _same(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def _fingerprint(job: Job) -> list:
    history = job.history or {}
    if "eval_reward" in history:
        return [history["eval_reward"], history.get("theta", history["eval_reward"])]
    assert job.summary is not None  # mark_duplicates skips the jobs without one
    return [np.array(job.summary.get(k) or [], dtype=float)
            for k in ("eval_reward_initial", "eval_reward_final", "eval_reward_min")]


def mark_duplicates(jobs: list[Job]) -> None:
    """Set ``same_as`` to the first earlier job whose histories are bit-identical."""
    seen: list[tuple[int | None, list]] = []
    for job in jobs:
        if job.summary is None:
            continue
        key = _fingerprint(job)
        job.same_as = next((num for num, other in seen
                            if len(key) == len(other) and all(_same(a, b) for a, b in zip(key, other))), None)
        if job.same_as is None:
            seen.append((job.num, key))


def load(sweep_dir: Path) -> list[Job]:
    """Every job of the sweep, expected or found, with its status.

    Raises
    ------
    FileNotFoundError
        When ``sweep_dir`` is not a directory, or holds neither ``multirun.yaml`` nor a job.
    """
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir} is not a directory (run a sweep first, e.g. "
                                "`python -m pipeline.stages.train -m +sweep=regulariser`)")
    expected = expected_jobs(sweep_dir)
    found = job_dirs(sweep_dir)
    if expected is None and not found:
        raise FileNotFoundError(f"{sweep_dir} holds neither multirun.yaml nor any job directory")
    jobs: list[Job] = []
    if expected is not None:
        jobs = [Job(num=num, expected=overrides) for num, overrides in enumerate(expected)]
    by_num = {job.num: job for job in jobs}
    for num, job_dir in found:
        job = by_num.get(num)
        if job is not None:
            if job.dir is None:
                job.dir = job_dir
            else:
                jobs.append(Job(num=num, expected=None, dir=job_dir, status="extra",
                                note=f"a second directory for job {num} (the first is {job.dir})"))
        elif expected is None:  # no multirun.yaml: the directories are all we know
            jobs.append(Job(num=num, expected=None, dir=job_dir))
            if num is not None:
                by_num[num] = jobs[-1]
        else:
            jobs.append(Job(num=num, expected=None, dir=job_dir, status="extra",
                            note="job directory not in the sweep's multirun.yaml"))
    for job in jobs:
        _read(job)
    mark_duplicates(jobs)
    return jobs
