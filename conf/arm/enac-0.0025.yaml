# @package _global_
# Study arm: eNAC, constant baseline, fixed learning rate 0.0025 (conf/sweep/estimator.yaml, conf/sweep/step.yaml).
cartpole:
  learners:
    reg:
      estimator: enac
      baseline: constant
      learning_rate: 0.0025
      step_size: fixed
