"""A study: a sweep at the paper's length, summarised with statistics (``reports/studies/<name>/``).

Per job (one setting, several learning runs) from its ``history.npz`` and ``summary.json``:

- the final noise-free evaluation reward: mean with a 95% bootstrap interval, median and
  interquartile mean (:func:`pipeline.reporting.stats.summary`);
- collapsed runs (an update left the evaluation at -H, :func:`pipeline.reporting.metrics.collapsed`) as a
  fraction with a Wilson interval;
- sample efficiency: per run the trials needed to first reach ``threshold`` (-62, the paper's best
  single run) and to stay within 10% of the run's final reward (:func:`pipeline.reporting.efficiency.efficiency`);
- generalisation: every run's final policy from the 66 starts of ``generalise`` (the job's own
  composed config, ``.hydra/config.yaml``, rebuilds its experiment, so a degree study is tested
  with its own degree);
- the learning faults the job recorded (skipped updates, runs unstable at the end).

A job that is not ``ok`` (crashed, missing, stale) keeps its row with its status and note.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from pipeline.reporting import efficiency, stats
from pipeline.reporting.metrics import THRESHOLD, collapsed
from pipeline.tools.sweeps.discover import Job, overrides_dict
from pipeline.tools.sweeps.tables import short_name



def setting_label(job: Job, swept: list[str]) -> str:
    """``policy.sigma=2`` or ``arm=enac-0.005``: the job's swept values, short names."""
    overrides = overrides_dict(job.expected or job.overrides or [])  # what the sweep asked for
    if not swept:  # a one-job sweep (the best setting rerun): its settings, without the run's plumbing
        swept = [k for k in overrides if not k.startswith("hydra") and k not in ("workers", "progress", "resume")]
    return ", ".join(f"{short_name(k)}={overrides.get(k, '?')}" for k in swept) or f"job {job.num}"


def generalisation(job: Job) -> dict | None:
    """Successes of every run's final policy from the job's generalisation grid (None: cannot tell).

    The job's experiment is rebuilt by composing today's ``conf/`` with the job's overrides (so a
    job of a study that predates a new config key still loads), and used only if the sections the
    test depends on (plant, policy, generalise) equal those the job recorded in
    ``.hydra/config.yaml``; otherwise the job's note says so and the test is not run.
    """
    from pipeline import experiments
    from pipeline.core.app import compose_config, load

    config = None if job.dir is None else job.dir / ".hydra" / "config.yaml"
    if config is None or not config.exists() or not job.history or "theta" not in job.history:
        return None
    recorded = cast(dict, OmegaConf.to_container(OmegaConf.load(config)))  # config.yaml is a mapping
    overrides = [o for o in job.overrides or [] if not o.startswith("hydra")]
    cfg = compose_config(overrides)
    run, sections = load(cfg)
    composed = cast(dict, OmegaConf.to_container(cfg))[run.exp]
    changed = [k for k in ("plant", "policy", "generalise") if composed.get(k) != recorded.get(run.exp, {}).get(k)]
    if changed:
        job.note = "; ".join(filter(None, [job.note, f"generalisation not tested: {run.exp}.{changed[0]} differs "
                                                      "from the job's recorded config"]))
        return None
    exp = experiments.get(run.exp)(sections[run.exp], run.seed)
    if not hasattr(exp, "generalise"):
        return None
    gen = exp.generalise(np.asarray(job.history["theta"][:, -1], dtype=float))
    per_run = [int(v) for v in gen["successes_per_run"]]
    n_starts = int(gen["attempts"]) // max(len(per_run), 1)
    return {"starts": n_starts, "per_run": per_run, "runs_all_starts": sum(v == n_starts for v in per_run),
            "successes": int(gen["successes"]), "attempts": int(gen["attempts"])}


def job_statistics(job: Job, seed: int = 0) -> dict | None:
    """The statistics of one ok job (None when it has no history to summarise)."""
    if job.status != "ok" or not job.history or "eval_reward" not in job.history:
        return None
    assert job.summary is not None  # an "ok" job has one (discover._read)
    learner = job.summary["learner"]
    curves = np.asarray(job.history["eval_reward"], dtype=float)
    runs, trials_per_update = curves.shape[0], int(learner["trials_per_update"])
    final = curves[:, -1]
    n_collapsed = int(collapsed(curves, int(learner["horizon"])).sum())
    return {
        "runs": runs, "updates": curves.shape[1] - 1, "trials_per_update": trials_per_update,
        "trials_total": (curves.shape[1] - 1) * trials_per_update,
        "final": stats.summary(final, seed=seed),
        "final_per_run": [float(v) for v in final],
        "collapsed": stats.wilson(n_collapsed, runs),
        "efficiency": efficiency.efficiency(curves, THRESHOLD, trials_per_update),
        "generalisation": generalisation(job),
        "skipped_updates": int(job.summary.get("skipped_updates", 0)),
        "runs_unstable_at_end": int(job.summary.get("runs_unstable_at_end", 0)),
        "diverged_trials": int(job.summary.get("diverged_trials", 0)),
    }


