"""Any MuJoCo model as a plant, described by values alone (no Python per plant).

:class:`ModelParams` names the MJCF file (a path, or a file inside an installed package such as
``gymnasium``'s assets), the actuator the controller drives, the controller inputs (joint
positions or velocities, sensor readings, site coordinates, each with its reference), the control
period in physics steps, the action limits, the failure and target rules, the reward and the start
states. :class:`ModelPlant` compiles the model and makes :class:`ModelBatch` es for the lockstep
rollout engine, as the hand-written plants do.

A *quantity* is one number read off a simulation, written ``"<kind>:<name>[:<component>]"``:

* ``qpos:<joint>`` / ``qvel:<joint>``: a hinge or slide joint's position or velocity;
* ``sensor:<sensor>[:<i>]``: component i (default 0) of a sensor's reading;
* ``site:<site>:<x|y|z>``: a site's world coordinate.

Rewards, per control step (``reward.form``):

* ``"target"``: the paper's eq. 67, 0 while every ``target`` bound holds, else -1; a failure ends
  the episode and counts -1 for every remaining step;
* ``"alive"`` (Gymnasium's form): ``reward.alive`` on a step that does not fail, minus
  ``sum weight * (quantity - reference)^2`` over ``reward.penalties``; a failure ends the episode
  and the remaining steps count 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Dict, List, NamedTuple, Optional

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .base import MujocoBatch, MujocoPlant, Outcome, unstable_mask

__all__ = [
    "Bound", "Input", "ModelBatch", "ModelParams", "ModelPlant", "Penalty", "Quantity", "Reward", "StartDistribution",
    "model_path", "parse_quantity",
]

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


def _finite(*values) -> bool:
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

    def __post_init__(self):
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

    def __post_init__(self):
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

    def __post_init__(self):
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

    def __post_init__(self):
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

    def __post_init__(self):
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

    ``"gymnasium:envs/mujoco/assets/inverted_pendulum.xml"`` is read with
    :mod:`importlib.resources` from the installed package.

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
            root = resources.files(package)
        except ModuleNotFoundError:
            raise ValueError(f"model {spec!r}: package {package!r} is not installed") from None
        path = Path(str(root.joinpath(inside)))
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

    def __post_init__(self):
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


class _Reader:
    """Reads one kind of quantity for every simulation of a batch as an (N, k) array."""

    def __init__(self, model: mujoco.MjModel, specs: list[str], what: str):
        self.columns = []  # (field, column)
        for spec in specs:
            q = parse_quantity(spec, what)
            self.columns.append(_column(model, q, f"{what} {spec!r}"))

    def read(self, fields: dict) -> np.ndarray:
        return np.stack([fields[f][:, c] for f, c in self.columns], axis=1) if self.columns else \
            np.zeros((next(iter(fields.values())).shape[0], 0))


def _column(model: mujoco.MjModel, q: Quantity, what: str) -> tuple[str, int]:
    """The MjData field and the column of a flattened (N, size) binding that hold quantity ``q``."""
    kinds = {"qpos": mujoco.mjtObj.mjOBJ_JOINT, "qvel": mujoco.mjtObj.mjOBJ_JOINT,
             "sensor": mujoco.mjtObj.mjOBJ_SENSOR, "site": mujoco.mjtObj.mjOBJ_SITE}
    i = mujoco.mj_name2id(model, kinds[q.kind], q.name)
    if i < 0:
        element = "joint" if q.kind in ("qpos", "qvel") else q.kind
        raise ValueError(f"{what}: the model has no {element} named {q.name!r}")
    if q.kind in ("qpos", "qvel"):
        hinge, slide = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)
        if int(model.jnt_type[i]) not in (hinge, slide):
            raise ValueError(f"{what}: joint {q.name!r} is not a hinge or a slide (one coordinate)")
        return ("qpos", int(model.jnt_qposadr[i])) if q.kind == "qpos" else ("qvel", int(model.jnt_dofadr[i]))
    if q.kind == "sensor":
        if q.component >= model.sensor_dim[i]:
            raise ValueError(f"{what}: sensor {q.name!r} has {model.sensor_dim[i]} components")
        return "sensordata", int(model.sensor_adr[i]) + q.component
    return "site_xpos", 3 * i + q.component


class ModelPlant(MujocoPlant):
    """A plant from :class:`ModelParams`: any MuJoCo model, its task given by values.

    Start states are rows (qpos) of nq values or (qpos, qvel) of nq + nv values.

    Parameters
    ----------
    params : ModelParams
    """

    params_class = ModelParams

    def __init__(self, params: ModelParams):
        if not isinstance(params, ModelParams):
            raise TypeError(f"params must be a ModelParams, got {type(params).__name__}")
        super().__init__(params)
        m = self.model
        self.actuator_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, params.actuator)
        if self.actuator_id < 0:
            names = [m.actuator(i).name for i in range(m.nu)]
            raise ValueError(f"actuator: the model has no actuator named {params.actuator!r}; it has "
                             f"{', '.join(map(repr, names)) or 'none'}")
        if params.ctrl_limits is not None:
            self.ctrl_limits = (float(params.ctrl_limits[0]), float(params.ctrl_limits[1]))
        elif m.actuator_ctrllimited[self.actuator_id]:
            low, high = m.actuator_ctrlrange[self.actuator_id]
            self.ctrl_limits = (float(low), float(high))
        else:
            self.ctrl_limits = (-math.inf, math.inf)
        # every quantity resolved once: a name the model lacks is an error here, not at the first step
        self.inputs = _Reader(m, [i.quantity for i in params.inputs.values()], "inputs")
        self.references = np.array([i.reference for i in params.inputs.values()])
        self.noise = np.array([i.noise for i in params.inputs.values()])
        self.failure = _Reader(m, [b.quantity for b in params.failure.values()], "failure")
        self.target = _Reader(m, [b.quantity for b in params.target.values()], "target")
        self.penalties = _Reader(m, [p.quantity for p in params.reward.penalties.values()], "reward.penalties")
        self.failure_bounds = _bounds(params.failure.values())
        self.target_bounds = _bounds(params.target.values())
        self.penalty_weights = np.array([p.weight for p in params.reward.penalties.values()])
        self.penalty_refs = np.array([p.reference for p in params.reward.penalties.values()])
        self.fields = sorted({f for r in (self.inputs, self.failure, self.target, self.penalties)
                              for f, _ in r.columns})
        params.start.centre(m)  # the start point's sizes, checked before any batch

    @staticmethod
    def build_model(params: ModelParams) -> mujoco.MjModel:
        """Compile the MJCF that ``params.model`` names, as it is (no value of it changed)."""
        path = model_path(params.model)
        try:
            return mujoco.MjModel.from_xml_path(str(path))
        except ValueError as err:  # MuJoCo's parse and compile errors
            raise ValueError(f"model {params.model!r}: {str(err).strip().splitlines()[0]}") from None

    @property
    def n_inputs(self) -> int:
        return len(self.params.inputs)

    @property
    def control_period(self) -> float:
        """Seconds between control steps: ``substeps`` x the model's timestep."""
        return float(self.model.opt.timestep) * self.params.substeps

    @cached_property
    def needs_positions(self) -> bool:
        """Whether a quantity is a derived field (sensor, site), recomputed after each step."""
        return any(f in ("sensordata", "site_xpos") for f in self.fields)

    def batch(self, n_sims: int, nthread: int = 1) -> ModelBatch:
        return ModelBatch(self, n_sims, nthread)

    def start_states(self, rng: np.random.Generator | None, n: int) -> np.ndarray:
        """``n`` start rows from ``params.start`` (``rng`` needed when it draws)."""
        if self.params.start.random and rng is None:
            raise ValueError("start states are drawn: pass a random generator")
        return self.params.start.sample(self.model, rng, n)

    def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int) -> np.ndarray | None:
        if not np.any(self.noise):
            return None
        return rng.standard_normal((n_trials, horizon, self.n_inputs)) * self.noise

    def check_starts(self, starts: ArrayLike) -> np.ndarray:
        """``starts`` as floats, if each row is a state (qpos, or qpos then qvel) inside the failure rule.

        Raises
        ------
        ValueError
            For a malformed row, or naming the first start and failure bound it breaks.
        """
        starts = super().check_starts(starts)
        batch = self.batch(starts.shape[0])
        batch.reset(starts)
        if self.needs_positions:
            batch.sim.forward()
        values = self.failure.read(batch._read())
        low, high = self.failure_bounds
        for i in range(starts.shape[0]):
            for j, (name, bound) in enumerate(self.params.failure.items()):
                if not low[j] <= values[i, j] <= high[j]:
                    raise ValueError(f"start {starts[i].tolist()} breaks the failure rule {name}: {bound.quantity} = "
                                     f"{values[i, j]:.6g} is outside [{bound.low}, {bound.high}]")
        return starts

    def in_target(self, values: np.ndarray) -> np.ndarray:
        """Rows of target quantities (N, k) inside every target bound."""
        return _inside(values, self.target_bounds)


