"""The DVC stages: one Hydra app per stage group of ``dvc.yaml``, each module named as its stage.

``python -m pipeline.stages.<stage>`` runs one (``dvc.yaml`` gives it its folders: ``in_dir=``,
``out_dir=``, ``timings=``). A stage reads the typed config (:mod:`pipeline.core.app`), calls its
experiment (:func:`pipeline.experiments.get`) and writes the files it declares; no stage imports another.
Nothing is imported here: every stage's ``dvc.yaml`` deps name this file.
"""
