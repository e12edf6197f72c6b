modules:
  cartpole:
    kind: module
    plant: cartpole
  robot:
    kind: module
    plant: ball_interception
cartpole:
  plant:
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
  learners:
    reg:
      trials_per_update: 29
      updates: 3
      horizon: 250
      estimator: enac
      baseline: constant
      alpha: 0.01
      regulariser: paper
      step_rule: fixed
      learning_rate: 0.005
      step_size: fixed
      max_step: 0.0
      guard: 'off'
      guard_margin: 0.0
      guard_halvings: 4
      line_search_scales:
      - 0.5
      - 1.0
      - 2.0
      line_search_trials: 4
      certify: false
      rho_max: 1.0
      disk_min: 0.0
      certify_halvings: 8
      certify_perturbation: 0.0
      certify_draws: 64
      certify_unstable: 0.0
      trial_starts: point
      perturb: 0.0
    unreg:
      trials_per_update: 29
      updates: 3
      horizon: 250
      estimator: enac
      baseline: constant
      alpha: 0.0
      regulariser: paper
      step_rule: fixed
      learning_rate: 0.005
      step_size: fixed
      max_step: 0.0
      guard: 'off'
      guard_margin: 0.0
      guard_halvings: 4
      line_search_scales:
      - 0.5
      - 1.0
      - 2.0
      line_search_trials: 4
      certify: false
      rho_max: 1.0
      disk_min: 0.0
      certify_halvings: 8
      certify_perturbation: 0.0
      certify_draws: 64
      certify_unstable: 0.0
      trial_starts: point
      perturb: 0.0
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
    horizon: 250
  train:
    runs: 2
    start:
    - 0.5
    - 0.05
  anchor:
    q:
    - 1000.0
    - 1000.0
    - 1.0
    - 1.0
    r: 0.1
    horizon: 250
  references:
    gain_scale: 3.0
    maxiter: 3
    popsize: 4
    perturbations:
    - 0.01
    - 0.05
    draws: 10
    horizon: 250
  generalise:
    positions:
      low: -1.0
      high: 1.0
      count: 3
    angles:
      low: -0.1
      high: 0.1
      count: 2
    horizon: 250
  analyse:
    long_horizon: 500
    disturbance:
    - 0.01
    - 0.001
    roa:
      positions:
        low: -2.0
        high: 2.0
        count: 5
      angles:
        low: -0.4
        high: 0.4
        count: 5
      horizon: 250
robot:
  plant:
    robot_mass: 30.0
    max_speed: 3.0
    max_force: 90.0
    speed_gain: 300.0
    max_yaw_rate: 6.0
    max_yaw_torque: 20.0
    yaw_speed_gain: 10.0
    yaw_gain: 4.0
    ball_mass: 0.43
    ball_radius: 0.11
    ball_friction: 0.8
    ball_torsional_friction: 0.005
    ball_rolling_friction: 0.006
    bumper_friction: 0.5
    bumper_dampratio: 0.2
    bumper_timeconst: 0.03
    control_period: 0.03333333333333333
    substeps: 10
    sensor_noise_std: 0.03
    outlier_probability: 0.03
    outlier_magnitude: 0.5
    dribbler: true
    roller_speed: 1.0
    roller_friction: 1.0
    roller_timeconst: 0.02
    roller_dampratio: 1.0
    roller_preload: 0.004
    roller_press: 30.0
    capture_rule: dribbler
    capture_gap: 0.03
    capture_speed: 0.2
    capture_steps: 3
    keep_time: 1.5
    keep_speed: 1.0
    keep_yaw_rate: 1.0
    final_reward_scale: 10.0
    lose_distance: 4.0
    max_ball_travel: 1.0
    divergence_speed: 50.0
  policy:
    degrees:
    - 4
    sigma: 0.02
    mode: state
  learners:
    enac:
      trials_per_update: 14
      updates: 2
      horizon: 300
      estimator: enac
      baseline: constant
      alpha: 0.01
      regulariser: paper
      step_rule: line_search
      learning_rate: 0.2
      step_size: kl
      max_step: 0.0
      guard: shrink
      guard_margin: 0.0
      guard_halvings: 4
      line_search_scales:
      - 0.5
      - 1.0
      - 2.0
      line_search_trials: 4
      certify: false
      rho_max: 1.0
      disk_min: 0.0
      certify_halvings: 8
      certify_perturbation: 0.0
      certify_draws: 64
      certify_unstable: 0.0
      trial_starts: point
      perturb: 0.0
    no_line_search:
      trials_per_update: 14
      updates: 2
      horizon: 300
      estimator: enac
      baseline: constant
      alpha: 0.01
      regulariser: paper
      step_rule: fixed
      learning_rate: 0.2
      step_size: kl
      max_step: 0.0
      guard: shrink
      guard_margin: 0.0
      guard_halvings: 4
      line_search_scales:
      - 0.5
      - 1.0
      - 2.0
      line_search_trials: 4
      certify: false
      rho_max: 1.0
      disk_min: 0.0
      certify_halvings: 8
      certify_perturbation: 0.0
      certify_draws: 64
      certify_unstable: 0.0
      trial_starts: point
      perturb: 0.0
  demo:
    cruise_speed: 0.45
    creep_speed: 0.1
    brake_gain: 0.45
    hand_rate: 0.4
    reaction_delay: 0.3
    jitter_std: 0.03
    jitter_time: 0.2
    max_time: 15.0
  imitate:
    ridge: 0.0
    horizon: 300
  train:
    runs: 2
    start:
    - 2.0
  evaluate:
    trials: 3
    horizon: 300
    rules:
      legacy:
        capture_rule: proximity
        capture_gap: 0.03
        capture_speed: 0.2
        capture_steps: 3
      strict:
        capture_rule: proximity
        capture_gap: 0.005
        capture_speed: 0.1
        capture_steps: 10
