"""Collect a Hydra sweep of ``pipeline.stages.train`` into one table and one figure.

``python -m pipeline.tools.aggregate multirun/sweeps/regulariser --name regulariser`` reads the
sweep directory (``multirun.yaml`` and every job's ``.hydra/``, ``summary.json``,
``history.npz`` and ``timings.json``) and writes ``reports/sweeps/<name>/``:

- ``table.csv``: one row per job of the sweep, the swept values, the learning outcome and a
  ``status`` (``ok``, ``missing``, ``stale`` or ``extra``; see ``pipeline.tools.sweeps.discover``).
  The expected jobs come from ``multirun.yaml`` in the basic sweeper's order, so a job that
  never wrote its outputs is listed, never dropped.
- ``table.md``: the same, plus a pivot of the final reward (x by line).
- ``figure.png``: final evaluation reward (mean +- std over runs) per x value, one line per
  value of the other swept key, and the number of collapsed runs.

A run *collapsed* when an update left its noise-free evaluation reward at -horizon
(``pipeline.reporting.metrics.collapsed``); ending below the imitation is its own column. ``same_as``
names the first job whose histories are bit-identical (e.g. ``alpha=0`` is the same
estimator for every regulariser).

Existing outputs are never overwritten without ``--force``. Exit status: 0, 1 on an error
(outputs exist, no sweep, bad ``--x``/``--hue``), 3 with ``--strict`` when a job is not ok.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.core.io import atomic_write
from pipeline.tools.sweeps import discover, tables
from pipeline.tools.sweeps.figure import sweep_figure

OUTPUTS = ("table.csv", "table.md", "figure.png")


def aggregate(sweep_dir, name: str, out_root, x=None, hue=None,
              force: bool = False) -> tuple[Path, list[discover.Job]]:
    """Write ``<out_root>/<name>/{table.csv,table.md,figure.png}``; return the directory and the jobs.

    Raises
    ------
    FileExistsError
        When an output exists and ``force`` is False.
    FileNotFoundError
        When ``sweep_dir`` holds no sweep.
    ValueError
        When ``x`` or ``hue`` is not a swept key.
    """
    sweep_dir = Path(sweep_dir)
    out = Path(out_root) / name
    existing = [out / f for f in OUTPUTS if (out / f).exists()]
    if existing and not force:
        raise FileExistsError(f"{', '.join(map(str, existing))} already exist(s); pass --force to overwrite "
                              "or choose another --name")
    jobs = discover.load(sweep_dir)
    swept, fixed = tables.swept_keys(jobs)
    table = tables.job_table(jobs, swept)
    x, hue = tables.choose_axes(table, swept, x, hue)
    out.mkdir(parents=True, exist_ok=True)
    tables.write_csv(table, out / "table.csv")
    atomic_write(out / "table.md", tables.markdown(name, sweep_dir, jobs, table, swept, fixed, x, hue).encode())
    sweep_figure(out / "figure.png", name, jobs, table, x, hue)
    return out, jobs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sweep_dir", help="a Hydra sweep directory, e.g. multirun/sweeps/regulariser")
    parser.add_argument("--name", help="output folder under --out (default: the sweep dir's name)")
    parser.add_argument("--out", required=True, help="root of the outputs (make sweep: reports/sweeps)")
    parser.add_argument("--x", help="swept key on the x axis (default: the one with most values)")
    parser.add_argument("--hue", help="swept key drawn as separate lines (default: the other one)")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    parser.add_argument("--strict", action="store_true", help="exit 3 when a job is missing, stale or extra")
    args = parser.parse_args(argv)
    name = args.name or Path(args.sweep_dir).resolve().name
    try:
        out, jobs = aggregate(args.sweep_dir, name, args.out, args.x, args.hue, args.force)
    except (FileExistsError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    bad = [j for j in jobs if j.status != "ok"]
    print(f"{len(jobs)} jobs, {len(jobs) - len(bad)} ok -> {out}/{{{','.join(OUTPUTS)}}}")
    for job in bad:
        print(f"warning: job {job.num}: {job.status}: {job.note}", file=sys.stderr)
    return 3 if bad and args.strict else 0


if __name__ == "__main__":
    sys.exit(main())
