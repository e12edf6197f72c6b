"""Benchmark: the training loop's cost per simulated step against bare ``mujoco.batch.Batch.step``.

``python -m pipeline.tools.bench [--rounds 15] [--seeds 10] [--updates 2] [--no-growth]`` (``make bench``)
prints, in one process and on one MuJoCo thread:

1. **The ratio.** After one untimed warm-up round, interleaved rounds (alternating which side
   goes first) of (a) ``zpolicy.learn.train`` at the paper's size (29 trials, 500 steps,
   degree 10, ``--seeds`` learning runs in lockstep, ``--updates`` updates: rollouts,
   scores, estimator and step rule, everything the training stage does per update) and
   (b) bare ``Batch.step`` of the same model, batch size and number of steps. Each side is
   timed in CPU seconds of this process (``time.process_time``), so other processes on a
   shared machine do not count. Printed: per-round CPU microseconds
   per simulated step of each side and their ratio (bare / loop, target >= 0.8), then the
   median and range over rounds. Every simulation of the batch counts at every step to the
   horizon (a finished episode stays in the batch, masked; a round stops early only when
   every episode has ended), so with failures the loop's rate is an upper bound.
2. **The growth table** (one learning run): trials 29/58/116/290, horizon 250/500/1000,
   degree 5/10/20, each varied from the paper's size, and the largest size (290 trials x
   1000 steps x degree 20). Per update, CPU seconds of: bare stepping of the round's batch,
   the z-policy filters alone (``ControllerRun.step`` over the horizon), the summed scores
   (``SumController.score_sums``), the estimator (``enac``), and the whole update as
   ``train`` runs it; the last column is bare stepping / whole update (target >= 0.5 at the
   largest size).
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from pipeline import experiments
from pipeline.core.app import compose_config, load
from zpolicy.controllers import SumController
from zpolicy.estimators import enac
from zpolicy.learn import train
from zpolicy.rollout import rollout


def _cpu(fn):
    start = time.process_time()
    out = fn()
    return time.process_time() - start, out


def bare_steps(plant, start, n_sims: int, steps: int) -> float:
    """CPU seconds of ``steps`` bare ``Batch.step`` calls (zero control) of ``n_sims`` simulations."""
    batch = plant.batch(n_sims, nthread=1)
    batch.reset(np.tile(start, (n_sims, 1)))
    zero = np.zeros(n_sims)
    seconds, _ = _cpu(lambda: [batch.apply(zero) for _ in range(steps)])
    return seconds


def ratio_rounds(exp, theta0, learner, seeds: int, rounds: int):
    """Per round: (loop us/step, bare us/step) of the training loop and bare stepping, interleaved.

    One untimed warm-up round first (first-call allocations and imports); then the two sides
    alternate which goes first, so a slow spell of the machine falls on both about equally.
    """
    n_sims = seeds * (learner.trials_per_update + 1)
    sim_steps = (learner.updates + 1) * n_sims * learner.horizon

    # as the training stage runs it (Experiment.train): its start distribution, its certificate's linearisation
    sampler = exp.start_distribution() if learner.trial_starts == "distribution" else None
    plant_ss = exp.linearisation(learner)

    def loop():
        return _cpu(lambda: train(exp.plant, exp.controller, theta0, exp.start, learner, exp.seed,
                                  range(seeds), nthread=1, trial_starts=sampler, plant_ss=plant_ss))[0]

    def bare():
        return bare_steps(exp.plant, exp.start, n_sims, (learner.updates + 1) * learner.horizon)

    loop(), bare()  # warm-up, not counted
    out = []
    for r in range(rounds):
        if r % 2 == 0:
            a = loop()
            b = bare()
        else:
            b = bare()
            a = loop()
        out.append((1e6 * a / sim_steps, 1e6 * b / sim_steps))
    return out


def growth_row(exp, theta0, learner, trials: int, horizon: int, degree: int) -> dict:
    """CPU seconds per update of one learning run at (trials, horizon, degree), split by part."""
    ctrl = SumController((degree,) * exp.controller.n_inputs, exp.controller.sigma, exp.controller.mode)
    updates = 3
    cfg = replace(learner, trials_per_update=trials, horizon=horizon, updates=updates)
    n_sims = trials + 1
    # one update as train runs it: (train(updates=3) - train(updates=0)) / 3, i.e. one more round
    # of rollouts (trials and evaluation) with its scores, estimate and step
    more, _ = _cpu(lambda: train(exp.plant, ctrl, theta0, exp.start, cfg, exp.seed, [0], nthread=1))
    one, _ = _cpu(lambda: train(exp.plant, ctrl, theta0, exp.start, replace(cfg, updates=0), exp.seed, [0],
                                nthread=1))
    whole = (more - one) / updates
    rng = np.random.default_rng(0)
    noise = ctrl.sigma * rng.standard_normal((trials, horizon, ctrl.n_noise))
    ep = rollout(exp.plant.batch(trials), ctrl, np.tile(theta0, (trials, 1)), np.tile(exp.start, (trials, 1)),
                 horizon, noise)
    e = ep.e

    def filters():
        run = ctrl.start(np.tile(theta0, (n_sims, 1)))
        rows = np.zeros((n_sims, e.shape[2]))
        for t in range(horizon):
            rows[:trials] = e[:, t]
            run.step(rows)

    filt, _ = _cpu(filters)
    scores, psi = _cpu(lambda: ctrl.score_sums(theta0[None], e[None], ep.noise[None], ep.applied[None],
                                               ep.alive[None])[0])
    returns = ep.rewards.sum(axis=1)[:, None]
    estimator, _ = _cpu(lambda: enac(psi[:, None, :], returns, alpha=cfg.alpha, regulariser=cfg.regulariser))
    stepping = bare_steps(exp.plant, exp.start, n_sims, horizon)
    return {"trials": trials, "horizon": horizon, "degree": degree, "stepping": stepping, "filter": filt,
            "scores": scores, "estimator": estimator, "update": whole, "ratio": stepping / whole}


def _theta_for(exp, demo, degree: int):
    """The imitation of the demonstration by z-policies of ``degree`` (each degree imitates the same demo)."""
    policy = replace(exp.cfg.policy, degrees=[degree] * len(exp.cfg.policy.degrees))
    other = type(exp)(replace(exp.cfg, policy=policy), exp.seed)
    return other.imitate(demo)["theta"]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--exp", default="cartpole")
    parser.add_argument("--seeds", type=int, default=10, help="learning runs in lockstep (full size: 10 per core)")
    parser.add_argument("--updates", type=int, default=2, help="updates per timed training run")
    parser.add_argument("--rounds", type=int, default=15, help="interleaved rounds of the ratio")
    parser.add_argument("--no-growth", action="store_true", help="skip the growth table")
    parser.add_argument("--overrides", nargs="*", default=[])
    args = parser.parse_args(argv)
    wall = time.perf_counter()
    run, sections = load(compose_config(args.overrides))
    exp = experiments.get(args.exp)(sections[args.exp], run.seed)
    _, learner = exp.learner()
    learner = replace(learner, updates=args.updates)
    demo = exp.demonstrate()[0]
    theta0 = exp.initial(demo)["theta"]
    n_sims = args.seeds * (learner.trials_per_update + 1)
    print(f"{args.exp}: {args.seeds} runs x {learner.trials_per_update + 1} episodes = {n_sims} simulations, "
          f"{learner.horizon} steps, degrees {list(exp.controller.degrees)}, {learner.updates} updates per sample, "
          "1 MuJoCo thread, CPU time of this process")
    print(f"{'round':>5} {'loop us/step':>13} {'bare us/step':>13} {'ratio':>7}")
    rows = ratio_rounds(exp, theta0, learner, args.seeds, args.rounds)
    ratios = [bare / loop for loop, bare in rows]
    for i, ((loop, bare), r) in enumerate(zip(rows, ratios)):
        print(f"{i:>5} {loop:>13.3f} {bare:>13.3f} {r:>7.3f}")
    print(f"ratio bare / loop: median {statistics.median(ratios):.3f}, range {min(ratios):.3f}-{max(ratios):.3f} "
          "(target >= 0.8)")
    if not args.no_growth:
        print("\ngrowth, one learning run, CPU s per update (ratio = stepping / whole update; target >= 0.5 at "
              "290 x 1000 x 20)")
        print(f"{'trials':>6} {'horizon':>7} {'degree':>6} {'stepping':>9} {'filter':>8} {'scores':>8} "
              f"{'estimator':>9} {'update':>8} {'ratio':>6}")
        base = (learner.trials_per_update, learner.horizon, exp.controller.degrees[0])
        configs = [(t, base[1], base[2]) for t in (29, 58, 116, 290)]
        configs += [(base[0], h, base[2]) for h in (250, 1000)]
        configs += [(base[0], base[1], d) for d in (5, 20)]
        configs += [(290, 1000, 20)]
        thetas = {}
        for trials, horizon, degree in configs:
            if degree not in thetas:
                thetas[degree] = _theta_for(exp, demo, degree)
            r = growth_row(exp, thetas[degree], learner, trials, horizon, degree)
            print(f"{trials:>6} {horizon:>7} {degree:>6} {r['stepping']:>9.3f} {r['filter']:>8.3f} "
                  f"{r['scores']:>8.3f} {r['estimator']:>9.4f} {r['update']:>8.3f} {r['ratio']:>6.2f}")
    print(f"\n(wall time {time.perf_counter() - wall:.0f} s)")


if __name__ == "__main__":
    main()
