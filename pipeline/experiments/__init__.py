"""The experiment registry: every experiment is listed once, in ``conf/config.yaml``'s defaults.

``names()`` reads the entries ``experiment@<name>: <option>`` of ``conf/config.yaml``'s defaults list,
in order. ``get(name)`` returns the experiment's class: the ``EXPERIMENT`` of the module
:mod:`pipeline.experiments.<name>` where the experiment has its own code (the paper's cartpole and
robot), else :class:`pipeline.experiments.configured.ConfiguredExperiment`, which builds any MuJoCo
model from its config section alone. A new plant is one file ``conf/experiment/<name>.yaml`` and
one defaults entry; no Python.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from functools import cache
from pathlib import Path

CONFIG = Path(__file__).resolve().parents[2] / "conf" / "config.yaml"
_NOT_EXPERIMENTS = {"base", "configured", "configured_schema"}  # modules of this package that are no experiment
_ENTRY = re.compile(r"^\s*-\s*experiment@([A-Za-z_][A-Za-z0-9_]*)\s*:\s*([A-Za-z0-9_]+)\s*(#.*)?$")


@cache
def names() -> list[str]:
    """Every experiment, in the order of ``conf/config.yaml``'s defaults."""
    found = []
    for line in CONFIG.read_text().splitlines():
        m = _ENTRY.match(line)
        if m and m.group(1) not in found:
            found.append(m.group(1))
    return found


def get(name: str):
    """The experiment class registered as ``name`` (one of :func:`names`)."""
    if name not in names():
        from pipeline.core.config import ConfigError

        raise ConfigError(f"exp must be one of {', '.join(names())}, got {name!r} (an experiment is listed in "
                          f"{CONFIG.parent.name}/{CONFIG.name}'s defaults as `- experiment@{name}: <file>`)")
    return experiment_class(name)


def is_configured(name: str) -> bool:
    """Whether experiment ``name`` has no module of its own here (its config section alone makes it)."""
    return importlib.util.find_spec(f"{__name__}.{name}") is None


@cache
def experiment_class(name: str):
    """The class of the experiment whose config section is ``name``, listed or not.

    A stage calls this with the sections of its composed config (params.yaml), so that what it
    runs never depends on reading ``conf/``.
    """
    if name in _NOT_EXPERIMENTS or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        from pipeline.core.config import ConfigError

        raise ConfigError(f"{name!r} cannot name an experiment (reserved or not an identifier)")
    if not is_configured(name):
        return importlib.import_module(f"{__name__}.{name}").EXPERIMENT
    from pipeline.experiments.configured import ConfiguredExperiment

    return type(f"{name.title().replace('_', '')}Experiment", (ConfiguredExperiment,), {"name": name})
