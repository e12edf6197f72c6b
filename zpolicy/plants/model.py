"""Any MuJoCo model as a plant, described by values alone (no Python per plant).

:class:`ModelParams` names the MJCF file (a path, or a file inside an installed package such as
``gymnasium``'s assets), the actuator the controller drives, the controller inputs (joint
positions or velocities, sensor readings, site coordinates, each with its reference), the control
period in physics steps, the action limits, the failure and target rules, the reward and the start
states. :class:`ModelPlant` compiles the model and makes :class:`ModelBatch` es for the lockstep
rollout engine, as the hand-written plants do. The values themselves (:class:`ModelParams` and
its parts) are in :mod:`zpolicy.plants.model_params`.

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
from functools import cached_property
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .base import MujocoBatch, MujocoPlant, Outcome, unstable_mask
from .model_params import (  # the values a plant is described by: part of this module's API
    Bound,
    Input,
    ModelParams,
    Penalty,
    Quantity,
    Reward,
    StartDistribution,
    model_path,
    parse_quantity,
)

if TYPE_CHECKING:
    from collections.abc import Iterable

__all__ = [
    "Bound", "Input", "ModelBatch", "ModelParams", "ModelPlant", "Penalty", "Quantity", "Reward", "StartDistribution",
    "model_path", "parse_quantity",
]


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

    def states_in_target(self, states: ArrayLike) -> np.ndarray:
        """Whether each state row (qpos, or qpos then qvel) lies inside every target bound (all, with none)."""
        states = np.asarray(states, dtype=float)
        if states.ndim == 2 and states.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        states = super().check_starts(states)
        if not self.params.target:
            return np.ones(states.shape[0], dtype=bool)
        batch = self.batch(states.shape[0])
        batch.reset(states)
        if self.needs_positions:
            batch.sim.forward()
        return self.in_target(self.target.read(batch._read()))


def _bounds(bounds: Iterable[Bound]) -> tuple[np.ndarray, np.ndarray]:
    bounds = list(bounds)
    low = np.array([-np.inf if b.low is None else b.low for b in bounds])
    high = np.array([np.inf if b.high is None else b.high for b in bounds])
    return low, high


def _inside(values: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    low, high = bounds
    return np.all((values >= low) & (values <= high), axis=1)


class ModelBatch(MujocoBatch):
    """N simulations of a :class:`ModelPlant`'s model stepped in lockstep."""

    plant: ModelPlant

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
