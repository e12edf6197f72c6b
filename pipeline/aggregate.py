"""Collect a Hydra sweep of ``pipeline.train`` into one table and one figure.

``python -m pipeline.aggregate multirun/sweeps/regulariser --name regulariser`` reads
the sweep directory (``multirun.yaml`` and every job's ``.hydra/``, ``summary.json``
and ``history.npz``) and writes ``reports/sweeps/<name>/``:

- ``table.csv``: one row per job of the sweep, the swept values, the learning outcome and a
  ``status`` (``ok``; ``missing``: no job directory or no ``summary.json``, i.e. the job
  failed or its result was removed; ``stale``: the job's ``.hydra/overrides.yaml``
  disagrees with its ``summary.json``; ``extra``: a job directory the sweep did not ask for).
  The expected jobs come from ``multirun.yaml`` (the same expansion as Hydra's basic
  sweeper), so a job that never wrote its outputs is listed, never dropped.
- ``table.md``: the same, plus a pivot of the final reward (x by line).
- ``figure.png``: final evaluation reward (mean +- std over runs) per x value, one line per
  value of the other swept key, and the number of collapsed runs.

A run *collapsed* when its noise-free evaluation reward hit -horizon (the pole fell or the
target was never reached) at any update, or when it ended below the imitation it started
from. ``same_as`` names the first job whose histories are bit-identical (e.g. ``alpha=0``
is the same estimator for every regulariser).

Existing outputs are never overwritten without ``--force``.

The module also holds :class:`FreshSweepDir`, a Hydra callback the sweep presets
(``conf/sweep/``) install: a sweep refuses to start in a directory that already holds
jobs, so a second sweep can never rewrite the ``.hydra/`` records of the first.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

from hydra.experimental.callback import Callback

ROOT = Path(__file__).resolve().parents[1]
OUTPUTS = ("table.csv", "table.md", "figure.png")
EXPERIMENTS = ("cartpole", "robot")


class FreshSweepDir(Callback):
    """Refuse to start a multirun whose ``hydra.sweep.dir`` already holds a sweep."""

    def on_multirun_start(self, config, **kwargs) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        used = sweep_dir / "multirun.yaml"
        jobs = [p.parent.parent for p in sweep_dir.glob("**/.hydra/overrides.yaml")] if sweep_dir.is_dir() else []
        if used.exists() or jobs:
            # Hydra 1.3 turns an exception raised in a callback into a warning and carries on;
            # SystemExit is no Exception, so it stops the multirun before any job starts.
            raise SystemExit(
                f"error: sweep directory {sweep_dir} already exists and holds a sweep ({len(jobs)} job dirs); "
                "remove it or choose another one with hydra.sweep.dir=..."
            )


# ----------------------------------------------------------------------------- reading


@dataclass
class Job:
    num: int | None
    expected: list | None          # overrides the sweep asked for (None: not in multirun.yaml)
    dir: Path | None = None
    overrides: list | None = None  # the job's .hydra/overrides.yaml
    summary: dict | None = None
    history: dict | None = None
    status: str = "ok"
    note: str = ""
    metrics: dict = field(default_factory=dict)


def _yaml(path: Path):
    import yaml

    with open(path) as fh:
        return yaml.safe_load(fh)


def _parse(overrides: list):
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(list(overrides))


def _as_dict(overrides: list) -> dict:
    """``key -> value string`` (Hydra's own normalisation, so ``1e-4`` and ``0.0001`` agree)."""
    out = {}
    for o in _parse(overrides):
        out[o.get_key_element()] = o.get_value_element_as_str()
    return out


def expected_jobs(sweep_dir: Path) -> list | None:
    """The override lists of jobs 0..N-1 as Hydra's basic sweeper expands ``multirun.yaml``."""
    path = sweep_dir / "multirun.yaml"
    if not path.exists():
        return None
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    hydra = (_yaml(path) or {}).get("hydra", {})
    sweeper = hydra.get("sweeper") or {}
    if "basic_sweeper" not in str(sweeper.get("_target_", "basic_sweeper")):
        return None  # another sweeper (optuna, ...): only the job directories tell
    params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
    params += list((hydra.get("overrides") or {}).get("task") or [])
    try:
        batches = BasicSweeper.split_arguments(_parse(params), None)
    except Exception:  # e.g. glob() over a config group needs Hydra's config loader
        return None
    return [job for batch in batches for job in batch]


def sweep_command(sweep_dir: Path) -> str:
    """The command line that launched the sweep, from ``multirun.yaml`` ('' if unknown)."""
    path = sweep_dir / "multirun.yaml"
    if not path.exists():
        return ""
    hydra = (_yaml(path) or {}).get("hydra", {})
    over = hydra.get("overrides") or {}
    name = (hydra.get("job") or {}).get("name") or "<app>"
    args = [a for a in (over.get("hydra") or []) if not a.startswith("hydra.mode=")] + list(over.get("task") or [])
    return " ".join([f"python -m pipeline.{name} -m"] + [f"'{a}'" if any(c in a for c in " ,[]()") else a
                                                         for a in args])


def job_dirs(sweep_dir: Path) -> dict:
    """``job num -> directory`` for every directory with a ``.hydra/`` record."""
    found = {}
    for rec in sorted(sweep_dir.glob("**/.hydra/hydra.yaml")):
        if ".submitit" in rec.parts:
            continue
        d = rec.parent.parent
        try:
            num = int(_yaml(rec)["hydra"]["job"]["num"])
        except (KeyError, TypeError, ValueError):
            num = int(d.name) if d.name.isdigit() else None
        found.setdefault(num, d)
    return found


def _load_history(path: Path) -> dict | None:
    import numpy as np

    if not path.exists():
        return None
    with np.load(path) as h:
        return {k: h[k] for k in h.files}


def _same(a, b) -> bool:
    import numpy as np

    a, b = np.asarray(a, float), np.asarray(b, float)
    return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))


