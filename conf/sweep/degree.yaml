# @package _global_
# Study `degree` (`make studies`; reports/studies/degree/): Degree of both z-policies; every degree imitates the same demonstration (the job refits
# the imitation in-process). Degree 2 is a PD-like filter.
# 5 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise; results plotted against trials. Run alone:
#   python -m pipeline.stages.train -m +sweep=degree hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/studies/degree
  sweeper:
    params:
      cartpole.policy.degrees: "[2,2],[4,4],[6,6],[10,10],[14,14]"