def _solves_all(s: dict) -> bool:
    gen = s.get("generalisation")
    return gen is not None and gen["runs_all_starts"] == s["runs"]


def rank_key(s: dict):
    """Best first: every run solves every start, then the highest mean final reward, then the
    fewest median trials to reach the threshold (never reaching it counts as infinitely many)."""
    reach = s["efficiency"]["reach"]["median"]
    return (not _solves_all(s), -s["final"]["mean"], np.inf if reach is None else reach)


def best(entries: list[dict]) -> dict | None:
    """The entry (``{"label", "stats", ...}``) ranked first by :func:`rank_key`, or None."""
    ranked = [e for e in entries if e["stats"] is not None]
    return min(ranked, key=lambda e: rank_key(e["stats"])) if ranked else None


def family(label: str) -> str:
    """The arm of a study arm label: ``arm=enac_tv-0.8 -> enac_tv`` (other labels are their own family)."""
    if label.startswith("arm="):
        return label[4:].rsplit("-", 1)[0]
    return label


def study_summary(name: str, jobs: list[Job], swept: list[str], seed: int = 0) -> dict:
    """``study.json``: every job's label, status and statistics, the best setting, and per arm its best."""
    entries: list[dict[str, Any]] = []
    for job in jobs:
        entries.append({"job": job.num, "label": setting_label(job, swept), "status": job.status,
                        "overrides": [o for o in job.expected or job.overrides or []
                                      if any(o.lstrip("+~").startswith(k.lstrip("+~") + "=") for k in swept)],
                        "note": job.note, "same_as": job.same_as, "stats": job_statistics(job, seed)})
    top = best(entries)
    families: dict[str, list[dict[str, Any]]] = {}
    for e in entries:
        families.setdefault(family(e["label"]), []).append(e)
    per_family = {f: cast(dict, best(es))["label"] for f, es in families.items() if best(es) is not None} \
        if any(len(es) > 1 for es in families.values()) else {}
    return {"study": name, "threshold": THRESHOLD, "jobs": entries, "ok": sum(e["status"] == "ok" for e in entries),
            "best": None if top is None else top["label"], "best_per_arm": per_family}


def table(summary: dict) -> pd.DataFrame:
    """One row per job: label, status, final reward (mean [95% CI], median, IQM), collapse, efficiency, faults."""
    rows = []
    for e in summary["jobs"]:
        s = e["stats"]
        row = {"job": e["job"], "setting": e["label"], "status": e["status"]}
        if s is not None:
            gen = s["generalisation"]
            reach, settle = s["efficiency"]["reach"], s["efficiency"]["settle"]
            row.update({
                "runs": s["runs"], "trials per update": s["trials_per_update"],
                "final mean [95% CI]": stats.format_ci(s["final"]), "median": f"{s['final']['median']:.1f}",
                "IQM": f"{s['final']['iqm']:.1f}",
                "collapsed [95% CI]": (f"{s['collapsed']['k']}/{s['collapsed']['n']} "
                                       f"[{s['collapsed']['ci_low']:.2f}, {s['collapsed']['ci_high']:.2f}]"),
                f"reach {THRESHOLD:g}: runs": f"{reach['n_reached']}/{s['runs']}",
                "trials to reach (median)": "" if reach["median"] is None else f"{reach['median']:.0f}",
                "trials to settle (median)": f"{settle['median']:.0f}",
                "runs solving all starts": "" if gen is None else f"{gen['runs_all_starts']}/{s['runs']}",
                "skipped updates": s["skipped_updates"], "unstable at end": s["runs_unstable_at_end"],
            })
        row["same as"] = "" if e["same_as"] is None else e["same_as"]
        row["note"] = e["note"]
        rows.append(row)
    # object columns: a job without stats leaves its cells empty without turning the others' counts into floats
    return pd.DataFrame(rows, dtype=object).fillna("")


