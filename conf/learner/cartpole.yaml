# Fields of zpolicy.learn.LearnerConfig (its docstring explains each); every one must be set.
trials_per_update: 29     # ceil(1.5 * 19)
updates: 200
horizon: 500              # 10 s at 50 Hz
estimator: enac
baseline: constant        # Listing 1
alpha: 0.01               # eq. 65
regulariser: paper        # lam = alpha / (det F + 1)
step_rule: fixed
learning_rate: 0.005
step_size: fixed
max_step: 0.0
guard: "off"
guard_margin: 0.0
guard_halvings: 4
line_search_scales: [0.5, 1.0, 2.0]
line_search_trials: 4
