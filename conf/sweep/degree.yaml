# @package _global_
# z-policy degree of both sub-policies (2m - 1 parameters each; the paper: m = 10, 38 in
# all), unregularised and alpha = 0.01: `python -m pipeline.train -m +sweep=degree`.
# 5 x 2 = 10 jobs. Each job fits its own imitation for its degree; the trials per update
# stay at 29 (add e.g. `cartpole.learners.reg.trials_per_update=39` to change them).
# Every job trains the `reg` learner variant with the swept alpha.
variant: reg
hydra:
  sweep:
    dir: multirun/sweeps/degree
  sweeper:
    params:
      cartpole.policy.degrees: "[2,2],[4,4],[6,6],[10,10],[14,14]"
      cartpole.learners.reg.alpha: 0,0.01
