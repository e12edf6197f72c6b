trials_per_update: 14
updates: 5
horizon: 300
estimator: enac
baseline: constant
alpha: 0.01
regulariser: paper
step_rule: line_search
learning_rate: 0.01
max_step: 0.0
guard: "off"
guard_margin: 0.0
guard_halvings: 4
line_search_scales: [0.5, 1.0, 2.0]
line_search_trials: 4
