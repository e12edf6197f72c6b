# @package _global_
# Study `trials` (`make studies`; reports/studies/trials/): Trials per update: 19 (= n, the parameters of one z-policy of degree 10), 29 (3/2 n, the
# paper's rule), 38 (2n) and 58.
# 4 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise; results plotted against trials. Run alone:
#   python -m pipeline.stages.train -m +sweep=trials hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/studies/trials
  sweeper:
    params:
      cartpole.learners.reg.trials_per_update: 19,29,38,58
