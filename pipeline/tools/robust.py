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

The static-gain front (:func:`front`): for each floor of ``--front-floors`` the full-state gain with
the best return from the training start among those that succeed from at least that share of a
coarse region-of-attraction grid (every :data:`FRONT_STRIDE`-th position and angle of the 41 x 41
grid, a subset of it), searched between 0 and :data:`FRONT_SCALE` times the LQR anchor's gain
(:func:`zpolicy.gain_front.region_constrained_gain`), then measured on the full grid and under 5 %
gain errors. It is what a static state feedback that measures the velocities reaches: where the
goals' return and region of attraction lie beyond it, the z-policies would have to beat it.

Writes ``<out>/robust/{study.json, table.md, table.csv, pareto.png}`` and
``<metrics>/robust.json`` (numbers only).

One module (about 420 lines) because it is one study: the measures and the words that report them
share the goals (:data:`TARGETS`, :data:`GOALS`) and the keys of ``study.json``, and the report stage
reads the same sentences (:func:`sentences`) from here, so that a study's wording is written once.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

THRESHOLD = -62.0  # the paper's best single run (pipeline.tools.sweeps.study)
PERTURBATION = 0.05
FRONT_FLOORS = (0.5, 0.7, 0.9)  # region-of-attraction floors of the static-gain front (0.9: the goal's)
FRONT_STRIDE = 4  # the front's search grid: every 4th position and angle of the 41 x 41 grid (11 x 11)
FRONT_SCALE = 1.5  # each gain searched between 0 and 1.5 times the LQR anchor's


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


def front(exp, data: Path, floors, seed: int = 0) -> list[dict]:
    """The static-gain front (module docstring): one entry per floor, measured like the references."""
    from zpolicy.gain_front import gain_front
    from zpolicy.plants.cartpole import in_target, state_feedback_episodes
    from zpolicy.references import gain_perturbation

    if not floors:
        return []
    ref, grid = exp.cfg.references, exp.cfg.analyse.roa
    K = np.asarray(json.loads((data / "anchor.json").read_text())["gain"], float).reshape(4)
    bounds = np.column_stack([FRONT_SCALE * np.minimum(K, 0.0), FRONT_SCALE * np.maximum(K, 0.0)])
    fine = grid.starts()
    xs, angles = grid.positions.values()[::FRONT_STRIDE], grid.angles.values()[::FRONT_STRIDE]
    coarse = np.array([(x, a) for a in angles for x in xs])
    out = []
    for point in gain_front(exp.plant, exp.start, ref.horizon, bounds, coarse, floors,
                            region_horizon=grid.horizon, seed=seed):
        G = point.gains.reshape(1, 4)
        _, failed, end = state_feedback_episodes(exp.plant, G, fine, grid.horizon)
        p = gain_perturbation(exp.plant, G, exp.start, ref.horizon, PERTURBATION, ref.draws, seed=exp.seed)
        out.append({"floor": point.floor, "feasible": point.feasible, "gains": [float(g) for g in point.gains],
                    "reward_final": point.return_, "search_grid": [len(xs), len(angles)],
                    "roa_fraction_search": point.region_share,
                    "roa_fraction": float((~failed & in_target(exp.cfg.plant, end)).mean()),
                    "perturbation_5pct_failure": float(p.failure_fraction),
                    "perturbation_5pct_return": float(p.median_return), "evaluations": point.evaluations})
    return out


