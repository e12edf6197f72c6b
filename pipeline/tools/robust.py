"""Tool ``python -m pipeline.tools.robust`` (``make robust``): how robust the cart-pole learners' controllers are.

The study of issue 22: each arm is a learner trained by ``pipeline.stages.train`` (a sweep job of
``conf/sweep/robust.yaml``, or the paper's regularised learner, ``data/cartpole/train/reg``), and
every run's final policy is measured on every axis at once:

- ``reward_final``: the noise-free evaluation from the training start after the last update
  (mean with its 95% bootstrap interval, :func:`pipeline.reporting.stats.summary`);
- ``runs_all_66``: runs whose final policy succeeds from all starts of the generalisation grid;
- ``roa_fraction``: the share of the region-of-attraction grid (``cartpole.analyse.roa``, 41 x 41)
  it succeeds from (the generalisation rule);
- ``perturbation_5pct``: the references stage's method: ``references.draws`` copies of its
  parameters, each times (1 + 0.05 z), z ~ N(0, 1), from the training start; the share that
  fail and their median return (:func:`zpolicy.references.parameter_perturbation`);
- ``destabilising_change``: the smallest change of its parameters that makes the linearised closed
  loop unstable (:func:`zpolicy.analysis.destabilising_change`; 0 for a policy already unstable);
- ``trials_to_62``: trials until the evaluation first reaches -62 (the paper's best single run);
- ``collapsed``: runs whose evaluation hit -H at some update (:func:`pipeline.reporting.metrics.collapsed`).

The imitation, the LQR anchor and the best static gain are measured the same way where it applies.
Writes ``<out>/robust/{study.json, table.md, table.csv, pareto.png}`` and
``<metrics>/robust.json`` (numbers only).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

THRESHOLD = -62.0  # the paper's best single run (pipeline.tools.sweeps.study)
PERTURBATION = 0.05


def _experiment():
    """The cart-pole experiment of today's composed config (params.yaml)."""
    from pipeline import experiments
    from pipeline.core.app import ROOT
    from pipeline.core.config import ConfigError
    import yaml

    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    cls = experiments.experiment_class("cartpole")
    try:
        return cls(cls.parse(params["cartpole"], "cartpole"), int(params["seed"]))
    except ConfigError as err:
        raise ValueError(f"params.yaml: {err}") from None


def _arm_files(path: Path) -> tuple[dict, dict]:
    history, summary = path / "history.npz", path / "summary.json"
    if not history.is_file() or not summary.is_file():
        raise FileNotFoundError(f"{path} holds no history.npz and summary.json of a training "
                                "(run pipeline.stages.train)")
    with np.load(history) as h:
        arrays = {k: h[k] for k in h.files}
    return arrays, json.loads(summary.read_text())


def measure_policies(exp, thetas: np.ndarray) -> dict:
    """Per-policy measures of ``thetas`` (n, d): generalisation successes, region of attraction, 5%
    perturbation, destabilising change."""
    from zpolicy import analysis as za
    from zpolicy.references import parameter_perturbation

    ref = exp.cfg.references
    gen = exp.generalise(thetas)
    roa = exp.generalise(thetas, exp.cfg.analyse.roa)["success"].mean(axis=1)
    pert = [parameter_perturbation(exp.plant, exp.controller, th, exp.start, ref.horizon, PERTURBATION, ref.draws,
                                   seed=exp.seed) for th in thetas]
    plant_ss = za.linearise_plant(exp.plant)
    changes = [za.destabilising_change(plant_ss, exp.controller, th) for th in thetas]
    return {"generalisation_successes": [int(v) for v in gen["successes_per_run"]],
            "starts": int(gen["starts"].shape[0]),
            "roa_fraction": [float(v) for v in roa],
            "perturbation_5pct_failure": [float(p.failure_fraction) for p in pert],
            "perturbation_5pct_return": [float(p.median_return) for p in pert],
            "destabilising_change": [0.0 if c["crossed"] else float(c["norm"]) for c in changes]}


