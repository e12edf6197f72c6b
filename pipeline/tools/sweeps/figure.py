"""The sweep figure: final reward and collapsed runs per x value, one series per hue value."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the non-interactive backend)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from pipeline.core.io import atomic_write  # noqa: E402
from pipeline.tools.sweeps.discover import Job  # noqa: E402
from pipeline.tools.sweeps.tables import final_rewards  # noqa: E402


def sweep_figure(path: Path, name: str, jobs: list[Job], table: pd.DataFrame, x: str | None,
                 hue: str | None) -> None:
    """Write the figure of a sweep to ``path``.

    Left: final evaluation reward, mean +- std over runs (dots: the runs), per ``x`` value,
    one line per ``hue`` value, with the imitation and -horizon as references. Right: the
    collapsed runs of each job. Jobs that are not ok are named in the title.

    Parameters
    ----------
    jobs : list of Job
        The jobs, in the order of the rows of ``table``.
    table : pandas.DataFrame
        :func:`pipeline.tools.sweeps.tables.job_table` of ``jobs``.
    x, hue : str or None
        Short names of the x-axis and line keys (None: jobs on the x axis, one series).
    """
    position = table[x] if x else table["job"].astype(str)
    xs = list(dict.fromkeys(position))
    hues = list(dict.fromkeys(table[hue])) if hue else [None]
    width = 0.8 / len(hues)
    fig, (ax_reward, ax_collapsed) = plt.subplots(1, 2, figsize=(12, 4.6))
    for i, hue_value in enumerate(hues):
        rows = table.index[(table[hue] == hue_value) if hue else np.ones(len(table), bool)]
        rows = [r for r in rows if table.at[r, "status"] == "ok"]
        if not rows:
            continue
        offset = (i - (len(hues) - 1) / 2) * width
        at = np.array([xs.index(position[r]) + offset for r in rows])
        order = np.argsort(at, kind="stable")
        label = f"{hue}={hue_value}" if hue else "final reward"
        line = ax_reward.errorbar(at[order], table.loc[rows, "final_mean"].to_numpy(float)[order],
                                  yerr=table.loc[rows, "final_std"].to_numpy(float)[order],
                                  marker="o", capsize=3, label=label)
        dots = [(p, v) for p, r in zip(at, rows) for v in final_rewards(jobs[r])]
        if dots:
            ax_reward.scatter(*zip(*dots), s=9, alpha=0.35, color=line[0].get_color(), zorder=1)
        bars = ax_collapsed.bar(at, table.loc[rows, "collapsed"].to_numpy(int), width=width, label=label)
        ax_collapsed.bar_label(bars, fontsize=7)
    ok = table[table["status"] == "ok"]
    if len(ok):
        imitation, horizon, runs = ok["imitation"].mean(), int(ok["horizon"].max()), int(ok["runs"].max())
        ax_reward.axhline(imitation, color="k", ls=":", lw=1, label=f"imitation ({imitation:.0f})")
        ax_reward.axhline(-horizon, color="r", ls="--", lw=1, label=f"-horizon ({-horizon})")
        ax_collapsed.axhline(runs, color="k", ls=":", lw=1)
        ax_collapsed.set_ylim(0, runs + 0.5)
    for ax in (ax_reward, ax_collapsed):
        ax.set_xticks(range(len(xs)))
        ax.set_xticklabels(xs)
        ax.set_xlabel(x or "job")
        ax.grid(alpha=0.3)
    ax_reward.set_ylabel("final evaluation reward (mean +- std; dots: runs)")
    ax_collapsed.set_ylabel("collapsed runs (an update hit -H)")
    ax_reward.legend(fontsize=7, loc="best")
    if len(hues) > 1:
        ax_collapsed.legend(fontsize=7, loc="upper right")
    bad = table[table["status"] != "ok"]
    title = f"sweep {name}"
    if len(bad):
        title += " - not ok: " + ", ".join(f"job {r.job} ({r.status})" for r in bad.itertuples())
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format=Path(path).suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)
    atomic_write(path, buffer.getvalue())
