# @package _global_
# Study `estimator` (`make studies`; reports/studies/estimator/): Estimators: eNAC Listing 1 (constant baseline), eNAC Listing 2 (time-variant baseline) and
# REINFORCE (optimal baseline, eq. 24), each at three fixed learning rates (conf/arm/: x0.5, x1,
# x2 of the rate whose first step has the paper's eNAC step length); each arm is compared at its
# best rate, so every estimator gets the same tuning budget.
# 9 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise; results plotted against trials. Run alone:
#   python -m pipeline.stages.train -m +sweep=estimator hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/studies/estimator
  sweeper:
    params:
      +arm: enac-0.0025,enac-0.005,enac-0.01,enac_tv-0.4,enac_tv-0.8,enac_tv-1.6,reinforce-0.0009,reinforce-0.0018,reinforce-0.0036