def measure_arm(exp, history: dict, summary: dict, seed: int = 0) -> dict:
    """Every measure of one arm, per run and summarised (see the module docstring)."""
    from pipeline.reporting import efficiency, stats
    from pipeline.reporting.metrics import collapsed

    learner = summary["learner"]
    curves = np.asarray(history["eval_reward"], float)
    thetas = np.asarray(history["theta"], float)[:, -1]
    per = measure_policies(exp, thetas)
    final = curves[:, -1]
    s = stats.summary(final, seed=seed)
    reach = efficiency.efficiency(curves, THRESHOLD, int(learner["trials_per_update"]))["reach"]
    reached = [v for v in reach["per_run"] if v is not None]
    runs = int(curves.shape[0])
    return {
        "learner": learner, "runs": runs,
        "final_per_run": [float(v) for v in final], "trials_to_62_per_run": reach["per_run"], **per,
        "summary": {
            "reward_final_mean": float(s["mean"]), "reward_final_ci": [float(s["ci_low"]), float(s["ci_high"])],
            "runs_all_66": int(sum(v == per["starts"] for v in per["generalisation_successes"])), "runs": runs,
            "roa_fraction_median": float(np.median(per["roa_fraction"])),
            "perturbation_5pct_failure_median": float(np.median(per["perturbation_5pct_failure"])),
            "perturbation_5pct_return_median": float(np.median(per["perturbation_5pct_return"])),
            "destabilising_change_median": float(np.median(per["destabilising_change"])),
            # runs that never reach -62 count as never (inf) in the median
            "trials_to_62_median": float(np.median([np.inf if v is None else v for v in reach["per_run"]])),
            "runs_reaching_62": len(reached),
            "collapsed": int(collapsed(curves, int(learner["horizon"])).sum()),
        },
    }


def references(exp, data: Path, refs: Path) -> dict:
    """The imitation, the LQR anchor and the best static gain on the same axes (one controller each)."""
    from zpolicy.plants.cartpole import in_target, state_feedback_episodes
    from zpolicy.references import gain_perturbation

    initial = json.loads((data / "initial.json").read_text())
    theta0 = np.asarray(initial["theta"], float)
    out = {"imitation": {"reward_final": float(initial["imitated_return"]),
                         **{k: v[0] for k, v in measure_policies(exp, theta0[None]).items() if isinstance(v, list)}}}
    ref = exp.cfg.references
    gains = {"lqr": json.loads((data / "anchor.json").read_text())["gain"]}
    if refs.is_file():
        gains["static_gain"] = json.loads(refs.read_text())["references"]["static_gain"]["gains"]
    grid = exp.cfg.analyse.roa
    for name, K in gains.items():
        K = np.asarray(K, float).reshape(1, 4)
        ret, failed, final = state_feedback_episodes(exp.plant, K, exp.start[None], ref.horizon)
        _, f_roa, end = state_feedback_episodes(exp.plant, K, grid.starts(), grid.horizon)
        p = gain_perturbation(exp.plant, K, exp.start, ref.horizon, PERTURBATION, ref.draws, seed=exp.seed)
        out[name] = {"reward_final": float(np.asarray(ret).ravel()[0]),
                     "roa_fraction": float((~f_roa & in_target(exp.cfg.plant, end)).mean()),
                     "perturbation_5pct_failure": float(p.failure_fraction),
                     "perturbation_5pct_return": float(p.median_return)}
    return out


