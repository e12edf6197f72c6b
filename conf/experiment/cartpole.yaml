# Cart-pole balancing with two degree-10 z-policies on position and angle (paper V-A, Fig. 2-3).
defaults:
  - /plant@plant: cartpole
  - /policy@policy: cartpole
  - /learner@learner: cartpole

demo:
  start: [0.5, 0.05]          # (x m, angle rad) of the single demonstration
  horizon: 500
  # PD-type sample controllers on finite differences of the observed positions:
  # u1 = kx*x + kdx*dx/dt (R1, cart), u2 = ka*angle + kda*dangle/dt (R2, pole)
  gains: {x: 1.0, x_dot: 2.0, angle: 30.0, angle_dot: 5.0}
imitate:
  ridge: 0.0                  # Tikhonov weight of the teacher-forced fit (0: minimum-norm lstsq)
train:
  runs: 20                    # independent learning experiments (seeds 0..runs-1)
  start: [0.5, 0.05]          # training start state (x m, angle rad), outside the target region
  variants:                   # the learners trained by DVC's foreach; each overrides learner keys
    reg: {alpha: 0.01}
    unreg: {alpha: 0.0}
anchor:
  # full-state discrete LQR on the linearised plant, an upper reference for eq. 67
  q: [1000.0, 1000.0, 1.0, 1.0]
  r: 0.1
generalise:
  positions: {low: -1.0, high: 1.0, count: 11}
  angles: {low: -0.1, high: 0.1, count: 6}
  horizon: 500
