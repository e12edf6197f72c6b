# @package _global_
# Study `sigma` (`make studies`; reports/studies/sigma/): Exploration noise sigma (N) of the output-mode Gaussian policy.
# 4 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise; results plotted against trials. Run alone:
#   python -m pipeline.stages.train -m +sweep=sigma hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/studies/sigma
  sweeper:
    params:
      cartpole.policy.sigma: 0.5,1,2,4
