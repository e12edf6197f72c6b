"""Stage `report`: ``REPORT.md``, the paper's numbers beside ours, from the pipeline's outputs.

Reads from ``in_dir`` (``reports/``) the metrics, figures and the committed studies
(``studies/<name>/study.json``); nothing is typed in except the paper's own numbers, which are quoted as such.
The report holds nothing that changes between runs of the same commit (no wall times,
dates or revisions: the provenance is ``dvc.lock``), so it reproduces byte for byte.
"""

from __future__ import annotations

import importlib.metadata as md
import json
import logging
import sys

import numpy as np
import yaml

from pipeline import app
from pipeline.io import Folder

OUTPUTS = ("REPORT.md",)
log = logging.getLogger(__name__)

PACKAGES = ("numpy", "scipy", "pandas", "matplotlib", "mujoco", "hydra-core", "omegaconf", "dvc", "control")


def _fmt(x, digits=1) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, (int,)) and not isinstance(x, bool):
        return str(x)
    return f"{x:.{digits}f}"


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
    from pipeline.stats import format_ci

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
    from pipeline.robust import GOALS, sentences
    from pipeline.stats import wilson

    study = json.loads(path.read_text())
    runs = unregularised["runs"]
    collapse = []
    for name, arm in study["arms"].items():
        s = arm["summary"]
        if arm["learner"]["alpha"] == 0 and arm["learner"].get("certify"):
            a, b = wilson(s["collapsed"], s["runs"]), wilson(unregularised["runs_collapsed"], runs)
            collapse.append(f"- Does the certified step replace the regulariser? `{name}` (alpha = 0): "
                            f"{s['collapsed']}/{s['runs']} runs collapsed (Wilson 95% {a['ci_low']:.2f}-{a['ci_high']:.2f}), "
                            f"against {unregularised['runs_collapsed']}/{runs} of the paper's unregularised learner "
                            f"({b['ci_low']:.2f}-{b['ci_high']:.2f}).")
    return (["Learners that use the control analysis while they learn (issue 22): the certified step (each step "
             "halved until the new policy's linearised closed loop has spectral radius <= rho_max), trials from the "
             "66-start box, trials on plants with perturbed pole length and masses, and their combination; every "
             "run's final policy measured on every axis (`pipeline/robust.py`).", ""]
            + sentences(study["arms"], GOALS) + collapse
            + ["", "![return against robustness](studies/robust/pareto.png)", "",
               "Every arm and the references: [studies/robust/table.md](studies/robust/table.md).", ""])


def studies_section(root) -> list:
    """Per study: its question, the computed headline from ``study.json``, its figure and table."""
    from pipeline.sweeps.study import sentences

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


def _ci(st: dict, prefix: str, digits: int = 1) -> str:
    return (f"{st[prefix + '_mean']:.{digits}f} [{st[prefix + '_ci_low']:.{digits}f}, "
            f"{st[prefix + '_ci_high']:.{digits}f}]")


