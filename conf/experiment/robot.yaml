# Ball interception by an omnidirectional robot (paper V-B, Fig. 4-5). Filled in by the robot issue.
defaults:
  - /plant@plant: ball_interception
  - /policy@policy: robot
  - /learner@learner: robot
demo: {}
imitate:
  ridge: 0.0
train:
  runs: 10
  variants: {}
