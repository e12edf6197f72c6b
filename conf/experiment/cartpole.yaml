# Cart-pole balancing with two degree-10 z-policies on position and angle (paper V-A, Fig. 2-3).
# Two learners, trained by DVC as train@cartpole-reg and train@cartpole-unreg: the same
# eNAC (conf/learner/cartpole.yaml) with and without the regularisation term (eq. 65).
defaults:
  - /registry@_global_.modules.cartpole: cartpole   # dvc.yaml's stages of the experiments with a module run for it
  - /plant@plant: cartpole
  - /policy@policy: cartpole
  - /learner@learners.reg: cartpole
  - /learner@learners.unreg: cartpole
  - _self_

learners:
  unreg:
    alpha: 0.0                # no regularisation term: the paper's unregularised eNAC
demo:
  start: [0.5, 0.05]          # (x m, angle rad) of the single demonstration
  horizon: 500               # steps of the demonstration
  # PD-type sample controllers on finite differences of the observed positions:
  # u1 = x*x + x_dot*dx/dt (R1, cart), u2 = angle*angle + angle_dot*dangle/dt (R2, pole)
  gains: {x: 1.0, x_dot: 2.0, angle: 30.0, angle_dot: 5.0}
imitate:
  ridge: 0.0                  # Tikhonov weight of the teacher-forced fit (0: minimum-norm lstsq)
  horizon: 500                # steps of the imitation's closed-loop check from the training start (the stage stops if it fails)
train:
  runs: 20                    # independent learning runs (seeds 0..runs-1) of every learner
  start: [0.5, 0.05]          # training start state (x m, angle rad), outside the target region; also the anchor's start
anchor:
  # full-state discrete LQR on the linearised plant, an upper reference for eq. 67
  q: [1000.0, 1000.0, 1.0, 1.0]   # weights on (x, angle, x_dot, angle_dot)
  r: 0.1                      # weight on u
  horizon: 500                # steps of its episode from the training start
references:                   # stage references: what the learned reward is measured against
  gain_scale: 3.0             # best static full-state gain: each gain searched between 0 and 3x the LQR gain's
  maxiter: 60                 # differential-evolution generations (scipy.optimize.differential_evolution)
  popsize: 15                 # scipy's popsize: 15 x 4 = 60 gains per generation, one batched rollout each
  perturbations: [0.01, 0.05] # relative errors: each gain (or z-policy parameter) times (1 + rel z), z ~ N(0, 1)
  draws: 200                  # perturbed controllers per size
  horizon: 500                # steps of every episode from the training start
generalise:
  positions: {low: -1.0, high: 1.0, count: 11}   # start positions, m
  angles: {low: -0.1, high: 0.1, count: 6}       # start angles, rad
  horizon: 500                # steps of each generalisation episode
analyse:                      # control analysis of the learned policies (stage analyse)
  long_horizon: 5000          # steps of the long runs of every final policy (100 s)
  disturbance: [0.01, 0.001]  # (x m, angle rad): the small start near upright of the second long run
  roa:                        # region of attraction: success (the generalisation rule) over this grid
    positions: {low: -2.0, high: 2.0, count: 41}
    angles: {low: -0.4, high: 0.4, count: 41}
    horizon: 500