def statistics_section(cp: dict, rb: dict) -> list:
    """Final rewards with intervals, collapse with Wilson intervals, trials to -62, and the U test."""
    learners = [(name, cp[name]["statistics"], cp[name]) for name in ("regularised", "unregularised") if name in cp]
    head = "| | " + " | ".join(n for n, _, _ in learners) + " |"
    rows = [head, "|---" * (len(learners) + 1) + "|"]

    def row(label, cell):
        rows.append(f"| {label} | " + " | ".join(cell(st, m) for _, st, m in learners) + " |")

    row("final reward, mean [95% bootstrap CI]", lambda st, m: _ci(st, "final"))
    row("final reward, median / IQM", lambda st, m: f"{st['final_median']:.1f} / {st['final_iqm']:.1f}")
    row("collapsed runs [Wilson 95%]", lambda st, m: (f"{m['runs_collapsed']}/{cp['runs']} "
                                                      f"[{st['collapse_ci_low']:.2f}, {st['collapse_ci_high']:.2f}]"))
    row("runs reaching -62 (the paper's best run)", lambda st, m: f"{st['runs_reaching_threshold']}/{cp['runs']}")
    row("trials to reach -62, median (min-max)",
        lambda st, m: (f"{st['trials_to_reach_median']:.0f} ({st['trials_to_reach_min']}-{st['trials_to_reach_max']})"
                       if st["runs_reaching_threshold"] else "never"))
    row("trials until within 10% of the final reward, median (min-max)",
        lambda st, m: f"{st['trials_to_settle_median']:.0f} ({st['trials_to_settle_min']}-{st['trials_to_settle_max']})")
    out = ["Every learner's runs, from the final noise-free evaluation after the last update; trials count "
           "updates x trials per update (the evaluation episodes not included, as in the paper's 5800).", ""]
    out += rows + [""]
    from pipeline.metrics import PAPER_TRIALS

    out += [f"For comparison: the paper's learner used {PAPER_TRIALS['paper']} trials (29 x 200) and Riedmiller "
            f"et al. {PAPER_TRIALS['riedmiller']}.", ""]
    test = cp.get("reg_vs_unreg")
    if test:
        out += [f"Regularised against unregularised final rewards (Mann-Whitney U, two-sided): U = {test['u']:.1f}, "
                f"p = {test['p_value']:.3g}; the probability that a regularised run ends above an unregularised one "
                f"is {test['effect_size']:.2f} (rank-biserial r = {test['rank_biserial']:.2f}; "
                f"{test['n_a']} and {test['n_b']} runs).", ""]
    st = rb.get("statistics")
    if st:
        out += [f"Robot ({rb['seeds']} seeds): final trial reward {_ci(st, 'reward_final')} (mean [95% bootstrap CI]), "
                f"median {st['reward_final_median']:.1f}; interception time {_ci(st, 'intercept_time_final_s', 2)} s "
                f"(per seed the mean over its {rb['eval_trials_per_seed']} evaluation trials).", ""]
    return out


def references_section(ref: dict) -> list:
    """The learned runs beside the LQR anchor and the best static full-state gain: return, starts, robustness."""
    sizes = [k for k in ref["lqr"] if k.startswith("perturbed_")]
    head = ["controller", "return from the training start", f"starts solved (of {ref['starts']})"]
    head += [f"{k[len('perturbed_'):].replace('pct', '%')} errors: median return, failed" for k in sizes]
    rows = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    entries = [("full-state LQR (anchor)", ref["lqr"]), ("best static full-state gain", ref["static_gain"])]
    entries += [(f"learned, {name} run (run {e['run']})", e) for name, e in ref["learned"].items()]
    for label, e in entries:
        cells = [label, f"{e['return']:.0f}", str(e["generalisation_successes"])]
        cells += [f"{e[k]['median_return']:.1f}, {100 * e[k]['failure_fraction']:.1f}%" for k in sizes]
        rows.append("| " + " | ".join(cells) + " |")
    sg, behind = ref["static_gain"], ref["steps_behind_static_gain"]
    out = [f"Returns are noise-free {ref['horizon']}-step episodes from the training start (reward units are steps "
           "outside the target). The static gain u = -K s sees the whole state (velocities too) and was searched by "
           f"differential evolution on this return ({sg['generations']} generations, {sg['evaluations']} episodes; "
           "K = (" + ", ".join(f"{k:.1f}" for k in sg["gains"]) + ")). Errors: every gain, or every z-policy "
           "parameter, times (1 + rel z) with z ~ N(0, 1).", ""]
    out += rows + [""]
    out += [f"The learned runs trail the best static gain by {behind['best']:.0f} (best), {behind['median']:.0f} "
            f"(median) and {behind['worst']:.0f} (worst run) steps from the training start, and the LQR anchor by "
            f"{ref['steps_behind_lqr']['best']:.0f}, {ref['steps_behind_lqr']['median']:.0f} and "
            f"{ref['steps_behind_lqr']['worst']:.0f} (a negative number: the learned run is ahead).", ""]
    return out


