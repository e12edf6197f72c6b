"""Stage `train`: improve the imitation by (regularised) eNAC, several seeds in lockstep.

Trains the learner ``<exp>.learners.<variant>`` (``variant=null``: the first one) from
``initial.json`` in ``in_dir`` (a hand run without ``in_dir`` demonstrates and imitates
in-process, so sweeps over the degree or the plant refit the imitation). Writes
``history.npz`` (per run and update: theta, trial and evaluation returns, lam, |g|,
cond(F), rank, step norm, guard events, failures; :class:`zpolicy.learn.History`) and
``summary.json`` (settings and the final rewards per run) and ``policies/run_<i>.json``, every
run's final policy as a policy file (:mod:`zpolicy.policy_file`).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from pipeline.reporting import metrics
from pipeline.core import app

OUTPUTS = ("history.npz", "summary.json", "policies/")
log = logging.getLogger(__name__)


@app.stage("train", OUTPUTS)
def main(run: app.Run) -> None:
    """Train one learner of the selected experiment."""
    exp = run.experiment
    variant, learner = exp.learner(run.config.variant)
    if run.inputs is not None:
        theta0 = exp.check_initial(run.inputs.json("initial.json"))
    else:
        theta0 = exp.initial(exp.demonstrate()[0])["theta"]
    hist = exp.train(variant, theta0, run.config.workers, run.progress)
    run.out.write_npz("history.npz", hist.arrays())
    ev = hist.eval_reward
    faults = metrics.learning_faults(hist.arrays())
    summary = {
        "experiment": exp.name,
        "variant": variant,
        "seed": run.config.seed,
        "runs": int(ev.shape[0]),
        "learner": dataclasses.asdict(learner),
        "policy": dataclasses.asdict(exp.cfg.policy),
        "simulated_steps_upper_bound": int(ev.size) * (learner.trials_per_update + 1) * learner.horizon,
        "eval_reward_initial": ev[:, 0],
        "eval_reward_final": ev[:, -1],
        "trial_reward_final": hist.trial_reward[:, -1],
        "eval_reward_min": ev[:, 1:].min(axis=1) if ev.shape[1] > 1 else ev[:, 0],
        "guard_events": int((hist.guard > 0).sum()),
        "estimator_methods": {str(k): int(v) for k, v in zip(*np.unique(hist.method, return_counts=True))},
        **faults,
        "skipped_updates_per_run": hist.skipped.sum(axis=1),
        "final_spectral_radius": hist.spectral_radius[:, -1],
    }
    run.out.write_json("summary.json", summary)
    write_policies(run, exp, variant, hist)
    log.info("%s %s: eval reward initial %.1f, final %.1f +- %.1f -> %s", exp.name, variant, ev[:, 0].mean(),
             ev[:, -1].mean(), ev[:, -1].std(), run.out.root)
    if faults["skipped_updates"] or faults["runs_unstable_at_end"]:
        log.warning("warning: %d update(s) skipped in %d run(s) (%d trial(s) excluded, %d diverged); %d run(s) end "
                    "with an unstable policy (largest pole radius %.3g)", faults["skipped_updates"],
                    faults["runs_with_skipped_updates"], faults["excluded_trials"], faults["diverged_trials"],
                    faults["runs_unstable_at_end"], faults["final_spectral_radius_max"])
    if faults["runs_without_step"]:
        idle = hist.seed_index[metrics.runs_without_step(hist.step_norm)]
        log.warning("warning: run(s) %s took no step in %d updates (every step norm is 0: zero gradient estimates, "
                    "or steps skipped or rejected; %s.policy.sigma=%g, %s.learners.%s.learning_rate=%g)",
                    ", ".join(str(int(i)) for i in idle), hist.step_norm.shape[1], exp.name, exp.cfg.policy.sigma,
                    exp.name, variant, learner.learning_rate)


def git_revision() -> str:
    """``git describe --always --dirty`` of the checkout the code runs from, or ``unknown``."""
    import subprocess

    try:
        res = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=app.ROOT, capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return res.stdout.strip() if res.returncode == 0 and res.stdout.strip() else "unknown"


def write_policies(run: app.Run, exp, variant: str, hist) -> None:
    """``policies/run_<i>.json``: every run's final policy as a policy file (:mod:`zpolicy.policy_file`).

    Provenance: stage, experiment, learner, run (seed index), update and root seed. A hand run or
    sweep job also records the git revision; under DVC (``out_dir`` set) dvc.lock is the provenance,
    so that the file, like every DVC output, depends on the code and parameters only.
    """
    from zpolicy.policy_file import to_json

    updates = hist.theta.shape[1] - 1
    for i, seed_index in enumerate(hist.seed_index):
        provenance = {"stage": "train", "experiment": exp.name, "learner": variant, "run": int(seed_index),
                      "update": int(updates), "seed": run.config.seed}
        if run.config.out_dir is None:
            provenance["git_revision"] = git_revision()
        record = exp.policy_record(hist.theta[i, -1], provenance)
        run.out.write_bytes(f"policies/run_{int(seed_index):02d}.json", to_json(record).encode())


if __name__ == "__main__":
    main()
