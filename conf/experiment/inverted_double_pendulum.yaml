# Gymnasium's InvertedDoublePendulum-v5 (its unmodified MJCF, from the installed gymnasium package),
# configured only: no Python. Six z-policies of degree 1 (static gains) on what Gymnasium observes:
# the cart position, the two hinge angles and their three velocities, imitating a deliberately modest
# full-state controller (a rough LQR design rounded to one digit, which fails in 7 of Gymnasium's
# 100 episodes); the learner makes up the difference; scored in Gymnasium itself.
defaults:
  - /registry@_global_.configured.inverted_double_pendulum: configured   # dvc.yaml's model stages run for it
  - /learner@learners.enac: gym
  - _self_

plant:
  model: gymnasium:envs/mujoco/assets/inverted_double_pendulum.xml
  actuator: slide
  inputs:
    x: {quantity: "qpos:slider", reference: 0.0, noise: 0.0}
    angle1: {quantity: "qpos:hinge", reference: 0.0, noise: 0.0}
    angle2: {quantity: "qpos:hinge2", reference: 0.0, noise: 0.0}
    vx: {quantity: "qvel:slider", reference: 0.0, noise: 0.0}     # Gymnasium observes the velocities too
    v1: {quantity: "qvel:hinge", reference: 0.0, noise: 0.0}
    v2: {quantity: "qvel:hinge2", reference: 0.0, noise: 0.0}
  substeps: 5                  # Gymnasium's frame_skip: control period 5 x 0.01 s
  ctrl_limits: null            # the actuator's ctrlrange, [-1, 1]
  failure:                     # Gymnasium's termination: the tip at or below z = 1
    tip: {quantity: "site:tip:z", low: 1.0, high: null}
  target: {}
  reward:                      # Gymnasium's: 10 alive - 0.01 x^2 - (z - 2)^2 - 1e-3 v1^2 - 5e-3 v2^2
    form: alive
    alive: 10.0
    penalties:
      x: {quantity: "site:tip:x", weight: 0.01, reference: 0.0}
      z: {quantity: "site:tip:z", weight: 1.0, reference: 2.0}
      v1: {quantity: "qvel:hinge", weight: 0.001, reference: 0.0}
      v2: {quantity: "qvel:hinge2", weight: 0.005, reference: 0.0}
  start:                       # Gymnasium's reset: qpos += U(-0.1, 0.1), qvel += 0.1 N(0, 1)
    qpos: null
    qvel: null
    qpos_noise: uniform
    qvel_noise: normal
    qpos_scale: 0.1
    qvel_scale: 0.1
learners:
  enac:                        # conf/learner/gym.yaml with KL-bounded steps and the certified step (the closed
    step_size: kl              # loop's spectral radius <= 0.99; it never binds here): one run of 45 updates x 20
    learning_rate: 1.0         # trials x 100 steps, about 93,000 environment steps with the demonstration
    updates: 45
    certify: true
    rho_max: 0.99
policy:
  degrees: [1, 1, 1, 1, 1, 1]  # one static gain per input: the demonstrator's form
  sigma: 0.05                  # exploration on u (ctrlrange +-1)
  mode: output
demo:                          # u = -(0.4 x + 2 q1 + 5 q2 + 0.5 vx + 1 v1 + 0.8 v2): the discrete LQR of MuJoCo's
  kind: pd                     # linearisation weighting the positions only (q = (1, 1, 1, 0, 0, 0), r = 1:
  gains:                       # K = (0.407, 2.207, 5.309, 0.463, 0.998, 0.835)) rounded to one significant digit;
    - [-0.4, 0.0]              # in Gymnasium 8711.2, 93/100 episodes to 1000 steps (the exact K: 8896.7, 95/100)
    - [-2.0, 0.0]
    - [-5.0, 0.0]
    - [-0.5, 0.0]
    - [-1.0, 0.0]
    - [-0.8, 0.0]
  q: []                        # lqr/lqg only
  r: 1.0
  w: []
  v: []
  horizon: 1000
  start: [0.0, 0.05, -0.05, 0.0, 0.0, 0.0]
imitate:
  ridge: 0.0
  horizon: 1000
train:
  runs: 1                      # one long run: with several, the deployed run is picked by a 100-step evaluation
  start: [0.0, 0.05, -0.05, 0.0, 0.0, 0.0]   # that every run ends at 936 (trials: learners.*.trial_starts)
gym:
  env_id: InvertedDoublePendulum-v5
  inputs: ["obs:0", "atan2:1:3", "atan2:2:4", "obs:5", "obs:6", "obs:7"]   # obs = (x, sin q1, sin q2, cos q1, cos q2, v, ...)
  episodes: 100
  first_seed: 0
analyse:                       # stage analyse_model: poles and margins on the linearisation, and a slice of
  roa:                         # the region of attraction over two start coordinates (the others at train.start)
    first: {coordinate: 0, low: -0.5, high: 0.5, count: 11}      # cart position, m
    second: {coordinate: 1, low: -0.2, high: 0.2, count: 11}     # (first) hinge angle, rad
    horizon: 500
generalise:                    # stage generalise_model: every run's final policy from a slice of starts (the
  first: {coordinate: 1, low: -0.3, high: 0.3, count: 7}      # others at train.start): first hinge angle, rad
  second: {coordinate: 2, low: -0.3, high: 0.3, count: 7}     # second hinge angle, rad
  horizon: 1000                # Gymnasium's episode length
references:                    # stage references_model: what the learned policy is measured against
  q: [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]   # the weights the demonstrator was rounded from
  r: 1.0                       # the LQR's control weight (full state, true velocities: the anchor)
  perturbations: [0.05]        # relative errors: every gain (z-policy parameter) x (1 + 0.05 z)
  draws: 200                   # perturbed copies of each controller, noise-free from train.start
  horizon: 1000                # Gymnasium's episode length
media:                         # stage media: media/inverted_double_pendulum.gif, the imitation beside the deployed run
  seconds: 5.0                 # simulated, noise-free from train.start
  camera: null                 # the model has no camera: a free camera placed by view
  view: {lookat: [0.0, 0.0, 0.6], distance: 3.0, azimuth: 90.0, elevation: -10.0}   # side on, slightly from above
