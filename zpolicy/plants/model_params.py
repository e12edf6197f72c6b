"""The values that describe a configured plant (:class:`ModelParams`), each checked where it is made.

A quantity, the inputs, the failure and target bounds, the reward, the start distribution and
the model file; :class:`zpolicy.plants.model.ModelPlant` compiles them against the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
import importlib.util
from pathlib import Path
from typing import Dict, List, NamedTuple, Optional

import mujoco
import numpy as np

__all__ = ["Bound", "Input", "ModelParams", "Penalty", "Quantity", "Reward", "StartDistribution", "model_path",
           "parse_quantity"]

KINDS = ("qpos", "qvel", "sensor", "site")
AXES = {"x": 0, "y": 1, "z": 2}
REWARD_FORMS = ("target", "alive")
NOISE_KINDS = ("none", "uniform", "normal")


class Quantity(NamedTuple):
    """A parsed quantity: its kind, the element's name and the component."""

    kind: str
    name: str
    component: int


def parse_quantity(spec: str, what: str = "quantity") -> Quantity:
    """``"qpos:hinge"``, ``"sensor:accel:2"`` or ``"site:tip:z"`` as a :class:`Quantity`.

    Raises
    ------
    ValueError
        ``<what> must be "<kind>:<name>[:<component>]" ...`` for a malformed spec.
    """
    parts = spec.split(":") if isinstance(spec, str) else []
    usage = (f'{what} must be "<kind>:<name>[:<component>]" with kind one of {", ".join(KINDS)} '
             f'(e.g. "qpos:hinge", "site:tip:z"), got {spec!r}')
    if len(parts) not in (2, 3) or parts[0] not in KINDS or not parts[1]:
        raise ValueError(usage)
    kind, name = parts[0], parts[1]
    if kind in ("qpos", "qvel"):
        if len(parts) == 3:
            raise ValueError(f"{what}: a joint's {kind} has one component, got {spec!r}")
        return Quantity(kind, name, 0)
    if kind == "site":
        if len(parts) != 3 or parts[2] not in AXES:
            raise ValueError(f"{what}: a site quantity is site:<name>:<x|y|z>, got {spec!r}")
        return Quantity(kind, name, AXES[parts[2]])
    component = parts[2] if len(parts) == 3 else "0"
    if not component.isdigit():
        raise ValueError(f"{what}: a sensor's component is an int >= 0, got {spec!r}")
    return Quantity(kind, name, int(component))


def _finite(*values: object) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)


@dataclass(frozen=True)
class Input:
    """One controller input e = reference - quantity (what one z-policy sees).

    Attributes
    ----------
    quantity : str
        See :func:`parse_quantity`.
    reference : float
        The set point w.
    noise : float
        Standard deviation of Gaussian sensor noise on the quantity (0: none).
    """

    quantity: str
    reference: float = 0.0
    noise: float = 0.0

    def __post_init__(self) -> None:
        parse_quantity(self.quantity, "quantity")
        if not _finite(self.reference):
            raise ValueError(f"reference must be a finite number, got {self.reference!r}")
        if not (_finite(self.noise) and self.noise >= 0):
            raise ValueError(f"noise must be a finite number >= 0, got {self.noise!r}")


@dataclass(frozen=True)
class Bound:
    """The interval a quantity must stay in (``low``/``high`` None: unbounded on that side)."""

    quantity: str
    low: Optional[float] = None
    high: Optional[float] = None

    def __post_init__(self) -> None:
        parse_quantity(self.quantity, "quantity")
        for name in ("low", "high"):
            v = getattr(self, name)
            if v is not None and not _finite(v):
                raise ValueError(f"{name} must be a finite number or null, got {v!r}")
        if self.low is None and self.high is None:
            raise ValueError("low and high are both null: the bound holds always")
        if self.low is not None and self.high is not None and not self.low < self.high:
            raise ValueError(f"low must be < high, got low={self.low}, high={self.high}")


