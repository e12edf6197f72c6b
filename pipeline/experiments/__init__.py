"""The experiment registry: one module per experiment, named as its config section.

``get("cartpole")`` imports :mod:`pipeline.experiments.cartpole` and returns its
``EXPERIMENT`` class. A third experiment is one module here (a schema dataclass
and an :class:`~pipeline.experiments.base.Experiment` subclass) plus one config
group under ``conf/experiment/``; no stage changes.
"""

from __future__ import annotations

import importlib
import pkgutil
from functools import cache

_NOT_EXPERIMENTS = {"base"}


@cache
def names() -> list[str]:
    """Every experiment module, in alphabetical order."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name not in _NOT_EXPERIMENTS)


@cache
def get(name: str):
    """The experiment class registered as ``name``."""
    if name not in names():
        from pipeline.config import ConfigError

        raise ConfigError(f"exp must be one of {', '.join(names())}, got {name!r}")
    return importlib.import_module(f"{__name__}.{name}").EXPERIMENT
