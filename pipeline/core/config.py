"""The composed config turned into typed objects once, with one-line errors naming the full key.

Every section is checked against a dataclass schema with ``OmegaConf.structured``:
an unknown key, a missing key, a value of the wrong type or out of range is a
:class:`ConfigError` whose message starts with the full key (``cartpole.learners.reg.alpha``).
The library's dataclasses (``CartPoleParams``, ``LearnerConfig``, ...) are their own
schemas; the pipeline's sections are the dataclasses below and in each experiment module.
No default is ever filled in: ``conf/`` (composed into ``params.yaml``) holds every value.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import typing
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, cast

import numpy as np
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from zpolicy.controllers import SumController


class ConfigError(ValueError):
    """A malformed configuration; the message names the full key and what was expected."""


def plain(node) -> Any:
    """An OmegaConf node as plain Python containers (anything else unchanged)."""
    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def _message(err: Exception) -> str:
    return str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__


def typed(cls, node, path: str):
    """``node`` (a mapping) checked against the dataclass ``cls`` and turned into an instance.

    Fields whose type is itself a dataclass are typed recursively; the others are
    converted by ``OmegaConf.structured`` (so ``"abc"`` for a float is an error, as is
    ``2.5`` for an int), then the dataclass's own ``__post_init__`` range-checks them.

    Raises
    ------
    ConfigError
        Naming ``path.<key>`` for an unknown, missing, mistyped or out-of-range key.
    """
    node = plain(node)
    if not isinstance(node, dict):
        raise ConfigError(f"{path} must be a mapping of {cls.__name__} fields, got {node!r}")
    if not path:  # the root: keys are named bare
        return _typed_root(cls, node)
    hints, names, nested, empty_ok, schema = _schema(cls)
    unknown = sorted(set(node) - set(names))
    if unknown:
        raise ConfigError(f"{path}.{unknown[0]} is not a config key; {path} has: {', '.join(names)}")
    missing = [n for n in names if n not in node]
    if missing:
        raise ConfigError(f"{path}.{missing[0]} is missing (every key must be set; see "
                          "docs/configuration.md)")
    flat = {n: node[n] for n in names if n not in nested}
    values = {n: _typed_nested(hints[n], node[n], f"{path}.{n}", n in empty_ok) for n in nested}
    # the same values of the same dataclass check to the same result: a stage types its sections twice (before
    # Hydra and in its task), a test process hundreds of times; repr tells 1, 1.0 and True apart
    seen = (cls, repr(flat))
    checked = _CHECKED.get(seen)
    if checked is None:
        try:
            merged = OmegaConf.merge(schema, flat)  # merge copies the cached schema
            checked = cast("dict[str, Any]", OmegaConf.to_container(merged))  # a structured DictConfig's
        except OmegaConfBaseException as err:
            key = getattr(err, "full_key", None) or ""
            raise ConfigError(f"{path}.{key}: {_message(err)}") from None
        _CHECKED[seen] = checked
    values.update(copy.deepcopy(checked))  # an instance's lists are its own
    try:
        return cls(**values)
    except (TypeError, ValueError) as err:
        text = _message(err)
        join = "." if text.split(" ", 1)[0].split(".")[0].split("[")[0] in names else ": "
        raise ConfigError(f"{path}{join}{text}") from None


_CHECKED: dict = {}  # (dataclass, repr of a mapping of its flat fields) -> the values OmegaConf checked them to


@functools.cache
def _schema(cls):
    """What :func:`typed` checks a mapping against, made once per dataclass (a stage types about a hundred
    sections, each of its own dataclass): the type hints, the field names, the nested fields (dataclasses or
    mappings of them), those that may be empty, and ``OmegaConf.structured`` of the flat fields' schema."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    nested = tuple(n for n in names if dataclasses.is_dataclass(hints[n]) or _dict_of_dataclass(hints[n])
                   or _optional_dataclass(hints[n]) is not None)  # in field order: the first bad key is named
    # a mapping of dataclasses may be empty where the schema's own default is (default_factory=dict)
    empty_ok = frozenset(f.name for f in dataclasses.fields(cls) if f.default_factory is dict)
    flat = [n for n in names if n not in nested]
    schema_cls = dataclasses.make_dataclass(f"{cls.__name__}Schema", [(n, _omega_type(hints[n])) for n in flat])
    return hints, names, nested, empty_ok, OmegaConf.structured(schema_cls)


def _typed_root(cls, node: dict):
    try:
        return typed(cls, node, "<root>")
    except ConfigError as err:
        raise ConfigError(str(err).replace("<root>.", "").replace("<root>", "the config")) from None


def _dict_of_dataclass(hint) -> bool:
    args = typing.get_args(hint)
    return typing.get_origin(hint) is dict and len(args) == 2 and dataclasses.is_dataclass(args[1])