@dataclass(frozen=True)
class Penalty:
    """A quadratic reward term ``weight * (quantity - reference)^2`` (subtracted)."""

    quantity: str
    weight: float
    reference: float = 0.0

    def __post_init__(self) -> None:
        parse_quantity(self.quantity, "quantity")
        if not (_finite(self.weight) and self.weight >= 0):
            raise ValueError(f"weight must be a finite number >= 0, got {self.weight!r}")
        if not _finite(self.reference):
            raise ValueError(f"reference must be a finite number, got {self.reference!r}")


@dataclass(frozen=True)
class Reward:
    """The reward per control step (see the module docstring).

    Attributes
    ----------
    form : str
        ``"target"`` (eq. 67) or ``"alive"`` (Gymnasium's form).
    alive : float
        ``"alive"``: the reward of a step that does not fail.
    penalties : dict of str to Penalty
        ``"alive"``: the quadratic terms subtracted every step.
    """

    form: str = "target"
    alive: float = 1.0
    penalties: Dict[str, Penalty] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.form not in REWARD_FORMS:
            raise ValueError(f"form must be one of {', '.join(REWARD_FORMS)}, got {self.form!r}")
        if not _finite(self.alive):
            raise ValueError(f"alive must be a finite number, got {self.alive!r}")
        if self.form == "target" and self.penalties:
            raise ValueError('penalties apply to form "alive" only; the target form is eq. 67')


