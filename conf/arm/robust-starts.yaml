# @package _global_
# Study arm (conf/sweep/robust.yaml, issue 22): trials drawn uniformly from the 66-start box (the generalisation grid's).
cartpole:
  learners:
    reg:
      trial_starts: distribution
