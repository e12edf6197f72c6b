# @package _global_
# Study `regulariser` (`make studies`; reports/studies/regulariser/): Regulariser kind x strength. alpha = 0 is the unregularised minimum-norm solution for every kind
# and `pinv` ignores alpha; with 29 trials for 38 parameters det F = 0, so `paper` is `fixed`
# (alpha) at every alpha. `pipeline.tools.aggregate` marks bit-identical jobs in its `same_as` column.
# 20 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise; results plotted against trials. Run alone:
#   python -m pipeline.stages.train -m +sweep=regulariser hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/studies/regulariser
  sweeper:
    params:
      cartpole.learners.reg.regulariser: paper,fixed,trace,pinv
      cartpole.learners.reg.alpha: 0,1e-4,1e-3,1e-2,1e-1
