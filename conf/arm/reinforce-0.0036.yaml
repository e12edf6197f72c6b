# @package _global_
# Study arm: REINFORCE with the optimal baseline (eq. 24), fixed learning rate 0.0036 (conf/sweep/estimator.yaml, conf/sweep/step.yaml).
cartpole:
  learners:
    reg:
      estimator: reinforce
      baseline: constant
      learning_rate: 0.0036
      step_size: fixed
