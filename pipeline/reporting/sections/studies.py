"""The studies' sections: each study's question and computed headline, the best setting, the robust study."""

from __future__ import annotations

import json

STUDIES = {  # name -> the question it answers (reports/studies/<name>/, `make studies`)
    "trials": "How many trials per update does the regularised eNAC need (19 = n, 29 = 3/2 n, 38, 58)?",
    "sigma": "How much exploration noise (sigma 0.5, 1, 2, 4 N)?",
    "degree": "Which z-policy degree (2, 4, 6, 10, 14), each imitating the same demonstration?",
    "estimator": "eNAC with a constant or a time-variant baseline, or REINFORCE, each at its best of three rates?",
    "step": "A fixed learning rate or the KL-normalised step, at three sizes each?",
    "regulariser": "Which regulariser kind and strength?",
}


def best_section(root) -> list:
    """The studies' best setting rerun at the paper's full size, beside the paper's learners."""
    path = root / "best" / "study.json"
    if not path.exists():
        return ["Not run yet (`make studies` picks the best setting and reruns it at 20 runs).", ""]
    from pipeline.reporting.stats import format_ci

    summary = json.loads(path.read_text())
    entry = next(e for e in summary["jobs"] if e["stats"] is not None)
    s, gen = entry["stats"], entry["stats"]["generalisation"]
    reach = s["efficiency"]["reach"]
    out = ["The setting that learns best over the studies (ranked: every run solves every generalisation start, "
           "then the highest mean final reward, then the fewest median trials to reach -62), rerun at the "
           "paper's full size:", "",
           f"- `{entry['label']}`: final reward {format_ci(s['final'])} (mean [95% bootstrap CI], {s['runs']} runs), "
           f"median {s['final']['median']:.1f}, worst {min(s['final_per_run']):.0f}; {s['collapsed']['k']} runs "
           f"collapsed; {gen['runs_all_starts']} of {s['runs']} runs solve all {gen['starts']} starts; "
           f"{reach['n_reached']} runs reach -62"
           + (f", after a median of {reach['median']:.0f} trials." if reach["median"] is not None else ".")]
    side = summary.get("beside_paper") or {}
    fresh = side.get("fresh_runs")
    if fresh:
        out.append(f"- The setting was chosen on runs 0-{side['selection_runs'] - 1}; the {fresh['n']} fresh runs "
                   f"alone: {format_ci(fresh)}.")
    for label, t in side.items():
        if isinstance(t, dict) and "p_value" in t:
            out.append(f"- Against the {label} learner (Mann-Whitney U, final rewards): p = {t['p_value']:.3g}, "
                       f"P(best setting ends above) = {t['effect_size']:.2f}.")
    out += ["", "![Fig. 3 companion](studies/best/fig3_companion.png)", "",
            "Fig. 3 companion: the best setting (green) beside the paper's regularised (blue) and unregularised "
            "(red) learners; mean +- std (light) and the 95% bootstrap interval of the mean (dark).", ""]
    return out


def robust_section(root, unregularised: dict) -> list:
    """The robust-learning study (``make robust``): its findings, computed from ``robust/study.json``;
    ``unregularised`` holds the paper's unregularised learner's ``runs`` and ``runs_collapsed`` (for the alpha = 0
    arms)."""
    path = root / "robust" / "study.json"
    if not path.exists():
        return ["Not run yet (`make robust`).", ""]
    from pipeline.tools.robust import GOALS, sentences
    from pipeline.reporting.stats import wilson

    study = json.loads(path.read_text())
    runs = unregularised["runs"]
    collapse = []
    for name, arm in study["arms"].items():
        s = arm["summary"]
        if arm["learner"]["alpha"] == 0 and arm["learner"].get("certify"):
            a, b = wilson(s["collapsed"], s["runs"]), wilson(unregularised["runs_collapsed"], runs)
            collapse.append(f"- Does the certified step replace the regulariser? `{name}` (alpha = 0): "
                            f"{s['collapsed']}/{s['runs']} runs collapsed "
                            f"(Wilson 95% {a['ci_low']:.2f}-{a['ci_high']:.2f}), "
                            f"against {unregularised['runs_collapsed']}/{runs} of the paper's unregularised learner "
                            f"({b['ci_low']:.2f}-{b['ci_high']:.2f}).")
    return (["Learners that use the control analysis while they learn (issue 22): the certified step (each step "
             "halved until the new policy's linearised closed loop has spectral radius <= rho_max), trials from the "
             "66-start box, trials on plants with perturbed pole length and masses, and their combination; every "
             "run's final policy measured on every axis (`pipeline/tools/robust.py`); the static-gain front: the best "
             "full-state gain at each region-of-attraction floor.", ""]
            + sentences(study["arms"], GOALS, study.get("front")) + collapse
            + ["", "![return against robustness](studies/robust/pareto.png)", "",
               "Every arm and the references: [studies/robust/table.md](studies/robust/table.md).", ""])


def studies_section(root) -> list:
    """Per study: its question, the computed headline from ``study.json``, its figure and table."""
    from pipeline.tools.sweeps.study import sentences

    out = ["Each study is a Hydra sweep at the paper's length (10 runs x 200 updates, the paper's regularised "
           "learner otherwise), run by `make studies` and committed under `reports/studies/`; `dvc repro` reads "
           "the committed results. Intervals are 95% bootstrap intervals of the mean over runs; collapse "
           "fractions have Wilson intervals.", ""]
    for name, question in STUDIES.items():
        path = root / name / "study.json"
        out += [f"### Study `{name}`", "", question, ""]
        if not path.exists():
            out += ["Not run yet (`make studies`).", ""]
            continue
        summary = json.loads(path.read_text())
        out += sentences(summary) + ["", f"![study {name}](studies/{name}/figure.png)", "",
                                     f"Every job: [studies/{name}/table.md](studies/{name}/table.md).", ""]
    return out

