# Ball interception by an omnidirectional robot (paper V-B, Fig. 4-5): one degree-4
# z-policy maps the noisy estimated ball distance to the desired speed towards the ball.
defaults:
  - /registry@_global_.modules.robot: robot   # dvc.yaml's stages of the experiments with a module run for it
  - /plant@plant: ball_interception
  - /policy@policy: robot
  - /learner@learners.enac: robot
  - /learner@learners.no_line_search: robot
  - _self_

learners:
  no_line_search:           # the KL step alone: 14 x 5 = 70 trials, the paper's stated budget
    step_rule: fixed        # (enac also runs 3 x 4 line-search rollouts per update: 130 trials)

demo:                     # the scripted teleoperator (zpolicy.demonstrators.teleoperator_demo)
  cruise_speed: 0.45      # m/s the operator wants far from the ball
  creep_speed: 0.1        # m/s wanted at contact
  brake_gain: 0.45        # 1/s, wanted speed = creep + brake_gain * distance (up to cruise)
  hand_rate: 0.4          # m/s^2, fastest stick movement
  reaction_delay: 0.3     # s
  jitter_std: 0.03        # m/s, hand tremor (AR(1))
  jitter_time: 0.2        # s, tremor correlation time
  max_time: 15.0          # s, the demonstration stops here if the ball was not captured
imitate:
  ridge: 0.0
  horizon: 300            # steps of the imitation's closed-loop check (10 s at 30 Hz)
train:
  runs: 10                # seeds (the paper had one run)
  start: [2.0]            # ball distance at the start, m (bumper to ball surface), >= 0, with the centre distance below plant.lose_distance; also the demonstration's
evaluate:
  trials: 20              # noise-seeded evaluation episodes per run, before and after learning
  horizon: 300            # steps per evaluation episode
  rules:                  # the same trials judged by other capture rules (plant parameters replaced)
    legacy:               # the capture rule before the dribbler: near the bumper and slow, no contact
      capture_rule: proximity
      capture_gap: 0.03
      capture_speed: 0.2
      capture_steps: 3
    strict:               # the same rule, strict: within 5 mm, 0.1 m/s, for 10 steps (1/3 s)
      capture_rule: proximity
      capture_gap: 0.005
      capture_speed: 0.1
      capture_steps: 10