def sentences(summary: dict) -> list[str]:
    """The study's headline, computed: the best setting, its final reward with interval, its collapses."""
    by_label = {e["label"]: e for e in summary["jobs"] if e["stats"] is not None}
    ok, n = summary["ok"], len(summary["jobs"])
    out = []
    if ok < n:
        bad = [f"job {e['job']} ({e['label']}: {e['status']})" for e in summary["jobs"] if e["status"] != "ok"]
        out.append(f"{n - ok} of {n} jobs did not finish: {', '.join(bad)}.")
    if summary["best"] is None:
        return out + ["No job finished, so there is nothing to compare."]
    s = by_label[summary["best"]]["stats"]
    gen = s["generalisation"]
    reach = s["efficiency"]["reach"]
    text = (f"Best setting: `{summary['best']}`, final reward {stats.format_ci(s['final'])} (mean [95% bootstrap "
            f"interval], {s['runs']} runs), median {s['final']['median']:.1f}; {s['collapsed']['k']} of "
            f"{s['runs']} runs collapsed (Wilson 95% interval {s['collapsed']['ci_low']:.2f}-"
            f"{s['collapsed']['ci_high']:.2f})")
    if gen is not None:
        text += f"; {gen['runs_all_starts']} of {s['runs']} runs solve all {gen['starts']} starts"
    if reach["median"] is not None:
        text += (f"; {reach['n_reached']} of {s['runs']} runs reach {THRESHOLD:g}, after a median of "
                 f"{reach['median']:.0f} trials")
    out.append(text + ".")
    top = max(by_label.values(), key=lambda e: e["stats"]["final"]["mean"])
    if top["label"] != summary["best"]:
        t, g = top["stats"], top["stats"]["generalisation"]
        out.append(f"Highest mean final reward: `{top['label']}`, {stats.format_ci(t['final'])}, "
                   f"{t['collapsed']['k']} of {t['runs']} collapsed"
                   + (f", but only {g['runs_all_starts']} of {t['runs']} runs solve all {g['starts']} starts."
                      if g is not None else "."))
    if summary["best_per_arm"]:
        parts = []
        for arm, label in summary["best_per_arm"].items():
            a = by_label[label]["stats"]
            parts.append(f"`{arm}` at its best rate (`{label}`): {stats.format_ci(a['final'])}, "
                         f"{a['collapsed']['k']}/{a['runs']} collapsed")
        out.append("Each arm at its best rate: " + "; ".join(parts) + ".")
    return out


def figure(summary: dict, jobs: list[Job], horizon: int):
    """Left: mean evaluation reward against trials with 95% bootstrap bands, one line per job. Right:
    each job's final reward, mean with its 95% interval, and its runs as dots."""
    from pipeline.reporting.figures import pyplot

    plt = pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 4.8), gridspec_kw={"width_ratios": [1.4, 1]})
    colours = plt.get_cmap("tab10")
    labels: list[str]
    labels, shown = [], 0
    for e, job in zip(summary["jobs"], jobs):  # study_summary keeps the order of the jobs
        s = e["stats"]
        if s is None:
            continue
        assert job.history is not None  # a job with statistics has a history (job_statistics)
        curves = np.asarray(job.history["eval_reward"], dtype=float)
        trials = np.arange(curves.shape[1]) * s["trials_per_update"]
        colour = colours(shown % 10)
        shown += 1
        if curves.shape[0] >= 2:
            band = stats.curve_band(curves)
            left.fill_between(trials, band["low"], band["high"], color=colour, alpha=0.15, linewidth=0)
        left.plot(trials, curves.mean(axis=0), color=colour, label=e["label"])
        f = s["final"]
        right.errorbar([len(labels)], [f["mean"]], yerr=[[f["mean"] - f["ci_low"]], [f["ci_high"] - f["mean"]]],
                       color=colour, marker="o", capsize=4)
        right.scatter(np.full(len(s["final_per_run"]), len(labels)) + 0.15, s["final_per_run"], color=colour,
                      s=8, alpha=0.6)
        labels.append(e["label"].split("=", 1)[-1])
    left.axhline(-horizon, color="grey", lw=0.8, ls=":")
    left.axhline(THRESHOLD, color="grey", lw=0.8, ls="--", label=f"{THRESHOLD:g} (paper's best run)")
    left.set_xlabel("trials")
    left.set_ylabel("evaluation reward (mean over runs, 95% bootstrap band)")
    left.legend(fontsize=7, loc="lower right")
    right.set_xticks(range(len(labels)), labels, rotation=45, ha="right", fontsize=8)
    right.set_ylabel("final reward: mean [95% CI], dots: runs")
    bad = [e["label"] for e in summary["jobs"] if e["status"] != "ok"]
    title = f"study {summary['study']}"
    if bad:
        title += f" (not ok: {', '.join(bad)})"
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def png_bytes(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    return buffer.getvalue()


def markdown(summary: dict, frame: pd.DataFrame, command: str, sweep_dir: Path) -> str:
    lines = [f"# Study `{summary['study']}`", "", f"Sweep directory `{sweep_dir}`: {len(summary['jobs'])} jobs, "
             f"{summary['ok']} ok." + (f" Launched as `{command}`." if command else ""), ""]
    lines += sentences(summary) + [""]
    lines += ["Final reward: noise-free evaluation from the training start after the last update (0 per step in "
              "the target region, else -1). Intervals: 95% bootstrap (BCa) of the mean over runs; collapse: "
              "Wilson 95%. Trials to reach: the first round whose evaluation is at least "
              f"{THRESHOLD:g} (the paper's best single run), in trials (updates x trials per update); to settle: "
              "from when on every evaluation stays within 10% of the run's final reward. Runs solving all starts: "
              "the run's final policy succeeds from every start of the generalisation grid.", ""]
    lines += [frame.to_markdown(index=False, disable_numparse=True), ""]
    return "\n".join(lines)
