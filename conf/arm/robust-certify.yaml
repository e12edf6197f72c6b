# @package _global_
# Study arm (conf/sweep/robust.yaml, issue 22): the certified step alone (rho_max 0.999), the paper's regulariser kept.
cartpole:
  learners:
    reg:
      certify: true
      rho_max: 0.999
