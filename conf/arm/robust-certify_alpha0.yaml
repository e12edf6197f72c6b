# @package _global_
# Study arm (conf/sweep/robust.yaml, issue 22): the certified step without the regulariser (alpha = 0): does the certificate replace it.
cartpole:
  learners:
    reg:
      certify: true
      rho_max: 0.999
      alpha: 0.0
