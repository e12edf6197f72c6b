# Gymnasium's InvertedDoublePendulum-v5 (its unmodified MJCF, from the installed gymnasium package),
# configured only: no Python. Three z-policies on the cart position and the two hinge angles,
# imitating a deliberately modest LQG controller (MuJoCo's own linearisation, split exactly into
# one degree-7 part per input); scored in Gymnasium itself.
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
  enac:                        # conf/learner/gym.yaml with the certified step and KL-bounded steps: unconstrained,
    step_size: kl              # these steps leave a policy that survives the 100-step trials but falls after them
    learning_rate: 0.01        # (Gymnasium mean 1043); certified (closed-loop spectral radius <= 0.99) they keep it
    updates: 20                # 2 runs x 20 updates x 20 trials x 100 steps: about 70,000 environment steps
    certify: true
    rho_max: 0.99
policy:
  degrees: [7, 7, 7]           # the LQG's parts are of order 6: degree 7 imitates them exactly
  sigma: 0.05                  # exploration on u (ctrlrange +-1)
  mode: output
demo:
  kind: lqg
  gains: []
  q: [1.0, 10.0, 10.0, 0.1, 0.1, 0.1]   # (x, angle1, angle2, their velocities)
  r: 1.0
  w: [1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4, 1.0e-4]
  v: [1.0e-4, 1.0e-4, 1.0e-4]
  horizon: 1000
  start: [0.0, 0.05, -0.05, 0.0, 0.0, 0.0]
imitate:
  ridge: 0.0
  horizon: 1000
train:
  runs: 2
  start: [0.0, 0.05, -0.05, 0.0, 0.0, 0.0]   # the evaluation episode's start (trials: learners.*.trial_starts)
gym:
  env_id: InvertedDoublePendulum-v5
  inputs: ["obs:0", "atan2:1:3", "atan2:2:4"]   # obs = (x, sin q1, sin q2, cos q1, cos q2, ...)
  episodes: 100
  first_seed: 0
analyse:                       # stage analyse_model: poles and margins on the linearisation, and a slice of
  roa:                         # the region of attraction over two start coordinates (the others at train.start)
    first: {coordinate: 0, low: -0.5, high: 0.5, count: 11}      # cart position, m
    second: {coordinate: 1, low: -0.2, high: 0.2, count: 11}     # (first) hinge angle, rad
    horizon: 500
media:                         # stage media: media/inverted_double_pendulum.gif, the imitation beside the deployed run
  seconds: 5.0                 # simulated, noise-free from train.start
  camera: null                 # the model has no camera: a free camera placed by view
  view: {lookat: [0.0, 0.0, 0.6], distance: 3.0, azimuth: 90.0, elevation: -10.0}   # side on, slightly from above