def _range(summary: dict, digits: int = 3) -> str:
    """'median m (min a to max b)' of a _summary dict from pipeline.analysis."""
    if summary.get("median") is None:
        return "n/a (no finite value)"
    return (f"median {summary['median']:.{digits}g} (min {summary['min']:.{digits}g}, max {summary['max']:.{digits}g}, "
            f"{summary['finite']} finite)")


def analysis_section(an: dict) -> list:
    """The "Control analysis" section: every sentence from a number of metrics/analysis.json."""
    rho, pred, long = an["closed_loop_spectral_radius"], an["linear_prediction"], an["long_horizon"]
    learners = [v for v in pred]
    out = ["The plant is linearised by MuJoCo (`mjd_transitionFD`) at the upright rest state over one control "
           "period, outputs (x, angle); each policy's two z-policies close the loop as in the rollouts "
           "(e = -y, u = R1(e1) + R2(e2)).", ""]
    def spread(values) -> dict:
        v = np.asarray(values, float)
        return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max()), "finite": int(v.size)}

    finals = "; ".join(f"{v}: {_range(spread(rho[v + '_final']), 4)}" for v in learners)
    out += [f"- Closed-loop spectral radius: imitation {rho['imitation']:.4f}, LQR anchor {rho['lqr']:.4f}; final "
            f"policies {finals}."]
    for v in learners:
        p = pred[v]
        total = sum(p[k] for k in ("stable_good", "stable_bad", "unstable_good", "unstable_bad"))
        out.append(f"- Does linear stability predict the 10 s evaluation ({v}, {total} policies: every update of "
                   f"every run)? Stable and reaching the target: {p['stable_good']}; stable but failing or never "
                   f"reaching it: {p['stable_bad']}; linearly unstable yet reaching the target: {p['unstable_good']} "
                   f"({p['unstable_good_final']} of them final policies); unstable and failing: {p['unstable_bad']}.")
        lh = long[v]
        out.append(f"  Over {long['steps']} steps the final {v} policies fail {lh['failed_from_training_start']} of "
                   f"{lh['runs']} times from the training start and {lh['failed_from_disturbance']} of {lh['runs']} "
                   f"from a disturbance of {long['disturbance']} (x m, angle rad); of the "
                   f"{lh['linearly_unstable_finals']} linearly unstable ones, {lh['linearly_unstable_finals_failing']} "
                   f"fail; of the stable ones, {lh['linearly_stable_finals_failing']} fail.")
    for group, m in an["margins"].items():
        def pick(key, digits=3):
            return _range(m[key], digits) if key in m else "n/a"

        out.append(f"- Margins at the plant input, {group}: the loop gain may be scaled from "
                   f"{pick('gain_margin_lower')} to {pick('gain_margin_upper')} before instability; phase margin "
                   f"{pick('phase_margin_deg')} deg; delay margin {pick('delay_margin_periods')} control periods; "
                   f"disk margin alpha {pick('disk_margin_alpha')}.")
    for group, sens in an["sensitivity"].items():
        line = (f"- Smallest destabilising parameter change, {group} ({sens['linearly_stable']} of {sens['policies']} "
                f"linearly stable): |d theta| {_range(sens['norm'])}, relative to |theta| {_range(sens['relative'])}")
        if sens["policies"] > sens["linearly_stable"]:
            line += (f"; the {sens['policies'] - sens['linearly_stable']} unstable ones need a stabilising change of "
                     f"{_range(sens['stabilising_norm'])}")
        out.append(line + ".")
    reference = an["sensitivity"]["imitation"]["norm"].get("median")
    for v, st in an["steps"].items():
        out.append(f"- Steps the {v} learner took: |step| {_range(st['step_norm'])}; their component along the most "
                   f"sensitive direction of the final policy {_range(st['along_final_direction'])}, along that of "
                   f"the imitation {_range(st['along_imitation_direction'])}.")
        if reference and "median" in st["step_norm"] and "max" in st["along_imitation_direction"]:
            out.append(f"  Against the imitation's distance to instability ({reference:.3g}): the median {v} step is "
                       f"{st['step_norm']['median'] / reference:.2g} times it, the largest "
                       f"{st['step_norm']['max'] / reference:.2g} times; along the imitation's most sensitive direction "
                       f"the largest step component is {st['along_imitation_direction']['max'] / reference:.2g} times it.")
    roa = an["region_of_attraction"]
    fractions = ", ".join(f"{k} {v:.0%}" for k, v in roa["fraction"].items())
    out += [f"- Region of attraction ({roa['grid'][0]} x {roa['grid'][1]} starts): {fractions} of the grid.", "",
            "![closed-loop spectral radius](figures/analysis_spectral_radius.png)", "",
            "![pole-zero maps](figures/analysis_poles.png)", "", "![Bode plots](figures/analysis_bode.png)", "",
            "![region of attraction](figures/analysis_roa.png)", ""]
    return out


