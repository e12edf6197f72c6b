# @package _global_
# Trials per update, unregularised (alpha = 0) and the paper's learner (alpha = 0.01):
# `python -m pipeline.train -m +sweep=trials`. 6 x 2 = 12 jobs. 38 parameters plus the
# baseline need 39 trials for a full-rank Fisher estimate; the paper uses 29 = ceil(1.5 * 19).
# The cost of a job grows linearly with the trials. Every job trains the `reg` learner
# variant with the swept keys.
variant: reg
hydra:
  sweep:
    dir: multirun/sweeps/trials
  sweeper:
    params:
      cartpole.learners.reg.trials_per_update: 10,20,29,39,58,77
      cartpole.learners.reg.alpha: 0,0.01
