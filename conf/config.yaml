# Root of the composition. `python -m pipeline.compose` writes it to params.yaml,
# which DVC tracks; `dvc exp run -S key=value` composes it with DVC's Hydra mode.
# Every key is documented in README.md ("Configuration reference").
defaults:
  - experiment@cartpole: cartpole
  - experiment@robot: robot
  - profile: full
  - _self_

seed: 0          # root seed; every learning run's streams are SeedSequence(seed, spawn_key=(run,))
workers: 2       # processes for the training stages (one MuJoCo thread each)
progress: true   # progress bars on long stages
exp: cartpole          # which experiment the pipeline apps run (cartpole or robot)
variant: null          # a learner variant of <experiment>.train.variants applied over <experiment>.learner

hydra:
  run:
    dir: outputs/${hydra.job.name}
  sweep:
    dir: multirun/${hydra.job.name}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    # a multirun refuses to start in a directory that already holds a sweep
    fresh_sweep_dir:
      _target_: pipeline.aggregate.FreshSweepDir