def _robot_rules(rb: dict, own: str) -> list:
    """(name, metric suffix) of the robot's capture rules: the plant's own (``own``) first, then
    ``evaluate.rules``."""
    others = sorted({k[len("capture_rate_final_"):] for k in rb if k.startswith("capture_rate_final_")})
    return [(own, "")] + [(name, f"_{name}") for name in others]


def robot_rules_text(params: dict, rb: dict) -> str:
    """The capture rules and the keep test, in words, from the robot's params."""
    robot = params.get("robot", {})
    plant, rules = robot.get("plant", {}), robot.get("evaluate", {}).get("rules", {})
    keys = ("capture_gap", "capture_speed", "capture_steps")
    own = plant.get("capture_rule", "proximity")
    if own == "dribbler":
        text = (f"Capture rules. `dribbler` (the plant's, used in learning): the ball touches both rollers and its "
                f"speed relative to the robot is at most {plant['capture_speed']:g} m/s, for "
                f"{plant['capture_steps']} consecutive control steps (contacts read from MuJoCo).")
    else:
        text = (f"Capture rules. `{own}` (the plant's, used in learning): "
                + ", ".join(f"{k} {plant[k]:g}" for k in keys) + ".")
    for name, over in rules.items():
        text += (f" `{name}`: " + ", ".join(f"{k} {v:g}" if isinstance(v, (int, float)) else f"{k} {v}"
                                            for k, v in over.items()) + ".")
    text += (" `proximity` needs no contact: the ball centre within capture_gap of touching the bumper, "
             "between the arms, at most capture_speed relative to the robot, for capture_steps steps.")
    if "kept_rate_final" in rb:
        text += (f" Keep test: from its state at capture, a captured trial drives on for {plant['keep_time']:g} s, "
                 f"forward at {plant['keep_speed']:g} m/s while turning at {plant['keep_yaw_rate']:g} rad/s; it "
                 "kept the ball if the ball touched both rollers at the end of every control step.")
    return text


# Published deep-RL results on the same tasks, quoted (never computed here): Tianshou's MuJoCo benchmark,
# examples/mujoco/README.md of github.com/thu-ml/tianshou, returns within 1M environment steps on the -v2 tasks.
PUBLISHED = {
    "InvertedPendulum": {"SAC": "1000", "TD3": "1000", "PPO": "1000", "NPG": "1000"},
    "InvertedDoublePendulum": {"SAC": "9359.5 +- 0.4", "TD3": "9349.2 +- 14.3", "PPO": "9231.3 +- 270.4",
                               "NPG": "9243.2"},
}
PUBLISHED_BUDGET = 1_000_000


