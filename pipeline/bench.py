"""Benchmark: closed-loop training throughput against raw ``mujoco.batch.Batch.step``.

``python -m pipeline.bench [--seeds 10] [--updates 3]`` prints, measured in the same
run and process (one MuJoCo thread, the batch size of one training worker):

* closed-loop simulated steps per second of the training loop (rollouts with the
  z-policy state machines, masking, recording, scores, eNAC and the update), counting
  every simulation of the batch at every step to the horizon (a finished episode stays
  in the batch, masked; a round stops early only when every episode has ended, so with
  failures this rate is an upper bound);
* raw ``Batch.step`` steps per second of the same model, zero control, same batch size;
* their ratio (target >= 0.5).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hydra import compose, initialize_config_dir

from pipeline import experiments
from pipeline.app import CONF, load
from zpolicy.learn import train


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--exp", default="cartpole")
    parser.add_argument("--seeds", type=int, default=10, help="seeds per worker (full size: 10 per core)")
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--overrides", nargs="*", default=[])
    args = parser.parse_args(argv)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        run, sections = load(compose(config_name="config", overrides=args.overrides))
    exp = experiments.get(args.exp)(sections[args.exp], run.seed)
    from dataclasses import replace

    _, learner = exp.learner()
    learner = replace(learner, updates=args.updates)
    theta0 = exp.initial(exp.demonstrate()[0])["theta"]
    n_sims = args.seeds * (learner.trials_per_update + 1)

    t0 = time.perf_counter()
    hist = train(exp.plant, exp.controller, theta0, exp.start, learner, run.seed, range(args.seeds), nthread=1)
    closed = time.perf_counter() - t0
    rounds = learner.updates + 1
    # Every simulation is stepped every round to the horizon (a finished episode is
    # masked, not removed from the batch), so this is the number of physics steps taken.
    simulated_steps = rounds * n_sims * learner.horizon
    fails = hist.trial_failures.sum()
    closed_rate_upper = simulated_steps / closed

    batch = exp.plant.batch(n_sims, nthread=1)
    batch.reset(np.tile(exp.start, (n_sims, 1)))
    steps = rounds * learner.horizon
    t0 = time.perf_counter()
    for _ in range(steps):
        batch.apply(np.zeros(n_sims))
    raw = time.perf_counter() - t0
    raw_rate = n_sims * steps / raw
    print(f"experiment {args.exp}: batch of {n_sims} simulations ({args.seeds} seeds x "
          f"{learner.trials_per_update + 1} episodes), {rounds} rounds of {learner.horizon} steps, 1 thread")
    print(f"closed-loop training: {closed_rate_upper:,.0f} steps/s ({closed:.2f} s; {fails} failed trials)")
    print(f"raw Batch.step:       {raw_rate:,.0f} steps/s ({raw:.2f} s)")
    print(f"ratio closed-loop / raw: {closed_rate_upper / raw_rate:.3f}")


if __name__ == "__main__":
    main()