def _stale(job: Job) -> str:
    """Why the job's overrides disagree with its summary.json ('' if they agree)."""
    s = job.summary
    exp = s.get("experiment", "cartpole")
    checks = []
    for o in _parse(job.overrides or []):
        key, value = o.get_key_element().lstrip("+~"), o.value()
        if key == "seed":
            checks.append((key, value, s.get("seed")))
        elif key == "exp":
            checks.append((key, value, exp))
        elif key == f"{exp}.train.runs":
            checks.append((key, value, s.get("runs")))
        elif key.startswith(f"{exp}.policy."):
            checks.append((key, value, (s.get("policy") or {}).get(key.rsplit(".", 1)[1])))
        elif key.startswith(f"{exp}.learner.") and s.get("variant") is None:
            checks.append((key, value, (s.get("learner") or {}).get(key.rsplit(".", 1)[1])))
    for key, want, got in checks:
        if not _equal(want, got):
            return f"{key}={want} in .hydra/overrides.yaml but {got!r} in summary.json"
    return ""


def _equal(a, b) -> bool:
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        return isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)) and len(a) == len(b) and all(
            _equal(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    return str(a) == str(b)


def load(sweep_dir: Path) -> list:
    """Every job of the sweep, expected or found, with its status and metrics."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir} is not a directory (run a sweep first, e.g. "
                                "`python -m pipeline.train -m +sweep=regulariser`)")
    expected = expected_jobs(sweep_dir)
    found = job_dirs(sweep_dir)
    if expected is None and not found:
        raise FileNotFoundError(f"{sweep_dir} holds neither multirun.yaml nor any job directory")
    jobs = []
    nums = range(len(expected)) if expected is not None else sorted(found, key=lambda n: (n is None, n or 0))
    for num in nums:
        jobs.append(Job(num=num, expected=expected[num] if expected is not None else None, dir=found.get(num)))
    if expected is not None:
        for num, d in sorted(found.items(), key=lambda kv: (kv[0] is None, kv[0] or 0)):
            if num is None or num >= len(expected):
                jobs.append(Job(num=num, expected=None, dir=d, status="extra",
                                note="job directory not in the sweep's multirun.yaml"))
    for job in jobs:
        _read(job)
    _mark_duplicates(jobs)
    return jobs


def _read(job: Job) -> None:
    if job.dir is None:
        job.status, job.note = "missing", "no job directory (the job never started)"
        job.overrides = job.expected
        return
    ov = job.dir / ".hydra" / "overrides.yaml"
    job.overrides = list(_yaml(ov) or []) if ov.exists() else job.expected
    if job.expected is not None and job.overrides is not None and _as_dict(job.overrides) != _as_dict(job.expected):
        job.status = "stale"
        job.note = f"overrides {job.overrides} differ from the sweep's {job.expected}"
    summary = job.dir / "summary.json"
    if not summary.exists():
        job.status, job.note = "missing", "summary.json not found (the job failed or its result was removed)"
        return
    try:
        job.summary = json.loads(summary.read_text())
    except (OSError, ValueError) as err:
        job.status, job.note = "missing", f"summary.json unreadable: {err}"
        return
    try:
        job.history = _load_history(job.dir / "history.npz")
    except (OSError, ValueError) as err:
        job.note = f"history.npz unreadable: {err}"
    if job.status == "ok":
        why = _stale(job)
        if why:
            job.status, job.note = "stale", why
    if job.history is None and not job.note:
        job.note = "history.npz not found"
    job.metrics = metrics(job.summary, job.history)


def _arr(values):
    import numpy as np

    return np.array([np.nan if v is None else v for v in values], dtype=float)


def metrics(summary: dict, history: dict | None) -> dict:
    """Outcome of one job: final reward over runs and the collapsed runs."""
    import numpy as np

    learner = summary.get("learner") or {}
    horizon = int(learner.get("horizon", 0))
    initial = _arr(summary["eval_reward_initial"])
    final = _arr(summary["eval_reward_final"])
    worst = _arr(summary["eval_reward_min"])
    floor = -horizon
    hit = ~(worst > floor)              # NaN (non-finite reward) counts as hitting the floor
    below = ~(final >= initial)
    lam = float(np.nanmean(history["lam"])) if history is not None and history.get("lam") is not None \
        and np.size(history["lam"]) else float("nan")
    return {
        "runs": int(final.size),
        "updates": int(learner.get("updates", -1)),
        "trials": int(learner.get("trials_per_update", -1)),
        "horizon": horizon,
        "imitation": float(np.nanmean(initial)),
        "final_mean": float(np.nanmean(final)) if np.isfinite(final).any() else float("nan"),
        "final_std": float(np.nanstd(final)) if np.isfinite(final).any() else float("nan"),
        "final_worst": float(np.nanmin(final)) if np.isfinite(final).any() else float("nan"),
        "final_best": float(np.nanmax(final)) if np.isfinite(final).any() else float("nan"),
        "worst_any_update": float(np.nanmin(worst)) if np.isfinite(worst).any() else float("nan"),
        "hit_floor": int(hit.sum()),
        "below_imitation": int(below.sum()),
        "collapsed": int((hit | below).sum()),
        "mean_lam": lam,
        "guard_events": int(summary.get("guard_events", 0)),
        "diverged_trials": int(summary.get("diverged_trials", 0)),
        "wall_time_s": float(summary.get("wall_time_s") or float("nan")),
        "final_runs": final.tolist(),  # for the figure only
    }


def _mark_duplicates(jobs: list) -> None:
    seen = []
    for job in jobs:
        if job.summary is None:
            continue
        if job.history is not None and "eval_reward" in job.history:
            key = [job.history["eval_reward"], job.history.get("theta", job.history["eval_reward"])]
        else:
            key = [_arr(job.summary[k]) for k in ("eval_reward_initial", "eval_reward_final", "eval_reward_min")]
        for num, other in seen:
            if all(_same(a, b) for a, b in zip(key, other)):
                job.metrics["same_as"] = num
                break
        else:
            seen.append((job.num, key))


# ----------------------------------------------------------------------------- tables


def _short(key: str) -> str:
    key = key.lstrip("+~")
    for exp in EXPERIMENTS:
        if key.startswith(exp + "."):
            return key[len(exp) + 1:]
    return key


def swept_keys(jobs: list) -> tuple[list, dict]:
    """Keys whose values differ between jobs (in sweep order), and the ones every job shares."""
    values = {}
    for job in jobs:
        for k, v in _as_dict(job.overrides or []).items():
            values.setdefault(k, [])
            if v not in values[k]:
                values[k].append(v)
    present = [k for k in values if all(k in _as_dict(j.overrides or []) for j in jobs)]
    swept = [k for k in values if len(values[k]) > 1 or k not in present]
    fixed = {k: values[k][0] for k in values if k not in swept}
    return swept, fixed


def _axes(swept: list, jobs: list, x: str | None, hue: str | None):
    def find(name):
        for k in swept:
            if name in (k, _short(k)):
                return k
        raise SystemExit(f"--x/--hue {name!r} is not a swept key; swept: {', '.join(_short(k) for k in swept)}")

    counts = {k: len({_as_dict(j.overrides or []).get(k) for j in jobs}) for k in swept}
    if x is not None:
        x = find(x)
    elif swept:
        # the key with the most values is the x axis; ties: the inner (later) key
        x = max(reversed(swept), key=lambda k: counts[k])
    if hue is not None:
        hue = find(hue)
    else:
        rest = [k for k in swept if k != x]
        hue = max(rest, key=lambda k: counts[k]) if rest else None
    return x, hue


COLUMNS = [
    ("job", "job"), ("status", "status"), ("runs", "runs"), ("updates", "updates"), ("trials", "trials"),
    ("horizon", "horizon"), ("imitation", "imitation"), ("final_mean", "final mean"), ("final_std", "final std"),
    ("final_worst", "final worst"), ("final_best", "final best"), ("worst_any_update", "worst any update"),
    ("hit_floor", "hit -H"), ("below_imitation", "ended below imitation"), ("collapsed", "collapsed"),
    ("mean_lam", "mean lam"), ("guard_events", "guard events"), ("diverged_trials", "diverged trials"),
    ("wall_time_s", "wall s"), ("same_as", "same as"), ("note", "note"),
]


def rows(jobs: list, swept: list) -> list:
    out = []
    for job in jobs:
        ov = _as_dict(job.overrides or [])
        row = {"job": job.num, "status": job.status}
        for k in swept:
            row[_short(k)] = ov.get(k, "")
        for key, _ in COLUMNS[2:]:
            row[key] = job.metrics.get(key, "")
        row["note"] = job.note
        row["overrides"] = " ".join(job.overrides or [])
        row["dir"] = str(job.dir) if job.dir is not None else ""
        out.append(row)
    return out


def _fmt(v, key=""):
    if v is None or v == "":
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if key == "mean_lam":
            return f"{v:.3g}"
        return f"{v:.1f}"
    return str(v)


def write_csv(path: Path, table: list) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(table[0]))
        w.writeheader()
        for row in table:
            w.writerow({k: ("" if v is None else (f"{v:.6g}" if isinstance(v, float) else v)) for k, v in row.items()})


def _md_table(header: list, body: list) -> str:
    esc = [[str(c).replace("|", "\\|") for c in r] for r in [header] + body]
    lines = ["| " + " | ".join(esc[0]) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in esc[1:]]
    return "\n".join(lines)


def markdown(name: str, sweep_dir: Path, jobs: list, table: list, swept: list, fixed: dict, x, hue) -> str:
    n_ok = sum(j.status == "ok" for j in jobs)
    bad = [j for j in jobs if j.status != "ok"]
    horizons = sorted({j.metrics["horizon"] for j in jobs if j.metrics})
    out = io.StringIO()
    out.write(f"# Sweep `{name}`\n\n")
    out.write(f"Sweep directory `{sweep_dir}`: {len(jobs)} jobs, {n_ok} ok")
    out.write(f", **{len(bad)} not ok: {', '.join(f'job {j.num} ({j.status})' for j in bad)}**.\n\n" if bad else ".\n\n")
    if all(j.expected is None for j in jobs):
        out.write("**The sweep's expected jobs are unknown (no usable multirun.yaml): only the job directories "
                  "found are listed, so a job that never started cannot be shown.**\n\n")
    command = sweep_command(sweep_dir)
    if command:
        out.write(f"Launched as `{command}`.\n\n")
    out.write("Swept: " + (" x ".join(f"`{_short(k)}`" for k in swept) or "nothing") + ". ")
    out.write("Shared overrides: " + (", ".join(f"`{k}={v}`" for k, v in fixed.items()) or "none") + ".\n\n")
    out.write("Rewards are noise-free evaluation episodes (0 per step in the target region, else -1), "
              f"so -H (H = horizon {', '.join(map(str, horizons))}) means the target was never reached. "
              "A run *collapsed* when its evaluation reward hit -H at any update or it ended below the imitation "
              "it started from (`imitation`). `same as` names an earlier job with bit-identical histories.\n\n")
    if x is not None:
        xs = list(dict.fromkeys(r[_short(x)] for r in table))
        hs = list(dict.fromkeys(r[_short(hue)] for r in table)) if hue else [None]
        out.write(f"## Final reward: mean +- std over runs (collapsed / runs), `{_short(x)}`"
                  f"{' by `' + _short(hue) + '`' if hue else ''}\n\n")
        body = []
        for xv in xs:
            line = [xv]
            for hv in hs:
                cell = [r for r in table if r[_short(x)] == xv and (hue is None or r[_short(hue)] == hv)]
                texts = []
                for r in cell:
                    if r["status"] != "ok":
                        texts.append(f"{r['status']} (job {r['job']})")
                    else:
                        texts.append(f"{r['final_mean']:.1f} +- {r['final_std']:.1f} ({r['collapsed']}/{r['runs']})")
                line.append("; ".join(texts) or "-")
            body.append(line)
        out.write(_md_table([_short(x)] + [str(h) if h is not None else "final" for h in hs], body) + "\n\n")
    out.write("## Jobs\n\n")
    cols = ["job", "status"] + [_short(k) for k in swept] + [k for k, _ in COLUMNS[2:]]
    heads = ["job", "status"] + [_short(k) for k in swept] + [h for _, h in COLUMNS[2:]]
    body = [[_fmt(r.get(c, ""), c) for c in cols] for r in table]
    out.write(_md_table(heads, body) + "\n")
    return out.getvalue()


def figure(path: Path, name: str, jobs: list, table: list, x, hue) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xs = list(dict.fromkeys(r[_short(x)] for r in table)) if x else [str(r["job"]) for r in table]
    hs = list(dict.fromkeys(r[_short(hue)] for r in table)) if hue else [None]
    xkey = (lambda r: r[_short(x)]) if x else (lambda r: str(r["job"]))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.6))
    width = 0.8 / max(1, len(hs))
    by_num = {j.num: j for j in jobs}
    missing = []
    for i, hv in enumerate(hs):
        sel = [r for r in table if hue is None or r[_short(hue)] == hv]
        off = (i - (len(hs) - 1) / 2) * width
        pos, mean, std, coll, dots = [], [], [], [], []
        for r in sel:
            if r["status"] != "ok":
                missing.append(f"job {r['job']} ({r['status']})")
                continue
            p = xs.index(xkey(r)) + off
            pos.append(p)
            mean.append(r["final_mean"])
            std.append(r["final_std"])
            coll.append((p, r["collapsed"]))
            finals = by_num[r["job"]].metrics["final_runs"]
            dots += [(p, v) for v in finals]
        label = f"{_short(hue)}={hv}" if hue else "final reward"
        order = np.argsort(pos)
        line = ax1.errorbar(np.asarray(pos)[order], np.asarray(mean)[order], yerr=np.asarray(std)[order], marker="o",
                            capsize=3, label=label)
        if dots:
            ax1.scatter([d[0] for d in dots], [d[1] for d in dots], s=9, alpha=0.35, color=line[0].get_color(),
                        zorder=1)
        if coll:
            bars = ax2.bar([c[0] for c in coll], [c[1] for c in coll], width=width, label=label)
            ax2.bar_label(bars, fontsize=7)
    ok = [j for j in jobs if j.status == "ok"]
    if ok:
        imitation = np.mean([j.metrics["imitation"] for j in ok])
        horizon = max(j.metrics["horizon"] for j in ok)
        runs = max(j.metrics["runs"] for j in ok)
        ax1.axhline(imitation, color="k", ls=":", lw=1, label=f"imitation ({imitation:.0f})")
        ax1.axhline(-horizon, color="r", ls="--", lw=1, label=f"-horizon ({-horizon})")
        ax2.axhline(runs, color="k", ls=":", lw=1)
        ax2.set_ylim(0, runs + 0.5)
    for ax in (ax1, ax2):
        ax.set_xticks(range(len(xs)))
        ax.set_xticklabels(xs)
        ax.set_xlabel(_short(x) if x else "job")
        ax.grid(alpha=0.3)
    ax1.set_ylabel("final evaluation reward (mean +- std; dots: runs)")
    ax2.set_ylabel("collapsed runs (hit -H or ended below the imitation)")
    ax1.legend(fontsize=7, loc="best")
    if len(hs) > 1:
        ax2.legend(fontsize=7, loc="upper right")
    title = f"sweep {name}"
    if missing:
        title += f" - not ok: {', '.join(missing)}"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ----------------------------------------------------------------------------- entry point


def aggregate(sweep_dir, name: str, out_root=None, x=None, hue=None, force: bool = False) -> tuple[Path, list]:
    sweep_dir = Path(sweep_dir)
    out = Path(out_root or ROOT / "reports" / "sweeps") / name
    existing = [out / f for f in OUTPUTS if (out / f).exists()]
    if existing and not force:
        raise FileExistsError(f"{', '.join(map(str, existing))} already exist(s); pass --force to overwrite "
                              "or choose another --name")
    jobs = load(sweep_dir)
    swept, fixed = swept_keys(jobs)
    x, hue = _axes(swept, jobs, x, hue)
    table = rows(jobs, swept)
    out.mkdir(parents=True, exist_ok=True)
    write_csv(out / "table.csv", table)
    (out / "table.md").write_text(markdown(name, sweep_dir, jobs, table, swept, fixed, x, hue))
    figure(out / "figure.png", name, jobs, table, x, hue)
    return out, jobs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep_dir", help="a Hydra sweep directory, e.g. multirun/sweeps/regulariser")
    parser.add_argument("--name", help="output name under reports/sweeps/ (default: the sweep dir's name)")
    parser.add_argument("--out", default=str(ROOT / "reports" / "sweeps"), help="root of the outputs")
    parser.add_argument("--x", help="swept key on the x axis (default: the one with most values)")
    parser.add_argument("--hue", help="swept key drawn as separate lines (default: the other one)")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    parser.add_argument("--strict", action="store_true", help="exit 3 when a job is missing, stale or extra")
    args = parser.parse_args(argv)
    name = args.name or Path(args.sweep_dir).resolve().name
    try:
        out, jobs = aggregate(args.sweep_dir, name, args.out, args.x, args.hue, args.force)
    except (FileExistsError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    bad = [j for j in jobs if j.status != "ok"]
    print(f"{len(jobs)} jobs, {len(jobs) - len(bad)} ok -> {out}/{{{','.join(OUTPUTS)}}}")
    for j in bad:
        print(f"warning: job {j.num}: {j.status}: {j.note}", file=sys.stderr)
    return 3 if bad and args.strict else 0


if __name__ == "__main__":
    sys.exit(main())
