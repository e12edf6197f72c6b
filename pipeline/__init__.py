"""The zpolicy pipeline: the DVC stages and the tools around the library (see dvc.yaml, docs/layout.md).

:mod:`pipeline.stages` (one Hydra app per stage), :mod:`pipeline.core` (the framework),
:mod:`pipeline.experiments` (a config section turned into plant, controller and learners),
:mod:`pipeline.reporting` (metrics, statistics, figures, the report's sections) and
:mod:`pipeline.tools` (the commands run by hand).

Importing the package pins the numerical environment first (:mod:`pipeline.core.numerics`), before
any stage loads numpy or scipy, so that every stage gives the same bits on every x86-64 with AVX2.
"""

from pipeline.core import numerics as _numerics

_numerics.pin()