configured:
  inverted_pendulum:
    kind: configured
    model_file: .venv/lib/python3.11/site-packages/gymnasium/envs/mujoco/assets/inverted_pendulum.xml
  inverted_double_pendulum:
    kind: configured
    model_file: .venv/lib/python3.11/site-packages/gymnasium/envs/mujoco/assets/inverted_double_pendulum.xml
inverted_pendulum:
  learners:
    enac:
      trials_per_update: 8
      updates: 2
      horizon: 100
      estimator: enac
      baseline: constant
      alpha: 0.01
      regulariser: paper
      step_rule: fixed
      learning_rate: 1.0e-05
      step_size: fixed
      max_step: 0.0
      guard: 'off'
      guard_margin: 0.0
      guard_halvings: 4
      line_search_scales:
      - 0.5
      - 1.0
      - 2.0
      line_search_trials: 4
      certify: false
      rho_max: 1.0
      disk_min: 0.0
      certify_halvings: 8
      certify_perturbation: 0.0
      certify_draws: 64
      certify_unstable: 0.0
      trial_starts: distribution
      perturb: 0.0
  plant:
    model: gymnasium:envs/mujoco/assets/inverted_pendulum.xml
    actuator: slide
    inputs:
      x:
        quantity: qpos:slider
        reference: 0.0
        noise: 0.0
      angle:
        quantity: qpos:hinge
        reference: 0.0
        noise: 0.0
    substeps: 2
    ctrl_limits: null
    failure:
      angle:
        quantity: qpos:hinge
        low: -0.2
        high: 0.2
    target: {}
    reward:
      form: alive
      alive: 1.0
      penalties: {}
    start:
      qpos: null
      qvel: null
      qpos_noise: uniform
      qvel_noise: uniform
      qpos_scale: 0.01
      qvel_scale: 0.01
  policy:
    degrees:
    - 4
    - 4
    sigma: 0.3
    mode: output
  demo:
    kind: lqr
    gains: []
    q:
    - 1.0
    - 10.0
    - 0.1
    - 0.1
    r: 1.0
    w: []
    v: []
    horizon: 300
    start:
    - 0.0
    - 0.1
    - 0.0
    - 0.0
  imitate:
    ridge: 0.0
    horizon: 200
  train:
    runs: 1
    start:
    - 0.0
    - 0.1
    - 0.0
    - 0.0
  gym:
    env_id: InvertedPendulum-v5
    inputs:
    - obs:0
    - obs:1
    episodes: 3
    first_seed: 0
  analyse:
    roa:
      first:
        coordinate: 0
        low: -0.5
        high: 0.5
        count: 3
      second:
        coordinate: 1
        low: -0.2
        high: 0.2
        count: 3
      horizon: 100
  generalise:
    first:
      coordinate: 1
      low: -0.19
      high: 0.19
      count: 3
    second:
      coordinate: 3
      low: -3.0
      high: 3.0
      count: 3
    horizon: 100
  references:
    q:
    - 1.0
    - 10.0
    - 0.1
    - 0.1
    r: 1.0
    perturbations:
    - 0.05
    draws: 10
    horizon: 100
  media:
    seconds: 5.0
    camera: null
    view:
      lookat:
      - 0.0
      - 0.0
      - 0.3
      distance: 2.0
      azimuth: 90.0
      elevation: -10.0
