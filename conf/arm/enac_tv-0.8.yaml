# @package _global_
# Study arm: eNAC, Listing 2 (time-variant baseline), fixed learning rate 0.8 (conf/sweep/estimator.yaml, conf/sweep/step.yaml).
cartpole:
  learners:
    reg:
      estimator: enac
      baseline: time-variant
      learning_rate: 0.8
      step_size: fixed
