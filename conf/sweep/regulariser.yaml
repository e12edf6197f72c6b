# @package _global_
# Regulariser strength x kind for the cart-pole eNAC (29 trials per update for 38
# parameters, so F is rank-deficient): `python -m pipeline.train -m +sweep=regulariser`.
# 5 x 4 = 20 jobs. Two groups of jobs are the same estimator by construction and
# give identical numbers (`pipeline.aggregate` marks them in its `same_as` column):
#   - alpha = 0 is the unregularised minimum-norm solution for every kind, and
#     `pinv` ignores alpha, so the 4 alpha=0 jobs and the 4 pinv jobs are one learner;
#   - with fewer trials than parameters det F = 0, so `paper` (alpha / (det F + 1))
#     is `fixed` (alpha) at every alpha.
# Only hydra.* is set here: the job config keeps the same keys (pipeline/config.py).
hydra:
  sweep:
    dir: multirun/sweeps/regulariser
  sweeper:
    params:
      cartpole.learner.regulariser: paper,fixed,trace,pinv
      cartpole.learner.alpha: 0,1e-4,1e-3,1e-2,1e-1
  callbacks:
    fresh_sweep_dir:   # refuse to start in a sweep dir that already holds jobs
      _target_: pipeline.aggregate.FreshSweepDir
