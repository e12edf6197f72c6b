# @package _global_
# Study arm (conf/sweep/robust.yaml, issue 22): the certified step with the sampled certificate: of 64 copies theta (1 + 0.05 z) of each new policy at most 5 % (or no more than before the step) may be linearly unstable.
cartpole:
  learners:
    reg:
      certify: true
      rho_max: 0.999
      certify_perturbation: 0.05
      certify_draws: 64
      certify_unstable: 0.05
