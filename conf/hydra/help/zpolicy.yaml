# `python -m pipeline.stages.<stage> --help`
app_name: ${hydra.job.name}
header: |
  ${hydra.help.app_name}: a stage of the zpolicy pipeline (z-policies imitated, then improved by eNAC).
footer: |
  Configuration reference: docs/configuration.md (make docs). Hydra's own flags: --hydra-help.
template: |
  ${hydra.help.header}
  Run by `dvc repro`, a stage reads params.yaml and the folders dvc.yaml gives it. Run by hand,
  it composes conf/ and writes only into its own timestamped directory under outputs/.

  == Choosing what to run ==
    exp=<name>                 the experiment (default cartpole), one of conf/config.yaml's registry:
                               ${zpolicy_experiments:}
    variant=<name>             the learner of <exp>.learners the train stage trains (default: the first)
    profile=full|smoke         the paper's sizes, or a small fast version (CI)
    in_dir=DIR out_dir=DIR     read inputs from / write into DIR (hand runs: nothing is read unless
                               in_dir is set; imitate and train then demonstrate and imitate in-process)

  == Overriding values ==
    Full keys:  cartpole.learners.reg.alpha=0.02  cartpole.policy.sigma=1  robot.train.runs=3
    Shorthand for the selected experiment (exp=):
      plant.X policy.X demo.X imitate.X train.X anchor.X generalise.X evaluate.X  ->  <exp>.<section>.X
      learner.X                                                             ->  <exp>.learners.<variant>.X
    Every key must keep a value of its type and range; a mistake is one line naming the key.

  == Sweeps (Hydra multirun) ==
    python -m pipeline.stages.train -m learner.alpha=0,0.01 seed=0,1
    python -m pipeline.stages.train -m +sweep=regulariser|trials|sigma|degree [hydra/launcher=local workers=1]
    python -m pipeline.tools.aggregate multirun/sweeps/<name> --name <name>

  ${hydra.help.footer}
