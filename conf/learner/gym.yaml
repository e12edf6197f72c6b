# Fields of zpolicy.learn.LearnerConfig (its docstring explains each); every one must be set.
# The learner of the configured Gymnasium experiments: regularised eNAC (eq. 65), fixed step, trials drawn
# from the start distribution (train.trial_starts: distribution).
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