def pareto_figure(arms: dict, refs: dict):
    """Return against region of attraction, marker area by the 5% perturbation failure share."""
    from pipeline.reporting.figures import pyplot

    fig, ax = pyplot().subplots(figsize=(7.5, 5.0), layout="constrained")

    def size(failure):
        return 30 + 600 * failure

    for name, r in refs.items():
        ax.scatter([100 * r["roa_fraction"]], [r["reward_final"]], s=size(r["perturbation_5pct_failure"]),
                   marker="s", facecolors="none", edgecolors="0.3")
        ax.annotate(name, (100 * r["roa_fraction"], r["reward_final"]), textcoords="offset points", xytext=(6, -10),
                    fontsize=8, color="0.3")
    for i, (name, a) in enumerate(arms.items()):
        s = a["summary"]
        ax.scatter([100 * s["roa_fraction_median"]], [s["reward_final_mean"]],
                   s=size(s["perturbation_5pct_failure_median"]), color=f"C{i}", alpha=0.8,
                   label=f"{name} ({s['runs']} runs)")
        ax.errorbar([100 * s["roa_fraction_median"]], [s["reward_final_mean"]],
                    yerr=[[s["reward_final_mean"] - s["reward_final_ci"][0]],
                          [s["reward_final_ci"][1] - s["reward_final_mean"]]], color=f"C{i}", lw=1)
    ax.set_xlabel("region of attraction, % of the 41 x 41 grid (median run)")
    ax.set_ylabel("final return from the training start (mean, 95% CI)")
    ax.set_title("Return against robustness (marker area: share failing under 5% parameter errors)", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    return fig


def sentences(arms: dict, goals: dict) -> list[str]:
    """The study's findings, computed from the numbers."""
    out = []
    paper = arms.get("paper", {}).get("summary")
    for name, a in arms.items():
        s = a["summary"]
        lo, hi = s["reward_final_ci"]
        out.append(f"- `{name}`: final return {s['reward_final_mean']:.1f} [{lo:.1f}, {hi:.1f}], "
                   f"{s['runs_all_66']}/{s['runs']} runs solve all 66 starts, region of attraction "
                   f"{100 * s['roa_fraction_median']:.0f} % (median run), 5 % parameter errors fail "
                   f"{100 * s['perturbation_5pct_failure_median']:.1f} % (median return "
                   f"{s['perturbation_5pct_return_median']:.1f}), smallest destabilising change "
                   f"{s['destabilising_change_median']:.3g}, trials to -62 {s['trials_to_62_median']:.0f} "
                   f"({s['runs_reaching_62']}/{s['runs']} runs reach it), {s['collapsed']}/{s['runs']} collapsed.")
    if paper is not None:
        for name, a in arms.items():
            if name == "paper":
                continue
            s = a["summary"]
            better = [k for k, want in goals.items() if _better(s, paper, k, want)]
            out.append(f"- `{name}` against `paper`: better on {len(better)} of {len(goals)} axes"
                       f"{' (' + ', '.join(better) + ')' if better else ''}.")
    if "best" in arms:
        out.append(goal_sentence(arms["best"]["summary"]))
    return out


# issue 22's goals for the committed 20-run setting (arm "best"): key -> (bound, "min" (at least) or "max" (at most))
TARGETS = {"reward_final_mean": (-51.7, "min"), "runs_all_66": (20, "min"), "roa_fraction_median": (0.90, "min"),
           "perturbation_5pct_failure_median": (0.05, "max"), "trials_to_62_median": (1000, "max")}


def goal_sentence(s: dict) -> str:
    """Which of the goals (:data:`TARGETS`) the arm meets, and how far it is from the others."""
    met: list[str]
    missed: list[str]
    met, missed = [], []
    for key, (bound, kind) in TARGETS.items():
        value = s[key]
        ok = value >= bound if kind == "min" else value <= bound
        (met if ok else missed).append(f"{key} {value:.4g} ({'>=' if kind == 'min' else '<='} {bound:g}"
                                       + ("" if ok else f", {abs(value - bound):.3g} short") + ")")
    return (f"- Goals (issue 22) for `best`: met {len(met)} of {len(TARGETS)}"
            + (f": {'; '.join(met)}" if met else "") + (f". Missed: {'; '.join(missed)}." if missed else "."))


def _better(s: dict, paper: dict, key: str, want: str) -> bool:
    if key == "runs_all_66":
        return s[key] / s["runs"] > paper[key] / paper["runs"]
    return s[key] > paper[key] if want == "max" else s[key] < paper[key]


GOALS = {"reward_final_mean": "max", "runs_all_66": "max", "roa_fraction_median": "max",
         "perturbation_5pct_failure_median": "min", "trials_to_62_median": "min", "collapsed": "min"}


def markdown(arms: dict, refs: dict, lines: list[str], arm_dirs: dict) -> str:
    head = ["# Study `robust`", "",
            "Learners that keep the controller robust (issue 22): the certified step, trials from the start box, "
            "trials on perturbed plants, and their combination, each against the paper's regularised learner. "
            "Every run's final policy is measured on every axis (the module docstring of `pipeline/tools/robust.py` "
            "defines each); `pareto.png` plots return against region of attraction.", ""]
    rows = ["| arm | runs | final [95% CI] | all 66 | RoA (median) | 5% fail (median) | 5% return (median) | "
            "destab. change (median) | trials to -62 (median) | collapsed | from |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, a in arms.items():
        s = a["summary"]
        rows.append(f"| {name} | {s['runs']} | {s['reward_final_mean']:.1f} [{s['reward_final_ci'][0]:.1f}, "
                    f"{s['reward_final_ci'][1]:.1f}] | {s['runs_all_66']}/{s['runs']} | "
                    f"{100 * s['roa_fraction_median']:.1f} % | {100 * s['perturbation_5pct_failure_median']:.1f} % | "
                    f"{s['perturbation_5pct_return_median']:.1f} | {s['destabilising_change_median']:.3g} | "
                    f"{s['trials_to_62_median']:.0f} | {s['collapsed']}/{s['runs']} | `{arm_dirs[name]}` |")
    ref_rows = ["", "References (one controller each):", "",
                "| controller | return | RoA | 5% fail | 5% return |", "|---|---|---|---|---|"]
    for name, r in refs.items():
        ref_rows.append(f"| {name} | {r['reward_final']:.1f} | {100 * r['roa_fraction']:.1f} % | "
                        f"{100 * r['perturbation_5pct_failure']:.1f} % | {r['perturbation_5pct_return']:.1f} |")
    return "\n".join(head + rows + ref_rows + ["", "Findings:", ""] + lines + [""])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", action="append", default=[], metavar="NAME=DIR",
                        help="an arm: a folder with history.npz and summary.json (a training's out_dir or sweep job)")
    # the folders come from the caller (make robust), as a stage's come from dvc.yaml
    parser.add_argument("--data", type=Path, required=True,
                        help="the cart-pole stage outputs (initial.json, anchor.json)")
    parser.add_argument("--references", type=Path, required=True,
                        help="the references stage's metrics (its best static gain)")
    parser.add_argument("--out", type=Path, required=True, help="root of the study folders")
    parser.add_argument("--metrics", type=Path, required=True, help="folder of robust.json")
    args = parser.parse_args(argv)
    arm_dirs = {}
    for spec in args.arm:
        name, sep, folder = spec.partition("=")
        if not sep or not name or not folder:
            print(f"error: --arm must be NAME=DIR, got {spec!r}", file=sys.stderr)
            return 2
        arm_dirs[name] = folder
    if not arm_dirs:
        print("error: name at least one --arm NAME=DIR", file=sys.stderr)
        return 2
    try:
        exp = _experiment()
        loaded = {name: _arm_files(Path(d)) for name, d in arm_dirs.items()}
        policy = {"degrees": list(exp.cfg.policy.degrees), "sigma": exp.cfg.policy.sigma, "mode": exp.cfg.policy.mode}
        for name, (_, summary) in loaded.items():
            if summary.get("experiment") != "cartpole" or summary.get("policy") != policy:
                raise ValueError(f"arm {name} ({arm_dirs[name]}) is not a cart-pole training with today's policy "
                                 f"{policy}")
        arms = {}
        for name, (history, summary) in loaded.items():
            print(f"measuring arm {name} ({arm_dirs[name]}, {history['theta'].shape[0]} runs)", file=sys.stderr)
            arms[name] = measure_arm(exp, history, summary)
        refs = references(exp, args.data, args.references)
    except (FileNotFoundError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    out = args.out / "robust"
    out.mkdir(parents=True, exist_ok=True)
    lines = sentences(arms, GOALS)
    (out / "study.json").write_text(json.dumps({"arms": arms, "references": refs, "dirs": arm_dirs}, indent=1) + "\n")
    (out / "table.md").write_text(markdown(arms, refs, lines, arm_dirs))
    import pandas as pd

    pd.DataFrame({n: a["summary"] for n, a in arms.items()}).T.to_csv(out / "table.csv")
    fig = pareto_figure(arms, refs)
    fig.savefig(out / "pareto.png", dpi=110, metadata={"Software": None})
    from pipeline.core.io import check_metrics

    metrics = {}
    for n, a in arms.items():  # a median that is not finite (most runs never reach -62) is no metric: say so
        metrics[n] = {k: v for k, v in a["summary"].items() if not (isinstance(v, float) and not np.isfinite(v))}
        for k in sorted(set(a["summary"]) - set(metrics[n])):
            print(f"warning: arm {n}: {k} is {a['summary'][k]} (left out of robust.json; see table.md)",
                  file=sys.stderr)
    check_metrics("robust", {"robust": metrics})
    args.metrics.mkdir(parents=True, exist_ok=True)
    (args.metrics / "robust.json").write_text(json.dumps({"robust": metrics}, indent=2) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
