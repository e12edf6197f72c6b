"""Summarise studies (sweeps at the paper's length) into ``reports/studies/<name>/``.

``python -m pipeline.tools.study multirun/studies --out reports/studies [--studies trials sigma ...]``
(``make studies`` runs the sweeps first) reads each ``<root>/<name>/`` sweep directory and writes
``<out>/<name>/``:

- ``study.json``: per job its setting, status and statistics (final reward with a 95% bootstrap
  interval, median and IQM; collapsed runs with a Wilson interval; trials to reach -62 and to
  settle; runs solving every generalisation start; faults), the best setting and, for studies of
  arms at several rates, each arm's best (:mod:`pipeline.tools.sweeps.study`);
- ``table.md`` (headline sentences and one row per job) and ``table.csv``;
- ``figure.png``: reward against trials with 95% bootstrap bands, and the final rewards.

The ``report`` stage reads ``study.json`` and ``figure.png`` of every study. A study without a
sweep directory is an error; a job that crashed or is missing stays in its table with its status.
Exit status: 0; 1 on an error; 3 when a job is not ok (after writing everything).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from pipeline.core.io import atomic_write
from pipeline.tools.sweeps import discover, study, tables

OUTPUTS = ("study.json", "table.md", "table.csv", "figure.png")


def summarise(sweep_dir: Path, name: str, out_root: Path, reference_runs: Path | None = None) -> tuple[Path, dict]:
    """Write ``<out_root>/<name>/`` from the sweep in ``sweep_dir``; return the folder and ``study.json``.

    With ``reference_runs`` (the study ``best``), also the comparison with the paper's learners
    (:func:`beside`), recorded in ``study.json`` as ``beside_paper``.
    """
    jobs = discover.load(sweep_dir)
    swept, _ = tables.swept_keys(jobs)
    summary = study.study_summary(name, jobs, swept)
    out = Path(out_root) / name
    out.mkdir(parents=True, exist_ok=True)
    if reference_runs is not None:
        summary["beside_paper"] = beside(out, summary, jobs, reference_runs)
    frame = study.table(summary)
    atomic_write(out / "study.json", (json.dumps(summary, indent=1, allow_nan=False) + "\n").encode())
    atomic_write(out / "table.csv", frame.to_csv(index=False).encode())
    command = discover.sweep_command(sweep_dir)
    atomic_write(out / "table.md", study.markdown(summary, frame, command, sweep_dir).encode())
    horizons = [j.summary["learner"]["horizon"] for j in jobs if j.summary]
    fig = study.figure(summary, jobs, int(horizons[0]) if horizons else 500)
    atomic_write(out / "figure.png", study.png_bytes(fig))
    from pipeline.reporting.figures import close

    close(fig)
    return out, summary


def pick_best(out_root: Path, names: list[str]) -> tuple[dict, list[str]]:
    """The best job over the studies' ``study.json`` (:func:`pipeline.tools.sweeps.study.rank_key`) and the
    overrides that rerun its setting: the study's preset and the job's swept values."""
    candidates = []
    for name in names:
        summary = json.loads((Path(out_root) / name / "study.json").read_text())
        for e in summary["jobs"]:
            if e["stats"] is not None:
                candidates.append({**e, "study": name})
    if not candidates:
        raise ValueError(f"no study under {out_root} has a finished job")
    top = min(candidates, key=lambda e: study.rank_key(e["stats"]))
    return top, [f"+sweep={top['study']}", *top["overrides"]]


def beside(out: Path, summary: dict, jobs: list, reference_runs: Path, variants=("reg", "unreg"),
           selection_runs: int = 10) -> dict:
    """Compare the best setting's runs with the paper's learners (``<reference_runs>/<variant>/history.npz``):
    a Fig. 3 companion (``fig3_companion.png``) and Mann-Whitney tests of the final rewards."""
    import numpy as np

    from pipeline.reporting import stats
    from pipeline.reporting.figures import close, pyplot

    job = next(j for e, j in zip(summary["jobs"], jobs) if e["stats"] is not None)
    curves = {"best setting": np.asarray(job.history["eval_reward"], float)}
    for v in variants:
        with np.load(Path(reference_runs) / v / "history.npz") as h:
            curves[{"reg": "paper, regularised", "unreg": "paper, unregularised"}.get(v, v)] = h["eval_reward"]
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for (label, c), colour in zip(curves.items(), ("tab:green", "tab:blue", "tab:red")):
        band = stats.curve_band(c)
        m, sd = c.mean(axis=0), c.std(axis=0)
        x = np.arange(c.shape[1])
        shown = f"best setting ({summary['best']})" if label == "best setting" else label
        ax.plot(x, m, color=colour, label=f"{shown}: mean of {c.shape[0]} runs")
        ax.fill_between(x, m - sd, m + sd, color=colour, alpha=0.1, linewidth=0)
        ax.fill_between(x, band["low"], band["high"], color=colour, alpha=0.3, linewidth=0)
    ax.set_xlabel("parameter update")
    ax.set_ylabel("reward (noise-free episode, eq. 67)")
    ax.set_title("Fig. 3 companion: the studies' best setting beside the paper's learners")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    atomic_write(out / "fig3_companion.png", study.png_bytes(fig))
    close(fig)
    final = curves["best setting"][:, -1]
    tests = {label: stats.mann_whitney(final, c[:, -1]) for label, c in curves.items() if label != "best setting"}
    result: dict[str, Any] = {label: {k: t[k] for k in ("u", "p_value", "effect_size", "rank_biserial", "n_a", "n_b")}
                              for label, t in tests.items()}
    # the setting was picked on runs 0..selection_runs-1: the later runs are fresh seeds
    result["fresh_runs"] = stats.summary(final[selection_runs:]) if final.size > selection_runs else None
    result["selection_runs"] = selection_runs
    return result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("root", help="folder of the study sweeps, e.g. multirun/studies")
    parser.add_argument("--out", required=True, help="root of the outputs (make studies: reports/studies)")
    parser.add_argument("--studies", nargs="+", help="which studies (default: every folder under root)")
    parser.add_argument("--pick-best", action="store_true",
                        help="print the overrides of the best job over the --studies' study.json in --out, and stop")
    parser.add_argument("--beside", type=Path, help="with the study `best`: folder of the paper's learners' "
                        "<variant>/history.npz (data/cartpole/train), for the Fig. 3 companion and the tests")
    args = parser.parse_args(argv)
    if args.pick_best:
        try:
            top, overrides = pick_best(Path(args.out), args.studies or [])
        except (FileNotFoundError, ValueError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 1
        print(f"best: study {top['study']}, job {top['job']} ({top['label']})", file=sys.stderr)
        print(" ".join(overrides))
        return 0
    root = Path(args.root)
    names = args.studies or (sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else [])
    if not names:
        print(f"error: {root} holds no study (run `make studies`)", file=sys.stderr)
        return 1
    not_ok = 0
    for name in names:
        try:
            out, summary = summarise(root / name, name, Path(args.out), args.beside if name == "best" else None)
        except (FileNotFoundError, ValueError) as err:
            print(f"error: study {name}: {err}", file=sys.stderr)
            return 1
        bad = [e for e in summary["jobs"] if e["status"] != "ok"]
        not_ok += len(bad)
        print(f"study {name}: {len(summary['jobs'])} jobs, {summary['ok']} ok, best {summary['best']} -> {out}")
        for e in bad:
            print(f"warning: study {name} job {e['job']} ({e['label']}): {e['status']}: {e['note']}", file=sys.stderr)
    return 3 if not_ok else 0


if __name__ == "__main__":
    sys.exit(main())
