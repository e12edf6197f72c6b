# Gymnasium's InvertedPendulum-v5 (its unmodified MJCF, read from the installed gymnasium package),
# configured only: no Python. Two z-policies on the cart position and the pole angle, imitating an
# LQR on MuJoCo's own linearisation split into per-input PD parts; scored in Gymnasium itself.
defaults:
  - /registry@_global_.configured.inverted_pendulum: configured   # dvc.yaml's model stages run for it
  - /learner@learners.enac: gym
  - _self_

plant:
  model: gymnasium:envs/mujoco/assets/inverted_pendulum.xml
  actuator: slide
  inputs:                      # one z-policy each, e_i = reference - quantity
    x: {quantity: "qpos:slider", reference: 0.0, noise: 0.0}
    angle: {quantity: "qpos:hinge", reference: 0.0, noise: 0.0}
  substeps: 2                  # Gymnasium's frame_skip: control period 2 x 0.02 s
  ctrl_limits: null            # the actuator's ctrlrange, [-3, 3]
  failure:                     # Gymnasium's termination: |angle| > 0.2 rad
    angle: {quantity: "qpos:hinge", low: -0.2, high: 0.2}
  target: {}
  reward: {form: alive, alive: 1.0, penalties: {}}   # Gymnasium's reward: 1 per step that does not terminate
  start:                       # Gymnasium's reset: qpos, qvel += U(-0.01, 0.01)
    qpos: null
    qvel: null
    qpos_noise: uniform
    qvel_noise: uniform
    qpos_scale: 0.01
    qvel_scale: 0.01
policy:
  degrees: [4, 4]
  sigma: 0.3                   # exploration on u (the actuator's units; ctrlrange +-3)
  mode: output
demo:
  kind: lqr                    # an LQR on the linearisation, split into PD parts per input
  gains: []
  q: [1.0, 10.0, 0.1, 0.1]     # (x, angle, x_dot, angle_dot)
  r: 1.0
  w: []
  v: []
  horizon: 1000
  start: [0.0, 0.1, 0.0, 0.0]  # (x, angle, x_dot, angle_dot): a tilted pole, so that the demonstration excites
imitate:
  ridge: 0.0
  horizon: 1000
train:
  runs: 2
  start: [0.0, 0.1, 0.0, 0.0]   # the evaluation episode's start
gym:
  env_id: InvertedPendulum-v5
  inputs: ["obs:0", "obs:1"]   # obs = (qpos, qvel)
  episodes: 100
  first_seed: 0
analyse:                       # stage analyse_model: poles and margins on the linearisation, and a slice of
  roa:                         # the region of attraction over two start coordinates (the others at train.start)
    first: {coordinate: 0, low: -0.5, high: 0.5, count: 11}      # cart position, m
    second: {coordinate: 1, low: -0.2, high: 0.2, count: 11}     # (first) hinge angle, rad
    horizon: 500
generalise:                    # stage generalise_model: every run's final policy from a slice of starts (the
  first: {coordinate: 1, low: -0.19, high: 0.19, count: 7}    # others at train.start): hinge angle, rad (fails at 0.2)
  second: {coordinate: 3, low: -3.0, high: 3.0, count: 7}     # hinge angular velocity, rad/s
  horizon: 1000                # Gymnasium's episode length
references:                    # stage references_model: what the learned policy is measured against
  q: [1.0, 10.0, 0.1, 0.1]            # the demonstrator's weights (x, angle, x_dot, angle_dot)
  r: 1.0                       # the LQR's control weight (full state, true velocities: the anchor)
  perturbations: [0.05]        # relative errors: every gain (z-policy parameter) x (1 + 0.05 z)
  draws: 200                   # perturbed copies of each controller, noise-free from train.start
  horizon: 1000                # Gymnasium's episode length
media:                         # stage media: media/inverted_pendulum.gif, the imitation beside the deployed run
  seconds: 5.0                 # simulated, noise-free from train.start
  camera: null                 # the model has no camera: a free camera placed by view
  view: {lookat: [0.0, 0.0, 0.3], distance: 2.0, azimuth: 90.0, elevation: -10.0}   # side on, slightly from above
