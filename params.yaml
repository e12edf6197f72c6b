cartpole:
  plant:
    kind: cartpole
    mass_cart: 1.0
    mass_pole: 0.1
    half_length: 0.5
    gravity: 9.8
    force_max: 10.0
    control_period: 0.02
    substeps: 1
    cart_damping: 0.0
    pole_damping: 0.0
    x_limit: 2.4
    angle_limit: 0.7
    target_x: 0.1
    target_angle: 0.1
    sensor_noise_x: 0.0
    sensor_noise_angle: 0.0
  policy:
    degrees:
    - 10
    - 10
    sigma: 2.0
    mode: output
  learner:
    trials_per_update: 29
    updates: 200
    horizon: 500
    estimator: enac
    baseline: constant
    alpha: 0.01
    regulariser: paper
    step_rule: fixed
    learning_rate: 0.005
    max_step: 0.0
    guard: 'off'
    guard_margin: 0.0
    guard_halvings: 4
    line_search_scales:
    - 0.5
    - 1.0
    - 2.0
    line_search_trials: 4
  demo:
    start:
    - 0.5
    - 0.05
    horizon: 500
    gains:
      x: 1.0
      x_dot: 2.0
      angle: 30.0
      angle_dot: 5.0
  imitate:
    ridge: 0.0
  train:
    runs: 20
    start:
    - 0.5
    - 0.05
    variants:
      reg:
        alpha: 0.01
      unreg:
        alpha: 0.0
  anchor:
    q:
    - 1000.0
    - 1000.0
    - 1.0
    - 1.0
    r: 0.1
  generalise:
    positions:
      low: -1.0
      high: 1.0
      count: 11
    angles:
      low: -0.1
      high: 0.1
      count: 6
    horizon: 500
robot:
  plant:
    kind: ball_interception
  policy:
    degrees:
    - 4
    sigma: 0.1
    mode: output
  learner:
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
    guard: 'off'
    guard_margin: 0.0
    guard_halvings: 4
    line_search_scales:
    - 0.5
    - 1.0
    - 2.0
    line_search_trials: 4
  demo: {}
  imitate:
    ridge: 0.0
  train:
    runs: 10
    variants: {}
profile: full
seed: 0
workers: 2
progress: true
exp: cartpole
variant: null
