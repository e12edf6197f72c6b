# The entry that the experiment cartpole (its module: pipeline/experiments/cartpole.py) adds for itself to the
# top-level mapping `modules`, from the first line of its defaults list:
#   - /registry@_global_.modules.cartpole: cartpole
# dvc.yaml's stages demonstrate and imitate run over that mapping's keys, train over params.yaml's `trained`
# (derived: every learner of every experiment in `modules`) and evaluate over `evaluated` (the learners of those
# with an evaluate section); a stage refuses in one line if the keys are not exactly the experiments with a module.
kind: module       # the experiment is pipeline.experiments.<name>.EXPERIMENT
plant: cartpole    # its plant's package, zpolicy/plants/<plant>/ (code and MJCF): the stages' dvc.yaml deps
