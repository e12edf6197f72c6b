# @package _global_
# Study arm (conf/sweep/robust.yaml, issue 22): every trial on a plant with pole length and masses each x (1 + 0.2 u), u ~ U(-1, 1).
cartpole:
  learners:
    reg:
      perturb: 0.2
