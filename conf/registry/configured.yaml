# The entry that an experiment without code of its own adds for itself to the top-level mapping
# `configured`, from the first line of its defaults list:
#   - /registry@_global_.configured.<name>: configured
# dvc.yaml's stages demonstrate_model, imitate_model, train_model, analyse_model, score, media_model and
# render_model run over that mapping's keys (DVC's foreach cannot read Hydra's defaults list, so each
# experiment names itself here); a stage refuses in one line if the keys are not exactly the configured experiments.
kind: configured   # the only kind: the experiment is pipeline.experiments.configured.ConfiguredExperiment
# The MJCF file that the experiment's plant.model names, as the model stages' dvc.yaml deps name it (so a
# changed model, or an upgraded package it comes from, reruns them): relative to the repository, or under
# .venv/ for a file of an installed package. Derived when conf/ is composed; every stage checks it.
model_file: ${zpolicy_model_file:}
