# Root of the composition. `python -m pipeline.tools.compose` writes it to params.yaml,
# which DVC tracks; `dvc exp run -S key=value` composes it with DVC's Hydra mode.
# Every key is documented in docs/configuration.md (generated from the schemas and these comments).
defaults:
  - experiment@cartpole: cartpole
  - experiment@robot: robot
  - experiment@inverted_pendulum: inverted_pendulum                 # Gymnasium's InvertedPendulum-v5, configured only
  - experiment@inverted_double_pendulum: inverted_double_pendulum   # Gymnasium's InvertedDoublePendulum-v5
  - profile: full
  - override hydra/help: zpolicy
  - _self_

# root seed, int >= 0: learning run i draws from SeedSequence(seed, spawn_key=(i,)), split into exploration, sensor
# and line-search streams; the demonstration, the noise-seeded evaluation and the imitation's closed-loop check
# have their own named streams (zpolicy.streams). Adding runs or workers never changes a run's numbers.
seed: 0
workers: 2       # processes for the training stages (one MuJoCo thread each)
progress: true   # progress bars on long stages (shown on a terminal only)
exp: cartpole    # which experiment a stage runs (a module of pipeline/experiments/)
variant: null    # which of <exp>.learners train trains and evaluate evaluates, and the target of the learner. shorthand; null: the first one (dvc.yaml passes reg, unreg, enac)
in_dir: null     # folder a stage reads its inputs from (set by dvc.yaml); null: none (hand runs)
out_dir: null    # folder a stage writes into (set by dvc.yaml); null: the Hydra run directory
timings: null    # folder for the stage's wall-time record (dvc.yaml: logs/timings); null: the run directory
resume: false    # with -m and an existing hydra.sweep.dir started with the same overrides: keep the complete jobs, rerun the others; refused for a single run
modules: {}        # filled by the experiments with a module of their own (conf/registry/<name>.yaml): dvc.yaml's demonstrate and imitate run over its keys
trained: ${zpolicy_learners:}             # derived: {<name>-<learner>: {experiment, variant, plant}} of every learner of the experiments in modules; dvc.yaml's train runs over its keys
evaluated: ${zpolicy_learners:evaluate}   # derived: the same for the experiments in modules with an evaluate section; dvc.yaml's evaluate runs over its keys
configured: {}     # filled by the experiments with no module of their own (conf/registry/configured.yaml): dvc.yaml's *_model stages run over its keys
generalised: ${zpolicy_configuring:generalise}   # derived: {name: {model_file}} of the configured experiments whose generalise section is set; dvc.yaml's generalise_model runs over its keys
referenced: ${zpolicy_configuring:references}    # derived: {name: {model_file}} of the configured experiments whose references section is set; dvc.yaml's references_model runs over its keys
policy_file: null  # a policy file (train writes policies/run_<i>.json) that a hand run of generalise/evaluate tests instead of in_dir's learners; refused if made for another experiment, degrees, exploration mode or plant

hydra:
  run:
    dir: outputs/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: multirun/${hydra.job.name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    # a run or sweep refuses to start in a directory that already holds one, and then touches nothing
    fresh_output_dir:
      _target_: pipeline.core.callbacks.FreshOutputDir
