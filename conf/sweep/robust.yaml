# @package _global_
# Study `robust` (`make robust`; reports/studies/robust/, reports/metrics/robust.json; issue 22): learners
# that keep the controller robust, each arm against the paper's regularised learner (data/cartpole/train/reg):
# the certified step alone, the certified step without the regulariser (alpha = 0), trials from the
# 66-start box, trials on perturbed plants, the sampled certificate, and the best combination (conf/arm/robust-best.yaml, also at
# 20 runs: multirun/robust/best).
# 6 jobs, each 10 runs x 200 updates (the paper's length), the paper's regularised learner (`variant: reg`)
# otherwise. Run alone:
#   python -m pipeline.stages.train -m +sweep=robust hydra/launcher=local workers=1 progress=false
variant: reg
cartpole:
  train:
    runs: 10
hydra:
  sweep:
    dir: multirun/robust/arms
  sweeper:
    params:
      +arm: robust-certify,robust-certify_alpha0,robust-starts,robust-perturb,robust-sampled,robust-best
