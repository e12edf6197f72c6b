# @package _global_
# Study `step` (`make studies`; reports/studies/step/): Step rule: the fixed learning rate (0.0025, 0.005, 0.01) against the KL-normalised step the
# robot uses (KL per trial 0.018, 0.07, 0.28: the fixed steps' KL at the first update).
# 6 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise; results plotted against trials. Run alone:
#   python -m pipeline.stages.train -m +sweep=step hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/studies/step
  sweeper:
    params:
      +arm: enac-0.0025,enac-0.005,enac-0.01,kl-0.018,kl-0.07,kl-0.28