def pareto_figure(arms: dict, refs: dict, static_front: list | None = None):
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
    if static_front:
        ax.plot([100 * f["roa_fraction"] for f in static_front], [f["reward_final"] for f in static_front],
                ls="--", color="0.45", lw=1, marker="d", ms=5, label="best static gain at a RoA floor")
        for f in static_front:
            ax.annotate(f">= {100 * f['floor']:.0f} %", (100 * f["roa_fraction"], f["reward_final"]),
                        textcoords="offset points", xytext=(-8, 7), fontsize=7, color="0.45")
    ax.set_xlabel("region of attraction, % of the 41 x 41 grid (median run)")
    ax.set_ylabel("final return from the training start (mean, 95% CI)")
    ax.set_title("Return against robustness (marker area: share failing under 5% parameter errors)", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    return fig


def sentences(arms: dict, goals: dict, static_front: list | None = None) -> list[str]:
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
    out += front_sentences(static_front or [])
    return out


def front_sentences(static_front: list) -> list[str]:
    """Where the goals' return and region of attraction lie against the static-gain front."""
    out = []
    bound_return, bound_roa = TARGETS["reward_final_mean"][0], TARGETS["roa_fraction_median"][0]
    for f in static_front:
        reach = (f"returns {f['reward_final']:.0f} from the training start with a region of attraction of "
                 f"{100 * f['roa_fraction']:.1f} % of the 41 x 41 grid (5 % gain errors fail "
                 f"{100 * f['perturbation_5pct_failure']:.1f} %)")
        if not f["feasible"]:
            reach = f"was not found (the closest reached {100 * f['roa_fraction_search']:.1f} % of the search grid)"
        out.append(f"- Static-gain front: the best full-state gain found that succeeds from at least "
                   f"{100 * f['floor']:.0f} % of the search grid {reach}.")
    at_goal = [f for f in static_front if f["feasible"] and f["floor"] >= bound_roa]
    if at_goal:
        f = min(at_goal, key=lambda f: f["floor"])
        gap = bound_return - f["reward_final"]
        where = (f"{gap:.1f} steps beyond what that static state feedback reaches" if gap > 0
                 else f"within it ({-gap:.1f} steps to spare)")
        out.append(f"- The goals' pair (return >= {bound_return:g} with a region of attraction >= "
                   f"{100 * bound_roa:.0f} %) lies {where}: the best static gain at that floor returns "
                   f"{f['reward_final']:.0f}, and the z-policies see positions only.")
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


def markdown(arms: dict, refs: dict, lines: list[str], arm_dirs: dict, static_front: list | None = None) -> str:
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
    front_rows = []
    if static_front:
        nx, na = static_front[0]["search_grid"]
        front_rows = ["", f"Static-gain front (the best full-state gain found at each region-of-attraction floor of "
                          f"the {nx} x {na} search grid, gains between 0 and {FRONT_SCALE:g} x the LQR anchor's; "
                          "RoA then on the full grid):", "",
                      "| floor | found | gains K | return | RoA (41 x 41) | 5% fail | 5% return |",
                      "|---|---|---|---|---|---|---|"]
        for f in static_front:
            front_rows.append(f"| {100 * f['floor']:.0f} % | {'yes' if f['feasible'] else 'no'} | "
                              f"{', '.join(f'{g:.2f}' for g in f['gains'])} | {f['reward_final']:.1f} | "
                              f"{100 * f['roa_fraction']:.1f} % | {100 * f['perturbation_5pct_failure']:.1f} % | "
                              f"{f['perturbation_5pct_return']:.1f} |")
    return "\n".join(head + rows + ref_rows + front_rows + ["", "Findings:", ""] + lines + [""])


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
    parser.add_argument("--front-floors", default=",".join(f"{f:g}" for f in FRONT_FLOORS), metavar="F,F,...",
                        help="region-of-attraction floors of the static-gain front, shares in [0, 1] "
                             "(default %(default)s; '' for none)")
    args = parser.parse_args(argv)
    try:
        floors = [float(f) for f in args.front_floors.split(",") if f.strip()]
    except ValueError:
        floors = [-1.0]
    if any(not 0.0 <= f <= 1.0 for f in floors):
        print(f"error: --front-floors must be shares in [0, 1] separated by commas, got {args.front_floors!r}",
              file=sys.stderr)
        return 2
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
        if floors:
            print(f"searching the static-gain front at floors {floors}", file=sys.stderr)
        static_front = front(exp, args.data, floors, seed=exp.seed)
    except (FileNotFoundError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    out = args.out / "robust"
    out.mkdir(parents=True, exist_ok=True)
    lines = sentences(arms, GOALS, static_front)
    (out / "study.json").write_text(json.dumps({"arms": arms, "references": refs, "front": static_front,
                                                "dirs": arm_dirs}, indent=1) + "\n")
    (out / "table.md").write_text(markdown(arms, refs, lines, arm_dirs, static_front))
    import pandas as pd

    pd.DataFrame({n: a["summary"] for n, a in arms.items()}).T.to_csv(out / "table.csv")
    fig = pareto_figure(arms, refs, static_front)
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
