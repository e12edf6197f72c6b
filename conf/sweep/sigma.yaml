# @package _global_
# Exploration standard deviation on the cart force (N), unregularised and alpha = 0.01:
# `python -m pipeline.train -m +sweep=sigma`. 5 x 2 = 10 jobs (the default is 2 N).
# Every job trains the `reg` learner variant with the swept alpha.
variant: reg
hydra:
  sweep:
    dir: multirun/sweeps/sigma
  sweeper:
    params:
      cartpole.policy.sigma: 0.5,1,2,4,8
      cartpole.learners.reg.alpha: 0,0.01