inverted_double_pendulum:
  learners:
    enac:
      trials_per_update: 8
      updates: 2
      horizon: 100
      estimator: enac
      baseline: constant
      alpha: 0.01
      regulariser: paper
      step_rule: fixed
      learning_rate: 1.0
      step_size: kl
      max_step: 0.0
      guard: 'off'
      guard_margin: 0.0
      guard_halvings: 4
      line_search_scales:
      - 0.5
      - 1.0
      - 2.0
      line_search_trials: 4
      certify: true
      rho_max: 0.99
      disk_min: 0.0
      certify_halvings: 8
      certify_perturbation: 0.0
      certify_draws: 64
      certify_unstable: 0.0
      trial_starts: distribution
      perturb: 0.0
  plant:
    model: gymnasium:envs/mujoco/assets/inverted_double_pendulum.xml
    actuator: slide
    inputs:
      x:
        quantity: qpos:slider
        reference: 0.0
        noise: 0.0
      angle1:
        quantity: qpos:hinge
        reference: 0.0
        noise: 0.0
      angle2:
        quantity: qpos:hinge2
        reference: 0.0
        noise: 0.0
      vx:
        quantity: qvel:slider
        reference: 0.0
        noise: 0.0
      v1:
        quantity: qvel:hinge
        reference: 0.0
        noise: 0.0
      v2:
        quantity: qvel:hinge2
        reference: 0.0
        noise: 0.0
    substeps: 5
    ctrl_limits: null
    failure:
      tip:
        quantity: site:tip:z
        low: 1.0
        high: null
    target: {}
    reward:
      form: alive
      alive: 10.0
      penalties:
        x:
          quantity: site:tip:x
          weight: 0.01
          reference: 0.0
        z:
          quantity: site:tip:z
          weight: 1.0
          reference: 2.0
        v1:
          quantity: qvel:hinge
          weight: 0.001
          reference: 0.0
        v2:
          quantity: qvel:hinge2
          weight: 0.005
          reference: 0.0
    start:
      qpos: null
      qvel: null
      qpos_noise: uniform
      qvel_noise: normal
      qpos_scale: 0.1
      qvel_scale: 0.1
  policy:
    degrees:
    - 1
    - 1
    - 1
    - 1
    - 1
    - 1
    sigma: 0.05
    mode: output
  demo:
    kind: pd
    gains:
    - - -0.4
      - 0.0
    - - -2.0
      - 0.0
    - - -5.0
      - 0.0
    - - -0.5
      - 0.0
    - - -1.0
      - 0.0
    - - -0.8
      - 0.0
    q: []
    r: 1.0
    w: []
    v: []
    horizon: 300
    start:
    - 0.0
    - 0.05
    - -0.05
    - 0.0
    - 0.0
    - 0.0
  imitate:
    ridge: 0.0
    horizon: 200
  train:
    runs: 1
    start:
    - 0.0
    - 0.05
    - -0.05
    - 0.0
    - 0.0
    - 0.0
  gym:
    env_id: InvertedDoublePendulum-v5
    inputs:
    - obs:0
    - atan2:1:3
    - atan2:2:4
    - obs:5
    - obs:6
    - obs:7
    episodes: 3
    first_seed: 0
  analyse:
    roa:
      first:
        coordinate: 0
        low: -0.5
        high: 0.5
        count: 3
      second:
        coordinate: 1
        low: -0.2
        high: 0.2
        count: 3
      horizon: 100
  generalise:
    first:
      coordinate: 1
      low: -0.3
      high: 0.3
      count: 3
    second:
      coordinate: 2
      low: -0.3
      high: 0.3
      count: 3
    horizon: 100
  references:
    q:
    - 1.0
    - 1.0
    - 1.0
    - 0.0
    - 0.0
    - 0.0
    r: 1.0
    perturbations:
    - 0.05
    draws: 10
    horizon: 100
  media:
    seconds: 5.0
    camera: null
    view:
      lookat:
      - 0.0
      - 0.0
      - 0.6
      distance: 3.0
      azimuth: 90.0
      elevation: -10.0
profile: smoke
seed: 0
workers: 2
progress: true
exp: cartpole
variant: null
in_dir: null
out_dir: null
timings: null
resume: false
trained:
  cartpole-reg:
    experiment: cartpole
    variant: reg
    plant: cartpole
  cartpole-unreg:
    experiment: cartpole
    variant: unreg
    plant: cartpole
  robot-enac:
    experiment: robot
    variant: enac
    plant: ball_interception
  robot-no_line_search:
    experiment: robot
    variant: no_line_search
    plant: ball_interception
evaluated:
  robot-enac:
    experiment: robot
    variant: enac
    plant: ball_interception
  robot-no_line_search:
    experiment: robot
    variant: no_line_search
    plant: ball_interception
generalised:
  inverted_pendulum:
    model_file: .venv/lib/python3.11/site-packages/gymnasium/envs/mujoco/assets/inverted_pendulum.xml
  inverted_double_pendulum:
    model_file: .venv/lib/python3.11/site-packages/gymnasium/envs/mujoco/assets/inverted_double_pendulum.xml
referenced:
  inverted_pendulum:
    model_file: .venv/lib/python3.11/site-packages/gymnasium/envs/mujoco/assets/inverted_pendulum.xml
  inverted_double_pendulum:
    model_file: .venv/lib/python3.11/site-packages/gymnasium/envs/mujoco/assets/inverted_double_pendulum.xml
policy_file: null