def _optional_dataclass(hint):
    """The dataclass of ``Optional[<dataclass>]`` (a section a config may set to null), else None."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) is typing.Union and len(args) == 1 and len(typing.get_args(hint)) == 2 \
            and dataclasses.is_dataclass(args[0]):
        return args[0]
    return None


def _typed_nested(hint, node, path: str, may_be_empty: bool = False):
    section = _optional_dataclass(hint)
    if section is not None:
        return None if plain(node) is None else typed(section, node, path)
    if not _dict_of_dataclass(hint):
        return typed(hint, node, path)
    node = plain(node)
    if not isinstance(node, dict) or not (node or may_be_empty):
        raise ConfigError(f"{path} must be a non-empty mapping of name -> {typing.get_args(hint)[1].__name__}, "
                          f"got {node!r}")
    return {str(name): typed(typing.get_args(hint)[1], sub, f"{path}.{name}") for name, sub in node.items()}


def _omega_type(hint):
    """The type OmegaConf checks a value against (a tuple of numbers is a list of floats)."""
    if hint is tuple or typing.get_origin(hint) is tuple:
        return List[float]
    return hint


def need(ok: bool, key: str, what: str, value) -> None:
    """Raise ``ValueError("<key> must be <what>, got <value>")`` unless ``ok``."""
    if not ok:
        raise ValueError(f"{key} must be {what}, got {value!r}")


def finite(*values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)


@dataclass
class Axis:
    """``count`` values from ``low`` to ``high`` (a grid axis of start states)."""

    low: float
    high: float
    count: int

    def __post_init__(self):
        need(self.count >= 1, "count", ">= 1", self.count)
        need(finite(self.low, self.high) and self.low <= self.high, "low", "finite and <= high", self.low)

    def values(self) -> np.ndarray:
        return np.linspace(self.low, self.high, self.count)


@dataclass
class PolicyConfig:
    """The controller: one z-policy per controller input (Fig. 2)."""

    degrees: List[int]
    sigma: float
    mode: str

    def __post_init__(self):
        need(finite(self.sigma) and self.sigma > 0, "sigma", "finite and > 0 (the learners explore with it)",
             self.sigma)
        try:
            self.controller()  # degrees and mode, checked by the library
        except ValueError as err:
            field = "mode" if "mode" in str(err) else "degrees"
            raise ValueError(f"{field} is invalid: {err}") from None

    def controller(self) -> SumController:
        return SumController(tuple(self.degrees), float(self.sigma), self.mode)


def check_inputs(policy: PolicyConfig, n_inputs: int, plant: str) -> None:
    """A policy must have one z-policy per controller input of the plant."""
    need(len(policy.degrees) == n_inputs, "policy.degrees", f"{n_inputs} degrees (one z-policy per controller "
         f"input of the {plant})", policy.degrees)


@dataclass
class ImitateConfig:
    """The teacher-forced fit (eq. 55-58) and its closed-loop check."""

    ridge: float
    horizon: int   # steps of the noise-free closed-loop check of the imitation from the training start

    def __post_init__(self):
        need(finite(self.ridge) and self.ridge >= 0, "ridge", "finite and >= 0", self.ridge)
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)


@dataclass
class TrainConfig:
    """Independent learning runs (seeds 0..runs-1) from one start state."""

    runs: int
    start: List[float]

    def __post_init__(self):
        need(self.runs >= 1, "runs", ">= 1", self.runs)
        need(len(self.start) >= 1 and finite(*self.start), "start", "a non-empty list of finite numbers",
             self.start)


@dataclass
class RunConfig:
    """The top-level keys: what to run and where (see docs/configuration.md)."""

    seed: int
    workers: int
    progress: bool
    exp: str
    variant: Optional[str]
    profile: str
    in_dir: Optional[str]
    out_dir: Optional[str]
    timings: Optional[str]
    resume: bool
    policy_file: Optional[str]
    # name -> registry entry {kind: module, plant} of the experiments with a module (dvc.yaml's foreach; load checks)
    modules: Dict[str, Any]
    # <name>-<learner> -> {experiment, variant, plant} of every learner of those (derived; dvc.yaml's train)
    trained: Dict[str, Any]
    # the same for the experiments of modules with an evaluate section (derived; dvc.yaml's evaluate)
    evaluated: Dict[str, Any]
    # name -> registry entry of the experiments without code of their own (dvc.yaml's foreach; checked by load)
    configured: Dict[str, Any]
    # name -> {model_file} of the configured experiments with a generalise section (derived; dvc.yaml's foreach)
    generalised: Dict[str, Any]
    # name -> {model_file} of the configured experiments with a references section (derived; dvc.yaml's foreach)
    referenced: Dict[str, Any]

    def __post_init__(self):
        need(self.seed >= 0, "seed", "an int >= 0", self.seed)
        need(self.workers >= 1, "workers", "an int >= 1", self.workers)