def _bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    bounds = list(bounds)
    low = np.array([-np.inf if b.low is None else b.low for b in bounds])
    high = np.array([np.inf if b.high is None else b.high for b in bounds])
    return low, high


def _inside(values: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    low, high = bounds
    return np.all((values >= low) & (values <= high), axis=1)


class ModelBatch(MujocoBatch):
    """N simulations of a :class:`ModelPlant`'s model stepped in lockstep."""

    def __init__(self, plant: ModelPlant, n_sims: int, nthread: int = 1):
        super().__init__(plant, n_sims, nthread)
        self.n_inputs = plant.n_inputs
        self._fields = {f: (self.qpos if f == "qpos" else self.qvel if f == "qvel" else self.sim.bind(f))
                        for f in plant.fields}
        self._fill = np.full(self.n_sims, -1.0 if plant.params.reward.form == "target" else 0.0)
        self._fill.flags.writeable = False

    def _read(self) -> dict:
        # site_xpos is (N, nsite, 3): its flattened rows index as 3 * site + axis
        return {f: (v.reshape(v.shape[0], -1) if v.ndim > 2 else v) for f, v in self._fields.items()}

    def reset(self, starts: ArrayLike) -> None:
        m = self.plant.model
        starts = np.asarray(starts, dtype=float)
        if starts.ndim != 2 or starts.shape[0] != self.n_sims or starts.shape[1] not in (m.nq, m.nq + m.nv):
            raise ValueError(f"starts must be ({self.n_sims}, {m.nq}) rows (qpos) or ({self.n_sims}, {m.nq + m.nv}) "
                             f"rows (qpos, qvel), got shape {starts.shape}")
        if not np.all(np.isfinite(starts)):
            raise ValueError("starts contain NaN or inf")
        self.sim.reset()
        self.qpos[:] = starts[:, : m.nq]
        self.qvel[:] = starts[:, m.nq :] if starts.shape[1] == m.nq + m.nv else 0.0
        self.ctrl[:] = 0.0
        if self.plant.needs_positions:
            self.sim.forward()

    def controller_inputs(self, sensor_noise: np.ndarray | None = None) -> np.ndarray:
        y = self.plant.inputs.read(self._read())
        if sensor_noise is not None:
            y = y + sensor_noise
        return self.plant.references - y

    def apply(self, u: ArrayLike) -> None:
        low, high = self.plant.ctrl_limits
        self.ctrl[:, self.plant.actuator_id] = np.clip(u, low, high)
        if self.plant.needs_positions:
            self.sim.step(nstep=self.plant.params.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
        else:
            self.sim.step(nstep=self.plant.params.substeps)

    def outcome(self) -> Outcome:
        plant = self.plant
        values = self._read()
        diverged = unstable_mask(self.sim)
        state = self.physics if self.physics is not None else np.concatenate([self.qpos, self.qvel], axis=1)
        if not math.isfinite(state.sum()):
            diverged = diverged | ~np.isfinite(state).all(axis=1)
        failed = diverged | ~_inside(plant.failure.read(values), plant.failure_bounds) \
            if plant.failure.columns else diverged.copy()
        if plant.params.reward.form == "target":
            reward = np.where(plant.in_target(plant.target.read(values)) & ~failed, 0.0, -1.0)
        else:
            reward = np.where(failed, 0.0, plant.params.reward.alive)
            if plant.penalties.columns:
                dev = plant.penalties.read(values) - plant.penalty_refs
                reward = reward - (dev**2) @ plant.penalty_weights
            reward = np.where(diverged, 0.0, reward)
        return Outcome(reward, failed, self._fill, failed, diverged)

    def target_values(self) -> np.ndarray:
        """The target quantities of every simulation now, (N, k)."""
        return self.plant.target.read(self._read())