def gym_section(gym: dict) -> list:
    """The configured experiments scored by Gymnasium itself beside the published deep-RL results."""
    if not gym:
        return ["No configured experiment names a Gymnasium environment.", ""]
    out = ["Each configured experiment's demonstrator, imitation and deployed learned policy (the run with the best "
           "final evaluation return) scored by Gymnasium's own environment, reward and termination "
           "(`zpolicy.gym`, episodes from `reset(seed=0..)`); environment steps: everything the pipeline "
           "simulated to make the policy (the demonstration, the imitation's check, every exploring trial and "
           "line-search rollout of every run; evaluations not counted). The deployed policy files are "
           "`reports/policies/<experiment>.json`.", "",
           "| environment | demonstrator mean | imitation mean | learned mean (std, min) | "
           "episodes to the time limit | environment steps |", "|---|---|---|---|---|---|"]
    for env_id, r in gym.items():
        out.append(f"| {env_id} | {_fmt(r['demonstrator_mean'])} | {_fmt(r['imitation_mean'])} | "
                   f"{_fmt(r['mean'])} ({_fmt(r['std'])}, {_fmt(r['min'])}) | {r['full_length']}/{r['episodes']} | "
                   f"{r['env_steps']:,} |")
    out += ["", f"Published deep-RL results (Tianshou's MuJoCo benchmark, `examples/mujoco/README.md` of "
            f"thu-ml/tianshou: returns within {PUBLISHED_BUDGET:,} environment steps on the -v2 tasks):", "",
            "| task | SAC | TD3 | PPO | NPG |", "|---|---|---|---|---|"]
    for task, row in PUBLISHED.items():
        if any(env_id.startswith(task + "-") for env_id in gym):
            out.append(f"| {task} | {row['SAC']} | {row['TD3']} | {row['PPO']} | {row['NPG']} |")
    return out + [""]


def models_section(models: dict) -> list:
    """The configured experiments' control analysis (stage analyse_model, collected in metrics/models.json)."""
    if not models:
        return ["No configured experiment.", ""]
    out = ["The configured plants linearised by MuJoCo (`zpolicy.linearise`: `mjd_transitionFD` chained over the "
           "substeps, or centred differences of the control-period step where MuJoCo refuses the integrator, as for "
           "RK4), closed with each z-policy controller in state space (stage `analyse_model`): the closed loop's "
           "spectral radius, the disk margin and the classical margins at the plant input, and the share of the "
           "experiment's region-of-attraction slice (two start coordinates, `<experiment>.analyse.roa`) from which "
           "the episode does not fail.", "",
           "| experiment | policy | spectral radius | disk margin alpha | gain margin (lower, upper) | "
           "phase margin, deg | region of attraction |", "|---|---|---|---|---|---|---|"]
    for name, rows in models.items():
        for what, r in rows.items():
            gm = f"{_fmt(r.get('gain_margin_lower'), 3)}, {_fmt(r.get('gain_margin_upper'), 3)}"
            out.append(f"| {name} | {what} | {r['spectral_radius']:.4f} | {_fmt(r.get('disk_margin_alpha'), 3)} | "
                       f"{gm} | {_fmt(r.get('phase_margin_deg'), 1)} | {100 * r['roa_fraction']:.0f} % |")
    return out + [""]


def clips_section(root, configured: list) -> list:
    """The clips of stage ``media``: the paper's plants', then each configured experiment's ``media/<name>.gif``."""
    missing = [f"media/{n}.gif" for n in configured if not (root / "media" / f"{n}.gif").exists()]
    if missing:
        raise FileNotFoundError(f"{root / missing[0]} is missing; run `dvc repro media_model`")
    out = ["![cart-pole: imitation, best regularised run](media/cartpole_reg.gif) "
           "![cart-pole: worst unregularised run](media/cartpole_unreg.gif) "
           "![robot: imitation, optimised](media/robot.gif)", "",
           "From the training start, noise-free (stage `media`), each panel captioned with its policy, its return "
           "over the clip and the time: the cart-pole's imitation (left) beside the best regularised run's final "
           "policy (right); the unregularised run that ends worst; the robot's imitation (left) beside the "
           "optimised interception of its best seed (right). `python -m pipeline.play` renders any other policy.", ""]
    if configured:
        out += [" ".join(f"![{n}: imitation, deployed run](media/{n}.gif)" for n in configured), "",
                "The configured experiments (" + ", ".join(f"`{n}`" for n in configured) + "), the same way: the "
                "imitation (left) beside the deployed learned run (right, the one scored in Gymnasium), from "
                "`train.start`, seen by the camera of `<experiment>.media`.", ""]
    return out


