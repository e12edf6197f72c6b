# @package _global_
# Study arm (conf/sweep/robust.yaml, issue 22): the best combination found: the sampled certificate (robust-sampled) with the learning rate doubled to 0.01.
cartpole:
  learners:
    reg:
      certify: true
      rho_max: 0.999
      certify_perturbation: 0.05
      certify_draws: 64
      certify_unstable: 0.05
      learning_rate: 0.01
