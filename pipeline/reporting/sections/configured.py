"""The configured experiments' sections: Gymnasium's score beside the published deep-RL results, the
control analysis, the clips; one row (or clip) per experiment, read from the metrics files."""

from __future__ import annotations

from pipeline.reporting.sections import fmt as _fmt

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
           "the episode does not fail. Generalisation (stage `generalise_model`, for the experiments with a "
           "`<experiment>.generalise` slice): the imitation and every learning run's final policy from every start of "
           "that slice, successful when the episode does not fail (and ends inside the plant's target rules, if it "
           "has any).",
           "", "| experiment | policy | spectral radius | disk margin alpha | gain margin (lower, upper) | "
           "phase margin, deg | region of attraction | generalisation, every run |",
           "|---|---|---|---|---|---|---|---|"]
    for name, rows in models.items():
        for what, r in rows.items():
            gm = f"{_fmt(r.get('gain_margin_lower'), 3)}, {_fmt(r.get('gain_margin_upper'), 3)}"
            gen = f"{r['generalise_successes']} of {r['generalise_attempts']}" if "generalise_attempts" in r else "-"
            out.append(f"| {name} | {what} | {r['spectral_radius']:.4f} | {_fmt(r.get('disk_margin_alpha'), 3)} | "
                       f"{gm} | {_fmt(r.get('phase_margin_deg'), 1)} | {100 * r['roa_fraction']:.0f} % | {gen} |")
    return out + [""]


def references_section(references: dict) -> list:
    """The configured experiments' references (stage references_model, collected in metrics/model_references.json)."""
    if not references:
        return ["No configured experiment has a `references` section.", ""]
    sizes = sorted({k[len("perturbed_"):-len("_failure_fraction")] for rows in references.values()
                    for r in rows.values() for k in r if k.endswith("_failure_fraction")})
    head = " | ".join(f"{p.replace('pct', '%')} errors: median return, failed" for p in sizes)
    out = ["What each configured experiment's learned policy is measured against (stage `references_model`, for "
           "the experiments with a `<experiment>.references` section): a full-state discrete LQR designed on "
           "MuJoCo's linearisation (`zpolicy.state_feedback.full_state_lqr`; it reads every position and "
           "velocity, the z-policies only their inputs), the demonstrator, the imitation and the deployed "
           "learned run. Each one's noise-free return from `train.start` over `references.horizon` steps (the "
           "plant's reward), and the median return and the share of failing episodes of `references.draws` "
           "copies whose every gain (z-policy parameter) is multiplied by (1 + rel z), z ~ N(0, 1).", "",
           f"| experiment | controller | return | {head} |", "|---|---|---|" + "---|" * len(sizes)]
    for name, rows in references.items():
        for what, r in rows.items():
            cells = " | ".join(f"{_fmt(r[f'perturbed_{p}_median_return'], 1)}, "
                               f"{100 * r[f'perturbed_{p}_failure_fraction']:.1f} %" for p in sizes)
            out.append(f"| {name} | {what} | {_fmt(r['return'], 1)} | {cells} |")
    return out + [""]


def figures_section(root, configured: list) -> list:
    """Each configured experiment's learning curve ``figures/<name>_learning.png`` (stage ``render_model``)."""
    missing = [f"figures/{n}_learning.png" for n in configured if not (root / "figures" / f"{n}_learning.png").exists()]
    if missing:
        raise FileNotFoundError(f"{root / missing[0]} is missing; run `dvc repro render_model`")
    out = []
    for n in configured:
        out += [f"![{n}: learning](figures/{n}_learning.png)", "",
                f"`{n}`: the mean return of the exploring trials per update (thin: each run, bold: their mean) and "
                "the noise-free evaluation from `train.start` (dashed), the deployed learner's (stage `render_model`).",
                ""]
    return out


def clips_section(root, configured: list) -> list:
    """Each configured experiment's clip ``media/<name>.gif`` and ``.mp4`` (stage ``media_model``), which must exist."""
    missing = [f"media/{n}.{ext}" for n in configured for ext in ("gif", "mp4")
               if not (root / "media" / f"{n}.{ext}").exists()]
    if missing:
        raise FileNotFoundError(f"{root / missing[0]} is missing; run `dvc repro media_model`")
    if not configured:
        return []
    return [" ".join(f"![{n}: imitation, deployed run](media/{n}.gif)" for n in configured), "",
            "The configured experiments (" + ", ".join(f"`{n}`" for n in configured) + "), the same way: the "
            "imitation (left) beside the deployed learned run (right, the one scored in Gymnasium), from "
            "`train.start`, seen by the camera of `<experiment>.media`. As MP4: "
            + ", ".join(f"[{n}.mp4](media/{n}.mp4)" for n in configured) + ".", ""]
