# @package _global_
# Regulariser strength x kind for the cart-pole eNAC (29 trials per update for 38
# parameters, so F is rank-deficient): `python -m pipeline.train -m +sweep=regulariser`.
# 5 x 4 = 20 jobs. Two groups of jobs are the same estimator by construction and
# give identical numbers (`pipeline.aggregate` marks them in its `same_as` column):
#   - alpha = 0 is the unregularised minimum-norm solution for every kind, and
#     `pinv` ignores alpha, so the 4 alpha=0 jobs and the 4 pinv jobs are one learner;
#   - with fewer trials than parameters det F = 0, so `paper` (alpha / (det F + 1))
#     is `fixed` (alpha) at every alpha.
# Every job trains the `reg` learner variant, whose keys are swept; besides hydra.* the
# preset sets only `variant`. The root config installs the callback that refuses to
# start a sweep in a directory that already holds one.
variant: reg
hydra:
  sweep:
    dir: multirun/sweeps/regulariser
  sweeper:
    params:
      cartpole.learners.reg.regulariser: paper,fixed,trace,pinv
      cartpole.learners.reg.alpha: 0,1e-4,1e-3,1e-2,1e-1
