"""Stage `generalise`: the final cart-pole policy of every run from a grid of start states.

Success rule: the episode (``generalise.horizon`` steps) ends without failure and
the state at its last step lies in the target region of eq. 67 (|x| <= 0.1 m and
|angle| <= 0.1 rad). Output ``data/cartpole/generalise.json``: per variant, the
successes of every run, every start's result, and the totals.
"""

from __future__ import annotations

import numpy as np

from pipeline import app
from pipeline.config import experiment, make_controller, make_plant
from zpolicy.learn import evaluate
from zpolicy.plants.cartpole import in_target


def grid(node: dict) -> np.ndarray:
    def axis(spec, name):
        if int(spec["count"]) < 1:
            raise ValueError(f"cartpole.generalise.{name}.count must be >= 1, got {spec['count']}")
        return np.linspace(float(spec["low"]), float(spec["high"]), int(spec["count"]))

    xs, angles = axis(node["positions"], "positions"), axis(node["angles"], "angles")
    return np.array([(x, a) for a in angles for x in xs])


def generalise(exp: dict, thetas: np.ndarray) -> dict:
    """Run every final theta (runs, d) from every start; returns per-run results."""
    plant = make_plant(exp["plant"])
    ctrl = make_controller(exp["policy"])
    starts = grid(exp["generalise"])
    horizon = int(exp["generalise"]["horizon"])
    runs, n_starts = thetas.shape[0], starts.shape[0]
    rows = np.repeat(thetas, n_starts, axis=0)
    ep = evaluate(plant, ctrl, rows, np.tile(starts, (runs, 1)), horizon, nthread=2)
    success = (~ep.failed & in_target(plant.params, ep.final_state)).reshape(runs, n_starts)
    return {
        "starts": starts,
        "success": success,
        "successes_per_run": success.sum(axis=1),
        "successes": int(success.sum()),
        "attempts": int(success.size),
        "failed": ep.failed.reshape(runs, n_starts),
        "returns": ep.returns.reshape(runs, n_starts),
    }


@app.stage
def main(cfg) -> None:
    """Generalisation test of the trained cart-pole learners."""
    exp = experiment(cfg, "cartpole")
    variants = sorted(exp["train"]["variants"])
    app.check_fresh(app.output_dir("data", "cartpole") / "generalise.json")
    result = {"rule": "no failure within the horizon and |x| <= target_x, |angle| <= target_angle at its end",
              "horizon": int(exp["generalise"]["horizon"]), "variants": {}}
    with app.Timer() as timer:
        for v in variants:
            path = app.input_path("data", "cartpole", "train", v, "history.npz", hint=f"run `dvc repro train@cartpole-{v}`")
            with np.load(path) as h:
                thetas = h["theta"][:, -1]
            res = generalise(exp, thetas)
            result["starts"] = res.pop("starts")
            result["variants"][v] = res
            print(f"{v}: {res['successes']} of {res['attempts']} starts succeed "
                  f"(per run: {res['successes_per_run'].tolist()})")
    result["wall_time_s"] = timer.seconds
    app.write_json(app.output_dir("data", "cartpole") / "generalise.json", result)


if __name__ == "__main__":
    main()