@dataclass(frozen=True)
class StartDistribution:
    """Start states: a point (qpos, qvel) and, optionally, Gymnasium-style reset noise around it.

    Attributes
    ----------
    qpos, qvel : list of float or None
        The point (nq and nv values); None is the model's ``qpos0`` / zero velocity.
    qpos_noise, qvel_noise : str
        ``"none"``, ``"uniform"`` (U(-scale, scale) per coordinate) or ``"normal"`` (scale x N(0, 1)).
    qpos_scale, qvel_scale : float
        The noises' scales (>= 0).
    """

    qpos: Optional[List[float]] = None
    qvel: Optional[List[float]] = None
    qpos_noise: str = "none"
    qvel_noise: str = "none"
    qpos_scale: float = 0.0
    qvel_scale: float = 0.0

    def __post_init__(self) -> None:
        for name in ("qpos", "qvel"):
            v = getattr(self, name)
            if v is not None and not (len(v) >= 1 and _finite(*v)):
                raise ValueError(f"{name} must be a non-empty list of finite numbers or null, got {v!r}")
            kind = getattr(self, f"{name}_noise")
            if kind not in NOISE_KINDS:
                raise ValueError(f"{name}_noise must be one of {', '.join(NOISE_KINDS)}, got {kind!r}")
            scale = getattr(self, f"{name}_scale")
            if not (_finite(scale) and scale >= 0):
                raise ValueError(f"{name}_scale must be a finite number >= 0, got {scale!r}")

    @property
    def random(self) -> bool:
        """Whether the starts are drawn (any noise with a positive scale)."""
        return any(getattr(self, f"{n}_noise") != "none" and getattr(self, f"{n}_scale") > 0 for n in ("qpos", "qvel"))

    def centre(self, model: mujoco.MjModel) -> np.ndarray:
        """The point as one state row (qpos then qvel), checked against ``model``'s sizes."""
        qpos = np.array(model.qpos0 if self.qpos is None else self.qpos, dtype=float)
        qvel = np.zeros(model.nv) if self.qvel is None else np.array(self.qvel, dtype=float)
        if qpos.shape != (model.nq,):
            raise ValueError(f"start.qpos has {qpos.size} values, the model has nq = {model.nq}")
        if qvel.shape != (model.nv,):
            raise ValueError(f"start.qvel has {qvel.size} values, the model has nv = {model.nv}")
        return np.concatenate([qpos, qvel])

    def sample(self, model: mujoco.MjModel, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` start rows (n, nq + nv): qpos noise drawn first, then qvel noise, per row (Gymnasium's order)."""
        centre = self.centre(model)
        rows = np.tile(centre, (int(n), 1))
        if not self.random:
            return rows
        for i in range(int(n)):
            for part, sl in (("qpos", slice(0, model.nq)), ("qvel", slice(model.nq, None))):
                kind, scale = getattr(self, f"{part}_noise"), getattr(self, f"{part}_scale")
                size = rows[i, sl].size
                if kind == "uniform":
                    rows[i, sl] += rng.uniform(low=-scale, high=scale, size=size)
                elif kind == "normal":
                    rows[i, sl] += scale * rng.standard_normal(size)
        return rows


def model_path(spec: str) -> Path:
    """The MJCF file ``spec`` names: a path, or ``"<package>:<file inside it>"``.

    ``"gymnasium:envs/mujoco/assets/inverted_pendulum.xml"`` is the file inside the installed package,
    found by :func:`importlib.util.find_spec` without importing the package (gymnasium's import alone
    takes 70 ms, and every stage that types a configured experiment asks).

    Raises
    ------
    ValueError
        If the package is not installed or the file does not exist.
    """
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"model must be a file path or '<package>:<file>', got {spec!r}")
    package, sep, inside = spec.partition(":")
    if sep and "/" not in package and "\\" not in package and len(package) > 1:
        try:
            found = importlib.util.find_spec(package)
        except (ImportError, ValueError):  # a dotted name whose parent is missing, a malformed name
            found = None
        folders = [Path(p) for p in (found.submodule_search_locations or [])] if found is not None else []
        if not folders and found is not None and found.has_location and found.origin:  # a module: its folder
            folders = [Path(found.origin).parent]
        if not folders:
            raise ValueError(f"model {spec!r}: package {package!r} is not installed")
        # a namespace package spans several folders: the first that holds the file
        path = next((f / inside for f in folders if (f / inside).is_file()), folders[0] / inside)
    else:
        path = Path(spec)
    if not path.is_file():
        raise ValueError(f"model {spec!r}: no such file {path}")
    return path


@dataclass(frozen=True)
class ModelParams:
    """A MuJoCo model and the task on it.

    Attributes
    ----------
    model : str
        The MJCF file, see :func:`model_path`.
    actuator : str
        The actuator the controller's output drives (the others stay at 0).
    inputs : dict of str to Input
        The controller inputs in order, one z-policy each.
    substeps : int
        Physics steps per control step; the control period is ``substeps`` x the model's timestep.
    ctrl_limits : list of 2 floats or None
        Action limits [low, high]; None takes the actuator's ``ctrlrange`` (unlimited if it has none).
    failure : dict of str to Bound
        A step after which any bound is broken fails (and ends) the episode.
    target : dict of str to Bound
        The target region (every bound holds); the reward of form "target" and the success rule read it.
    reward : Reward
    start : StartDistribution
        The training and evaluation starts (a point, or Gymnasium-style noise around it).
    """

    model: str
    actuator: str
    inputs: Dict[str, Input]
    substeps: int = 1
    ctrl_limits: Optional[List[float]] = None
    failure: Dict[str, Bound] = field(default_factory=dict)
    target: Dict[str, Bound] = field(default_factory=dict)
    reward: Reward = field(default_factory=Reward)
    start: StartDistribution = field(default_factory=StartDistribution)

    def __post_init__(self) -> None:
        if not self.inputs:
            raise ValueError("inputs must name at least one controller input")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"substeps must be an int >= 1, got {self.substeps!r}")
        if self.ctrl_limits is not None:
            lim = list(self.ctrl_limits)
            if len(lim) != 2 or not _finite(*lim) or not lim[0] < 0 < lim[1]:
                raise ValueError(f"ctrl_limits must be [low, high] with low < 0 < high, got {self.ctrl_limits!r}")
        if self.reward.form == "target" and not self.target:
            raise ValueError('reward.form "target" needs a target region: target is empty')
