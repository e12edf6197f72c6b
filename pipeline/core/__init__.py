"""The framework every stage and tool stands on: no stage, figure or experiment of its own.

:mod:`~pipeline.core.app` (the stage decorator, one-line errors, folders, wall times),
:mod:`~pipeline.core.composition` (the one place ``conf/`` is composed and typed),
:mod:`~pipeline.core.config` (the schemas and the typed check of a section), :mod:`~pipeline.core.io`
(a stage's files), :mod:`~pipeline.core.jobs` (sweep jobs' records), :mod:`~pipeline.core.callbacks`
(Hydra's callbacks), :mod:`~pipeline.core.numerics` (the pinned numerical environment) and
:mod:`~pipeline.core.yaml_loader` (OmegaConf's YAML loading on libyaml, each text loaded once per process).

Nothing is imported here: ``pipeline/__init__.py`` pins the numerics through this package before numpy
loads, and every stage's ``dvc.yaml`` deps name this file.
"""