def build(inputs: Folder, params: dict) -> str:
    cp = inputs.metrics("cartpole")
    rb = inputs.metrics("robot")
    nls = rb.get("no_line_search")
    noise = params.get("robot", {}).get("plant", {})
    own = noise.get("capture_rule", "proximity")
    reg, unreg = cp["regularised"], cp["unregularised"]
    n_trials = cp["trials_per_update"] * cp["updates"]
    faster = (rb["intercept_time_initial_s"] - rb["intercept_time_final_s"]
              if rb["intercept_time_initial_s"] is not None and rb["intercept_time_final_s"] is not None else None)
    rows = [
        ("Cart-pole: trials per update x updates", "29 x 200 = 5800",
         f"{cp['trials_per_update']} x {cp['updates']} = {n_trials} per run, {cp['runs']} runs per learner",
         "learner settings"),
        ("Cart-pole: regularised learner, reward at update 0 -> last (Fig. 3)", "rises to the next local optimum",
         f"{_fmt(reg['reward_initial_mean'])} -> {_fmt(reg['reward_final_mean'])} +- {_fmt(reg['reward_final_std'])}",
         "noise-free evaluation episode from the training start, mean +- std over runs"),
        ("Cart-pole: best single run", "-62 (not reproduced by the authors)", _fmt(reg["reward_final_best"]),
         "best run's final evaluation reward"),
        ("Cart-pole: full-state LQR anchor", "not in the paper", _fmt(cp["lqr_anchor_reward"]),
         "discrete LQR on the linearised plant, sees velocities"),
        ("Cart-pole: unregularised learner's drop (Fig. 3)", "about -370 after one update",
         f"largest drop in one update: {_fmt(unreg['largest_one_update_drop'])}, to "
         f"{_fmt(unreg['reward_after_largest_drop'])}; mean curve reaches {_fmt(unreg['mean_curve_min'])} at "
         f"update {unreg['mean_curve_argmin']}; {unreg['runs_collapsed']} of {cp['runs']} runs collapse to "
         f"-{cp['horizon']}; final {_fmt(unreg['reward_final_mean'])}",
         f"same evaluation, alpha = {cp['alpha']['unreg']:g}"),
        ("Cart-pole: regularised learner's largest drop in one update", "(the term prevents the random walk)",
         _fmt(reg["largest_one_update_drop"]) if reg["largest_one_update_drop"] > 0 else "no update lowered it",
         f"same evaluation, alpha = {cp['alpha']['reg']:g}"),
        ("Cart-pole: generalisation from the 66 starts", "66 of 66",
         f"regularised {reg['generalisation_successes']} of {reg['generalisation_starts']} "
         f"({reg['generalisation_runs_all_starts']} of {cp['runs']} runs succeed from every start); "
         f"unregularised {unreg['generalisation_successes']} of {unreg['generalisation_starts']}",
         "final policy of every run from each start of the grid; success: no failure and in the target region "
         "at the end"),
        ("Learning faults: diverged trials, skipped updates, runs ending with an unstable policy", "not reported",
         "; ".join(f"{name} {m['diverged_trials']}, {m['skipped_updates']}, {m['runs_unstable_at_end']} "
                   f"(largest pole radius {_fmt(m['max_spectral_radius'], 3)})"
                   for name, m in (("regularised", reg), ("unregularised", unreg), ("robot", rb))),
         "diverged: non-finite control or simulation; a skipped update has fewer than two finite trials or "
         "overflowed (History.method); pole radius of the policy's z-policies (History.spectral_radius)"),
        ("Robot: trials per update x updates", "14 x 5",
         f"{rb['trials_per_update']} x {rb['updates']} = {rb['exploring_trials_total']} exploring trials + "
         f"{rb['updates']} x {rb['line_search_rollouts_per_update']} line-search rollouts = {rb['trials_total']} "
         f"trials per seed, {rb['seeds']} seeds" + (f"; without the line search {nls['trials_total']}" if nls else ""),
         "every rollout learning used (not counted: the final round's trials and one noise-free evaluation per "
         f"round, {rb['monitoring_rollouts_total']} per seed, which only measure)"),
        ("Robot: reward (Fig. 5)", "-198 -> -135",
         f"exploring trials {_fmt(rb['reward_initial_mean'])} -> {_fmt(rb['reward_final_mean'])} (improved in "
         f"{rb['seeds_improved']} of {rb['seeds']} seeds); noise-free evaluation "
         f"{_fmt(rb['eval_reward_initial_mean'])} -> {_fmt(rb['eval_reward_final_mean'])}"
         + (f"; without the line search {_fmt(nls['reward_final_mean'])} and {_fmt(nls['eval_reward_final_mean'])}"
            if nls else ""),
         "Fig. 5's reward is the mean of the update's exploring trials (mean over seeds); the evaluation: "
         f"{rb['eval_trials_per_seed']} trials per seed with sensor noise and no exploration"),
        ("Robot: interception time", "about 2 s faster",
         "; ".join(f"{name} {_fmt(rb['intercept_time_initial_s' + sfx], 2)} s -> "
                   f"{_fmt(rb['intercept_time_final_s' + sfx], 2)} s"
                   for name, sfx in _robot_rules(rb, own))
         + (f"; without the line search {_fmt(nls['intercept_time_final_s'], 2)} s" if nls else ""),
         f"{rb['eval_trials_per_seed']} noise-seeded evaluation trials per seed, mean over the captured ones; "
         "the rules are defined below the table"),
        ("Robot: ball kept", "still keeps the ball",
         "capture rate " + "; ".join(f"{name} {_fmt(rb['capture_rate_initial' + sfx], 2)} -> "
                                     f"{_fmt(rb['capture_rate_final' + sfx], 2)}" for name, sfx in _robot_rules(rb, own))
         + (f"; kept after capture {_fmt(rb['kept_rate_initial'], 2)} -> {_fmt(rb['kept_rate_final'], 2)}"
            if "kept_rate_final" in rb else "")
         + (f"; without the line search captured {_fmt(nls['capture_rate_final'], 2)}" if nls else ""),
         "same evaluation trials; kept: of the captured trials, those still holding the ball while the robot "
         "drives on (the keep test below)"),
    ]
    out = ["# zpolicy report", "",
           "Generated by the `report` stage of `dvc repro` from the pipeline's outputs; do not edit by hand.", "",
           "## The paper's numbers and ours", "",
           "| quantity | paper | ours | how ours was measured |", "|---|---|---|---|"]
    out += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    failed = reg.get("generalisation_failed_starts") or []
    if failed:
        listed = "; ".join(f"x = {x:+.2f} m, angle = {a:+.3f} rad ({c} runs)" for x, a, c in failed)
        out += ["", f"Regularised generalisation failures, by start: {listed}. All of them are corners of the "
                "grid where the cart starts far out and the pole leans further outwards, the starts that need "
                "the most force against the +-10 N limit."]
    out += ["", robot_rules_text(params, rb)]
    out += ["", f"Robot: each update also runs {rb['line_search_rollouts_per_update']} line-search rollouts "
            f"(the paper's \"three gradients\"), so learning used {rb['trials_total']} trials per seed, not the "
            f"{rb['exploring_trials_total']} the paper's 14 x 5 states"
            + ("; the `no_line_search` learner takes the KL step alone on exactly that budget, from the same "
               "imitation and the same exploration noise. " if nls else ". ")
            + f"With {rb['trials_per_update']} trials for 7 parameters F has full "
            f"rank and the paper's lam = alpha / (det F + 1) is 10^{rb['mean_lam_log10']:.1f} on average: the robot's "
            "eNAC is in effect unregularised, as the paper's rule intends for a well-conditioned F."]
    out += ["", "## Statistics", ""] + statistics_section(cp, rb)
    out += ["## References for the learned reward", ""] + references_section(inputs.metrics("references"))
    out += ["## Clips", ""] + clips_section(inputs.root, list(inputs.metrics("models")))
    out += ["## Figures", "",
            "![Figure 3](figures/fig3.png)", "",
            "Figure 3: evaluation reward against parameter update, mean +- std over the runs (light band, the paper's), "
            "the 95% bootstrap interval of the mean (dark band), the worst run dotted.",
            "", "![Figure 4](figures/fig4.png)", "",
            "Figure 4: commanded speed against estimated ball distance: the demonstration (red), the initial imitation "
            "(green) and the optimised policy (blue). The estimated distance is what the controller sees, the true "
            f"gap between bumper face and ball plus the sensor noise (Gaussian of {noise['sensor_noise_std']:g} m, and "
            f"with probability {noise['outlier_probability']:g} per step an outlier of up to "
            f"+-{noise['outlier_magnitude']:g} m), so near the ball it dips below zero; the true gap itself is "
            "slightly negative while the soft contact is compressed.", "", "![Figure 4 against time](figures/fig4_time.png)", "",
            "Figure 4 against time: the same three trials, commanded speed (top) and estimated distance (bottom) "
            "over time; each ends at its capture.", "", "![Figure 5](figures/fig5.png)", "",
            "Figure 5: mean trial reward over the updates, every seed thin, mean +- std bold.", ""]
    out += ["## Control analysis", ""] + analysis_section(inputs.metrics("analysis"))
    out += ["## Gymnasium", ""] + gym_section(inputs.metrics("gym"))
    out += ["### Control analysis of the configured plants", ""] + models_section(inputs.metrics("models"))
    out += ["## Studies", ""] + studies_section(inputs.root / "studies")
    out += ["## Beyond the paper's settings", ""] + best_section(inputs.root / "studies")
    out += ["## Learning that keeps the controller robust", ""] + robust_section(
        inputs.root / "studies", {"runs": cp["runs"], "runs_collapsed": unreg["runs_collapsed"]})
    out += ["## Wall times", "", "Wall times are not part of the report (it reproduces byte for byte): each stage "
            "logs its own, and `make timings` tabulates the last run's from `logs/timings/`.", ""]
    out += ["## Parameters (params.yaml)", "", "```yaml", yaml.safe_dump(params, sort_keys=False).strip(), "```",
            "", "## Versions", "", "The code and data behind every number: `dvc.lock` (hashes of every stage's "
            "code, parameters and outputs).", "", f"- python {sys.version.split()[0]}"]
    for pkg in PACKAGES:
        try:
            out.append(f"- {pkg} {md.version(pkg)}")
        except md.PackageNotFoundError:
            out.append(f"- {pkg} not installed")
    return "\n".join(out) + "\n"


@app.stage("report", OUTPUTS)
def main(run: app.Run) -> None:
    """Write REPORT.md from the pipeline's outputs (in_dir=reports)."""
    # exactly the keys of the stage's params: list in dvc.yaml (the others are per-stage choices)
    keep = ("seed", "workers", "profile", *run.sections)
    params = {k: run.params[k] for k in run.params if k in keep}
    run.out.write_text("REPORT.md", build(run.require_inputs("metrics/*.json"), params))
    log.info("wrote %s", run.out.root / "REPORT.md")


if __name__ == "__main__":
    main()
