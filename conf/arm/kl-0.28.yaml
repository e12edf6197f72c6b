# @package _global_
# Study arm: eNAC, constant baseline, KL-normalised step, 0.28 per trial (conf/sweep/estimator.yaml, conf/sweep/step.yaml).
cartpole:
  learners:
    reg:
      estimator: enac
      baseline: constant
      learning_rate: 0.28
      step_size: kl
