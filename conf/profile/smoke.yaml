# @package _global_
# A small, fast version of the whole pipeline, used by CI.
profile: smoke
cartpole:
  learners:
    reg: {updates: 3, horizon: 250}
    unreg: {updates: 3, horizon: 250}
  imitate: {horizon: 250}
  anchor: {horizon: 250}
  references: {maxiter: 3, popsize: 4, draws: 10, horizon: 250}
  train:
    runs: 2
  demo:
    horizon: 500
  generalise:
    positions: {low: -1.0, high: 1.0, count: 3}
    angles: {low: -0.1, high: 0.1, count: 2}
    horizon: 250
  analyse:
    long_horizon: 500
    roa:
      positions: {low: -2.0, high: 2.0, count: 5}
      angles: {low: -0.4, high: 0.4, count: 5}
      horizon: 250
robot:
  learners:
    enac: {updates: 2}
    no_line_search: {updates: 2}
  train:
    runs: 2
  evaluate:
    trials: 3
inverted_pendulum:
  learners:
    enac: {updates: 2, horizon: 100, trials_per_update: 8}
  demo: {horizon: 300}
  imitate: {horizon: 200}
  train: {runs: 1}
  gym: {episodes: 3}
  analyse:
    roa: {first: {count: 3}, second: {count: 3}, horizon: 100}
  generalise: {first: {count: 3}, second: {count: 3}, horizon: 100}
  references: {draws: 10, horizon: 100}
inverted_double_pendulum:
  learners:
    enac: {updates: 2, horizon: 100, trials_per_update: 8}
  demo: {horizon: 300}
  imitate: {horizon: 200}
  train: {runs: 1}
  gym: {episodes: 3}
  analyse:
    roa: {first: {count: 3}, second: {count: 3}, horizon: 100}
  generalise: {first: {count: 3}, second: {count: 3}, horizon: 100}
  references: {draws: 10, horizon: 100}
