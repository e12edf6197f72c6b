"""The sections on the paper's two plants: the comparison table, statistics, references, clips, figures,
the control analysis (from ``metrics/{cartpole,robot,references,analysis}.json``)."""

from __future__ import annotations

import numpy as np

from pipeline.reporting.sections import fmt as _fmt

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
        lambda st, m: (f"{st['trials_to_settle_median']:.0f} "
                       f"({st['trials_to_settle_min']}-{st['trials_to_settle_max']})"))
    out = ["Every learner's runs, from the final noise-free evaluation after the last update; trials count "
           "updates x trials per update (the evaluation episodes not included, as in the paper's 5800).", ""]
    out += rows + [""]
    from pipeline.reporting.metrics import PAPER_TRIALS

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
    """'median m (min a to max b)' of a _summary dict from pipeline.reporting.analysis."""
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
            # only called below, in this same iteration: no late binding
            return _range(m[key], digits) if key in m else "n/a"  # noqa: B023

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
                       f"{st['step_norm']['max'] / reference:.2g} times; along the imitation's most sensitive "
                       f"direction the largest step component is "
                       f"{st['along_imitation_direction']['max'] / reference:.2g} times it.")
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


def comparison_section(cp: dict, rb: dict, params: dict) -> list:
    """The paper's numbers beside ours (the table), the generalisation failures, the robot's rules and budget."""
    nls = rb.get("no_line_search")
    noise = params.get("robot", {}).get("plant", {})
    own = noise.get("capture_rule", "proximity")
    reg, unreg = cp["regularised"], cp["unregularised"]
    n_trials = cp["trials_per_update"] * cp["updates"]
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
                                     f"{_fmt(rb['capture_rate_final' + sfx], 2)}"
                                     for name, sfx in _robot_rules(rb, own))
         + (f"; kept after capture {_fmt(rb['kept_rate_initial'], 2)} -> {_fmt(rb['kept_rate_final'], 2)}"
            if "kept_rate_final" in rb else "")
         + (f"; without the line search captured {_fmt(nls['capture_rate_final'], 2)}" if nls else ""),
         "same evaluation trials; kept: of the captured trials, those still holding the ball while the robot "
         "drives on (the keep test below)"),
    ]
    out = ["| quantity | paper | ours | how ours was measured |", "|---|---|---|---|"]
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
    return out


def clips_section() -> list:
    """The paper's plants' clips (stage ``media``)."""
    return ["![cart-pole: imitation, best regularised run](media/cartpole_reg.gif) "
            "![cart-pole: worst unregularised run](media/cartpole_unreg.gif) "
            "![robot: imitation, optimised](media/robot.gif)", "",
            "From the training start, noise-free (stage `media`), each panel captioned with its policy, its return "
            "over the clip and the time: the cart-pole's imitation (left) beside the best regularised run's final "
            "policy (right); the unregularised run that ends worst; the robot's imitation (left) beside the "
            "optimised interception of its best seed (right). `python -m pipeline.tools.play` renders any other "
            "policy. "
            "The same clips as MP4 (H.264): [cartpole_reg.mp4](media/cartpole_reg.mp4), "
            "[cartpole_unreg.mp4](media/cartpole_unreg.mp4), [robot.mp4](media/robot.mp4).", ""]


def figures_section(params: dict) -> list:
    """Figures 3-5 with their captions (the robot's sensor noise from its params)."""
    noise = params.get("robot", {}).get("plant", {})
    return ["![Figure 3](figures/fig3.png)", "",
            "Figure 3: evaluation reward against parameter update, mean +- std over the runs "
            "(light band, the paper's), the 95% bootstrap interval of the mean (dark band), the worst run dotted.",
            "", "![Figure 4](figures/fig4.png)", "",
            "Figure 4: commanded speed against estimated ball distance: the demonstration (red), the initial imitation "
            "(green) and the optimised policy (blue). The estimated distance is what the controller sees, the true "
            f"gap between bumper face and ball plus the sensor noise (Gaussian of {noise['sensor_noise_std']:g} m, and "
            f"with probability {noise['outlier_probability']:g} per step an outlier of up to "
            f"+-{noise['outlier_magnitude']:g} m), so near the ball it dips below zero; the true gap itself is "
            "slightly negative while the soft contact is compressed.", "",
            "![Figure 4 against time](figures/fig4_time.png)", "",
            "Figure 4 against time: the same three trials, commanded speed (top) and estimated distance (bottom) "
            "over time; each ends at its capture.", "", "![Figure 5](figures/fig5.png)", "",
            "Figure 5: mean trial reward over the updates, every seed thin, mean +- std bold.", ""]
