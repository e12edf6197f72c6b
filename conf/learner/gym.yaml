# Fields of zpolicy.learn.LearnerConfig (its docstring explains each); every one must be set.
# The learner of the configured Gymnasium experiments: regularised eNAC (eq. 65), fixed step, trials drawn
# from the start distribution (trial_starts: distribution).
trials_per_update: 20
updates: 10
horizon: 100              # 5 s of the double pendulum: its demonstrator fails within 42 steps when it fails
estimator: enac
baseline: constant
alpha: 0.01
regulariser: paper
step_rule: fixed
learning_rate: 1.0e-5     # larger fixed steps (1e-3, 1e-4) lose return on the double pendulum
step_size: fixed
max_step: 0.0
guard: "off"
guard_margin: 0.0
guard_halvings: 4
line_search_scales: [0.5, 1.0, 2.0]
line_search_trials: 4
certify: false            # certified step (off: the paper); see zpolicy.learn.LearnerConfig
rho_max: 1.0              # with certify: the new policy's linearised closed loop needs spectral radius <= rho_max
disk_min: 0.0             # ... and disk margin alpha >= disk_min (0: not checked)
certify_halvings: 8       # halvings of a step before the update is skipped as uncertified
certify_perturbation: 0.0 # with certify, > 0: also a sampled certificate over copies theta (1 + size z) (0: off)
certify_draws: 64         # ... of this many copies (fixed per run, the "certify" stream)
certify_unstable: 0.0     # ... at most this share of them linearly unstable (or no more than before the step)
trial_starts: distribution  # each trial from the plant's start distribution (Gymnasium's reset), per run's stream
perturb: 0.0              # robust trials: physical parameters x (1 + perturb U(-1, 1)) per trial (0: off, the paper)
