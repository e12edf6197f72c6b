"""The tables of a sweep: one row per job (``table.csv``) and its markdown (``table.md``).

Columns are named by short keys: the experiment and the learner variant are stripped,
``cartpole.learners.reg.alpha -> learner.alpha``, ``cartpole.policy.sigma -> policy.sigma``,
``cartpole.train.runs -> train.runs``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import cast

import numpy as np
import pandas as pd

from pipeline.core.io import atomic_write
from pipeline.reporting.metrics import below_start, collapsed
from pipeline.tools.sweeps.discover import Job, overrides_dict, sweep_command

# outcome columns of the job table: (column, markdown header, markdown format)
OUTCOME = [
    ("runs", "runs", None), ("updates", "updates", None), ("trials", "trials", None), ("horizon", "horizon", None),
    ("imitation", "imitation", "{:.1f}"), ("final_mean", "final mean", "{:.1f}"),
    ("final_std", "final std", "{:.1f}"), ("final_worst", "final worst", "{:.1f}"),
    ("final_best", "final best", "{:.1f}"), ("worst_any_update", "worst any update", "{:.1f}"),
    ("collapsed", "collapsed", None), ("below_imitation", "ended below imitation", None),
    ("mean_lam", "mean lam", "{:.3g}"), ("guard_events", "guard events", None),
    ("diverged_trials", "diverged trials", None), ("skipped_updates", "skipped updates", None),
    ("runs_unstable_at_end", "unstable at end", None), ("wall_time_s", "wall s", "{:.1f}"),
    ("same_as", "same as", None),
]
COUNTS = [c for c, _, fmt in OUTCOME if fmt is None]


def short_name(key: str) -> str:
    """``<exp>.learners.<variant>.<field> -> learner.<field>``, ``<exp>.<group>.<field> -> <group>.<field>``."""
    parts = key.lstrip("+~").split(".")
    if len(parts) >= 4 and parts[1] == "learners":
        return ".".join(["learner", *parts[3:]])
    if len(parts) >= 3:
        return ".".join(parts[1:])
    return ".".join(parts)


def swept_keys(jobs: list[Job]) -> tuple[list[str], dict[str, str]]:
    """Keys whose values differ between jobs (in sweep order), and the values every job shares."""
    per_job = [overrides_dict(job.overrides or []) for job in jobs]
    values: dict[str, list[str]] = {}
    for overrides in per_job:
        for key, value in overrides.items():
            values.setdefault(key, [])
            if value not in values[key]:
                values[key].append(value)
    swept = [k for k, v in values.items() if len(v) > 1 or not all(k in o for o in per_job)]
    shorts = [short_name(k) for k in swept]
    clash = sorted({s for s in shorts if shorts.count(s) > 1})
    if clash:
        raise ValueError(f"swept keys {swept} share the short names {clash}; sweep one experiment at a time")
    return swept, {k: v[0] for k, v in values.items() if k not in swept}


def _stat(reduce, values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(reduce(finite)) if finite.size else float("nan")


def _per_run(summary: dict, key: str) -> np.ndarray:
    """A per-run list of ``summary.json`` as floats, shape (runs,); null (a non-finite value) is NaN."""
    return np.array([np.nan if v is None else v for v in summary[key]], dtype=float)


def final_rewards(job: Job) -> np.ndarray:
    """Final evaluation reward of each run of the job, shape (runs,) (empty without a summary)."""
    return np.zeros(0) if job.summary is None else _per_run(job.summary, "eval_reward_final")


def job_outcome(job: Job) -> dict:
    """The outcome columns of one job (empty for a job without ``summary.json``)."""
    if job.summary is None:
        return {}
    summary, history = job.summary, job.history or {}
    learner = summary.get("learner") or {}
    horizon = int(learner["horizon"])
    initial, final, worst = (_per_run(summary, k) for k in ("eval_reward_initial", "eval_reward_final",
                                                            "eval_reward_min"))
    if "eval_reward" in history:
        eval_reward = np.asarray(history["eval_reward"], dtype=float)
        reached_floor = collapsed(eval_reward, horizon)
    else:
        eval_reward = np.column_stack([initial, final])
        # without the history, eval_reward_min (the worst reward of the run) stands in for the
        # updates; it also covers update 0, so it differs only when the imitation is at -H
        reached_floor = collapsed(np.column_stack([initial, worst]), horizon)
    lam = np.asarray(history.get("lam", []), dtype=float)
    seconds = (job.timings or {}).get("seconds")
    return {
        "runs": int(final.size),
        "updates": int(learner.get("updates", -1)),
        "trials": int(learner.get("trials_per_update", -1)),
        "horizon": horizon,
        "imitation": _stat(np.mean, initial),
        "final_mean": _stat(np.mean, final),
        "final_std": _stat(np.std, final),
        "final_worst": _stat(np.min, final),
        "final_best": _stat(np.max, final),
        "worst_any_update": _stat(np.min, worst),
        "collapsed": int(reached_floor.sum()),
        "below_imitation": int(below_start(eval_reward).sum()),
        "mean_lam": _stat(np.mean, lam.ravel()),
        "guard_events": int(summary.get("guard_events", 0)),
        "diverged_trials": int(summary.get("diverged_trials", 0)),
        "skipped_updates": int(summary.get("skipped_updates", 0)),
        "runs_unstable_at_end": int(summary.get("runs_unstable_at_end", 0)),
        "wall_time_s": float("nan") if seconds is None else float(seconds),
        "same_as": job.same_as,
    }


def job_table(jobs: list[Job], swept: list[str]) -> pd.DataFrame:
    """One row per job: number, status, swept values (short names), outcome, note, overrides, dir."""
    rows = []
    for job in jobs:
        overrides = overrides_dict(job.overrides or [])
        rows.append({"job": job.num, "status": job.status,
                     **{short_name(k): overrides.get(k, "") for k in swept},
                     **job_outcome(job),
                     "note": job.note, "overrides": " ".join(job.overrides or []),
                     "dir": "" if job.dir is None else str(job.dir)})
    columns = ["job", "status", *map(short_name, swept), *(c for c, _, _ in OUTCOME), "note", "overrides", "dir"]
    table = pd.DataFrame(rows, columns=columns)
    return table.astype({c: "Int64" for c in ["job", *COUNTS]})


def choose_axes(table: pd.DataFrame, swept: list[str], x: str | None = None,
                hue: str | None = None) -> tuple[str | None, str | None]:
    """Short names of the x-axis key and the line (hue) key.

    By default x is the swept key with the most values (ties: the later key) and hue the
    next one. ``x`` and ``hue`` may be given as full or short keys.

    Raises
    ------
    ValueError
        When ``x`` or ``hue`` is not a swept key.
    """
    shorts = [short_name(k) for k in swept]

    def find(name):
        for key, short in zip(swept, shorts):
            if name in (key, short):
                return short
        raise ValueError(f"--x/--hue {name!r} is not a swept key; swept: {', '.join(shorts) or 'nothing'}")

    counts = {s: table[s].nunique() for s in shorts}
    # cast: every name in shorts is a key of counts, so counts.get returns an int
    x = find(x) if x is not None else max(reversed(shorts), key=cast("Callable[[str], int]", counts.get), default=None)
    rest = [s for s in shorts if s != x]
    hue = find(hue) if hue is not None else max(rest, key=cast("Callable[[str], int]", counts.get), default=None)
    return x, hue


def _cell(row) -> str:
    if row["status"] != "ok":
        return f"{row['status']} (job {row['job']})"
    return f"{row['final_mean']:.1f} +- {row['final_std']:.1f} ({row['collapsed']}/{row['runs']})"


def final_reward_pivot(table: pd.DataFrame, x: str, hue: str | None) -> pd.DataFrame:
    """Final reward ``mean +- std (collapsed/runs)``, x values by hue values, in sweep order.

    A job that is not ok shows its status; several jobs in one cell are joined by ``; ``.
    """
    cells = table.assign(cell=table.apply(_cell, axis=1))
    xs = list(dict.fromkeys(table[x]))
    if hue is None:
        return cells.groupby(x, sort=False)["cell"].agg("; ".join).reindex(xs).to_frame("final")
    hues = list(dict.fromkeys(table[hue]))
    pivot = cells.pivot_table(index=x, columns=hue, values="cell", aggfunc="; ".join, sort=False)
    return pivot.reindex(index=xs, columns=hues).fillna("-")


def write_csv(table: pd.DataFrame, path: Path) -> None:
    atomic_write(path, table.to_csv(index=False, float_format="%.6g").encode())


def _shown(table: pd.DataFrame, swept: list[str]) -> pd.DataFrame:
    """The job table as markdown text cells (empty: no value)."""
    columns = ["job", "status", *map(short_name, swept), *(c for c, _, _ in OUTCOME), "note"]
    shown = table[columns].astype(object)
    for column, _, fmt in OUTCOME:
        if fmt is not None:
            shown[column] = table[column].map(lambda v, fmt=fmt: "" if pd.isna(v) else fmt.format(v))
    headers = {column: header for column, header, _ in OUTCOME}
    return shown.fillna("").astype(str).rename(columns=headers)


def _markdown(frame: pd.DataFrame, index: bool) -> str:
    # disable_numparse: the cells are already formatted, tabulate must not reformat them
    return frame.to_markdown(index=index, disable_numparse=True)


def markdown(name: str, sweep_dir: Path, jobs: list[Job], table: pd.DataFrame, swept: list[str],
             fixed: dict[str, str], x: str | None, hue: str | None) -> str:
    """``table.md``: what was swept, how to read it, the final-reward pivot and the job table."""
    bad = table[table["status"] != "ok"]
    horizons = sorted(table["horizon"].dropna().unique())
    lines = [f"# Sweep `{name}`", ""]
    status = f"Sweep directory `{sweep_dir}`: {len(table)} jobs, {len(table) - len(bad)} ok"
    if len(bad):
        status += (f", **{len(bad)} not ok: "
                   + ", ".join(f"job {r.job} ({r.status})" for r in bad.itertuples()) + "**")
    lines += [status + ".", ""]
    if all(job.expected is None for job in jobs):
        lines += ["**The sweep's expected jobs are unknown (no usable multirun.yaml): only the job directories "
                  "found are listed, so a job that never started cannot be shown.**", ""]
    command = sweep_command(sweep_dir)
    if command:
        lines += [f"Launched as `{command}`.", ""]
    lines += ["Swept: " + (" x ".join(f"`{short_name(k)}`" for k in swept) or "nothing") + ". Shared overrides: "
              + (", ".join(f"`{k}={v}`" for k, v in fixed.items()) or "none") + ".", ""]
    lines += ["Rewards are noise-free evaluation episodes (0 per step in the target region, else -1), so -H "
              f"(H = horizon {', '.join(map(str, horizons)) or '?'}) means the target was never reached. A run "
              "*collapsed* when an update left its evaluation reward at -H (the pole fell or the target was never "
              "reached); ending below the imitation it started from (`imitation`) is counted separately. "
              "`same as` names an earlier job with bit-identical histories; an empty cell has no value.", ""]
    if x is not None:
        by = f" by `{hue}`" if hue else ""
        lines += [f"## Final reward: mean +- std over runs (collapsed / runs), `{x}`{by}", "",
                  _markdown(final_reward_pivot(table, x, hue).rename_axis(index=x, columns=None), index=True), ""]
    lines += ["## Jobs", "", _markdown(_shown(table, swept), index=False), ""]
    return "\n".join(lines)
