# Fields of zpolicy.learn.LearnerConfig (its docstring explains each); every one must be set.
trials_per_update: 14     # 2 x 7 parameters
updates: 5
horizon: 300              # 10 s at 30 Hz
estimator: enac
baseline: constant        # Listing 1
alpha: 0.01
regulariser: paper
step_rule: line_search    # the paper's "three gradients": best of three step lengths
learning_rate: 0.2        # with step_size kl: the KL divergence per trial of a unit-scale step
step_size: kl
max_step: 0.0
guard: shrink             # keep the poles inside the unit circle
guard_margin: 0.0
guard_halvings: 4
line_search_scales: [0.5, 1.0, 2.0]
line_search_trials: 4
