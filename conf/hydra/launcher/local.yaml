# Parallel jobs on this machine: `python -m pipeline.stages.train -m +sweep=... hydra/launcher=local workers=1`.
# The joblib launcher (loky processes) with 2 jobs at a time, one per core; give each job
# `workers=1` so that it trains its seeds in one process (2 jobs x 1 MuJoCo thread).
# Equivalent to `hydra/launcher=joblib hydra.launcher.n_jobs=2`.
defaults:
  - joblib

n_jobs: 2
