# @package _global_
# Study arm: eNAC, Listing 2 (time-variant baseline), fixed learning rate 0.4 (conf/sweep/estimator.yaml, conf/sweep/step.yaml).
cartpole:
  learners:
    reg:
      estimator: enac
      baseline: time-variant
      learning_rate: 0.4
      step_size: fixed
