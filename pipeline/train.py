"""Stage `train`: improve the imitation by (regularised) eNAC, several seeds in lockstep.

Run by DVC once per learner variant (``variant=reg`` / ``variant=unreg``) into
``data/<experiment>/train/<variant>/``; by hand (``python -m pipeline.train -m
learner.alpha=0,0.01 seed=0,1``) into the Hydra job directory.

Outputs: ``history.npz`` (per run and update: theta, trial and evaluation
returns, lam, |g|, cond(F), rank, step norm, guard events, failures) and
``summary.json`` (settings, wall time, final rewards per run).
"""

from __future__ import annotations

import json

import numpy as np

from pipeline import app
from pipeline.config import experiment, make_controller, make_learner, make_plant
from zpolicy.learn import train_parallel


def load_initial(exp: dict, name: str, seed: int) -> dict:
    if app.dvc_mode():
        path = app.input_path("data", name, "initial.json", hint="run `dvc repro imitate`")
        initial = app.read_json(path)
        if list(initial["degrees"]) != list(exp["policy"]["degrees"]):
            raise ValueError(f"{path} was fitted for degrees {initial['degrees']}, the config asks for "
                             f"{list(exp['policy']['degrees'])}; run `dvc repro imitate`")
        return initial
    from pipeline.imitate import initial_for

    return initial_for(exp, name, seed)


def run(cfg, exp: dict, name: str, variant):
    plant = make_plant(exp["plant"])
    ctrl = make_controller(exp["policy"])
    learner = make_learner(exp, variant)
    initial = load_initial(exp, name, int(cfg.seed))
    theta0 = np.asarray(initial["theta"], float)
    runs = int(exp["train"]["runs"])
    if runs < 1:
        raise ValueError(f"{name}.train.runs must be >= 1, got {runs}")
    with app.Timer() as timer:
        hist = train_parallel(plant, ctrl, theta0, exp["train"]["start"], learner, int(cfg.seed), range(runs),
                              workers=int(cfg.workers), progress=bool(cfg.progress))
    return learner, hist, timer.seconds


@app.stage
def main(cfg) -> None:
    """Train the selected experiment's learner (or one of its variants)."""
    exp = experiment(cfg)
    name = cfg.exp
    variant = cfg.variant
    out = app.output_dir("data", name, "train", str(variant or "default"))
    app.check_fresh(out / "history.npz", out / "summary.json")
    learner, hist, seconds = run(cfg, exp, name, variant)
    app.write_npz(out / "history.npz", **hist)
    ev = hist["eval_reward"]
    steps = int(ev.size) * (learner.trials_per_update + 1) * learner.horizon
    summary = {
        "experiment": name,
        "variant": variant,
        "seed": int(cfg.seed),
        "runs": int(ev.shape[0]),
        "learner": learner.__dict__,
        "policy": dict(exp["policy"]),
        "wall_time_s": seconds,
        "simulated_steps_upper_bound": steps,
        "eval_reward_initial": ev[:, 0],
        "eval_reward_final": ev[:, -1],
        "trial_reward_final": hist["trial_reward"][:, -1],
        "eval_reward_min": ev[:, 1:].min(axis=1) if ev.shape[1] > 1 else ev[:, 0],
        "guard_events": int((hist["guard"] > 0).sum()),
        "estimator_methods": {str(k): int(v) for k, v in zip(*np.unique(hist["method"], return_counts=True))},
        "diverged_trials": int(hist["diverged"].sum()),
    }
    app.write_json(out / "summary.json", summary)
    print(json.dumps({k: summary[k] for k in ("experiment", "variant", "runs", "wall_time_s")}))
    print(f"eval reward: initial {ev[:, 0].mean():.1f}, final {ev[:, -1].mean():.1f} +- {ev[:, -1].std():.1f} -> {out}")


if __name__ == "__main__":
    main()
