"""The commands people run by hand: none is a DVC stage, and none writes a file a stage reads.

:mod:`~pipeline.tools.compose` (``conf/`` -> ``params.yaml``, ``--check``, ``--validate``),
:mod:`~pipeline.tools.play` (watch a controller), :mod:`~pipeline.tools.bench` (the training loop against
bare MuJoCo stepping), :mod:`~pipeline.tools.timings` (each stage's wall time), :mod:`~pipeline.tools.aggregate`
(any sweep's table and figure), :mod:`~pipeline.tools.study` (the studies of ``make studies``),
:mod:`~pipeline.tools.robust` (the robust-learning study of ``make robust``), and their helpers
:mod:`pipeline.tools.sweeps`. Each is ``python -m pipeline.tools.<name>``.

Stage ``report`` reads the studies' headline sentences through :mod:`pipeline.tools.sweeps.study` and
:mod:`pipeline.tools.robust` (the wording of a study is written once), so this file and those modules are
in its ``dvc.yaml`` deps. Nothing is imported here.
"""
