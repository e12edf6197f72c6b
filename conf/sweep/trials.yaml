# @package _global_
# Trials per update, unregularised (alpha = 0) and the paper's learner (alpha = 0.01):
# `python -m pipeline.train -m +sweep=trials`. 6 x 2 = 12 jobs. 38 parameters plus the
# baseline need 39 trials for a full-rank Fisher estimate; the paper uses 29 = ceil(1.5 * 19).
# The cost of a job grows linearly with the trials.
hydra:
  sweep:
    dir: multirun/sweeps/trials
  sweeper:
    params:
      cartpole.learner.trials_per_update: 10,20,29,39,58,77
      cartpole.learner.alpha: 0,0.01
  callbacks:
    fresh_sweep_dir:
      _target_: pipeline.aggregate.FreshSweepDir
