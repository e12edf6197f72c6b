"""The zpolicy pipeline: Hydra apps, one per DVC stage (see dvc.yaml).

Importing the package pins the numerical environment first (:mod:`pipeline.core.numerics`), before
any stage loads numpy or scipy, so that every stage gives the same bits on every x86-64 with AVX2.
"""

from pipeline.core import numerics as _numerics

_numerics.pin()
