# Fields of zpolicy.learn.LearnerConfig (its docstring explains each); every one must be set.
trials_per_update: 29     # ceil(1.5 * 19)
updates: 200
horizon: 500              # 10 s at 50 Hz
estimator: enac           # enac or reinforce
baseline: constant        # Listing 1
alpha: 0.01               # eq. 65
regulariser: paper        # lam = alpha / (det F + 1); also fixed, trace or pinv (docs: the paper's choices)
step_rule: fixed
learning_rate: 0.005
step_size: fixed
max_step: 0.0
guard: "off"
guard_margin: 0.0         # poles must stay inside radius 1 - margin, in [0, 1)
guard_halvings: 4         # halvings tried by the guard shrink
line_search_scales: [0.5, 1.0, 2.0]   # step scales tried by step_rule line_search
line_search_trials: 4     # rollouts per scale
certify: false            # certified step (off: the paper); see zpolicy.learn.LearnerConfig
rho_max: 1.0              # with certify: the new policy's linearised closed loop needs spectral radius <= rho_max
disk_min: 0.0             # ... and disk margin alpha >= disk_min (0: not checked)
certify_halvings: 8       # halvings of a step before the update is skipped as uncertified
certify_perturbation: 0.0 # with certify, > 0: also a sampled certificate over copies theta (1 + size z) (0: off)
certify_draws: 64         # ... of this many copies (fixed per run, the "certify" stream)
certify_unstable: 0.0     # ... at most this share of them linearly unstable (or no more than before the step)
trial_starts: point       # point: every trial at the training start (the paper); distribution: drawn per trial
perturb: 0.0              # robust trials: physical parameters x (1 + perturb U(-1, 1)) per trial (0: off, the paper)
