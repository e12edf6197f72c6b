"""The plant protocol that the lockstep rollout engine drives, and the MuJoCo code every plant shares.

A plant is a value (its physical and task parameters) that makes batches: a
:class:`PlantBatch` holds N simulations stepped together by one
``mujoco.batch.Batch``. Per control step the engine asks the batch for the
controller inputs, applies the control and asks for rewards and terminations.
:class:`MujocoPlant` and :class:`MujocoBatch` implement the plant-independent
part of that protocol; :func:`check_params` the usual parameter checks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

if TYPE_CHECKING:  # mujoco is imported where it is used; the annotations only name it
    import mujoco
    import mujoco.batch
    from numpy.typing import ArrayLike

__all__ = ["Plant", "PlantBatch", "StepOutcome", "Outcome", "MujocoPlant", "MujocoBatch", "check_params",
           "unstable_mask"]


class StepOutcome(Protocol):
    """What a batch reports after a control step (all arrays of shape (N,))."""

    # read-only members (properties), so that a NamedTuple such as :class:`Outcome` is one
    @property
    def reward(self) -> np.ndarray: ...  # reward of this step
    @property
    def done(self) -> np.ndarray: ...  # bool: the episode ends with this step
    @property
    def fill(self) -> np.ndarray: ...  # reward counted for every remaining step after ``done``
    @property
    def failed(self) -> np.ndarray: ...  # bool: ended by a failure (subset of done)
    @property
    def diverged(self) -> np.ndarray: ...  # bool: the simulation produced a non-finite or exploding state


class Outcome(NamedTuple):
    """A control step's outcome, arrays of shape (N,): the :class:`StepOutcome` the MuJoCo plants return."""

    reward: np.ndarray
    done: np.ndarray
    fill: np.ndarray
    failed: np.ndarray
    diverged: np.ndarray


class PlantBatch(Protocol):
    n_sims: int
    n_inputs: int

    def reset(self, starts: ArrayLike) -> None:
        """Put simulation i in start state ``starts[i]`` (plant-specific layout)."""

    def controller_inputs(self, sensor_noise: np.ndarray | None) -> np.ndarray:
        """Controller inputs e = w - y, shape (N, n_inputs), with the given sensor noise."""

    def apply(self, u: np.ndarray) -> None:
        """Apply control u (N,) for one control period and advance the physics."""

    def outcome(self) -> StepOutcome:
        """Reward and termination of the step just taken."""

    def state(self) -> np.ndarray:
        """Physical state of every simulation, (N, n_state)."""


class Plant(Protocol):
    # read-only members: a MuJoCo plant derives both from its parameters (properties or class constants)
    @property
    def control_period(self) -> float: ...
    @property
    def n_inputs(self) -> int: ...
    # physical parameters whose batch's ``perturb(factors)`` scales them per simulation (robust trials,
    # LearnerConfig.perturb); a plant without it cannot be perturbed
    perturbable: tuple[str, ...]

    def batch(self, n_sims: int, nthread: int = 1) -> PlantBatch:
        """A batch of ``n_sims`` simulations run on ``nthread`` threads."""

    def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int) -> np.ndarray | None:
        """Sensor noise for whole episodes, (n_trials, horizon, n_inputs), or None if noise-free."""


@dataclass(frozen=True)
class UniformStarts:
    """A start distribution: rows uniform over the box ``[low, high]`` (a learner's ``trial_starts``).

    ``UniformStarts(low, high)(rng, n)`` is ``rng.uniform(low, high, (n, len(low)))``.
    """

    low: tuple
    high: tuple

    def __post_init__(self) -> None:
        low, high = np.asarray(self.low, float), np.asarray(self.high, float)
        if low.ndim != 1 or low.shape != high.shape or not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))) \
                or np.any(low > high):
            raise ValueError(f"low and high must be finite rows of one length with low <= high, got {self.low}, "
                             f"{self.high}")

    def __call__(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(np.asarray(self.low, float), np.asarray(self.high, float), (n, len(self.low)))


_BAD_STATE_WARNINGS = None


def unstable_mask(sim: mujoco.batch.Batch) -> np.ndarray:
    """Simulations of a ``mujoco.batch.Batch`` that hit MuJoCo's bad-state warnings since reset.

    MuJoCo resets a simulation whose qpos, qvel, qacc or ctrl turn NaN, inf or huge
    and raises the warning counter, so a diverged simulation does not show NaN in its
    state: the counters (and ``status``) are what tell.
    """
    global _BAD_STATE_WARNINGS
    if _BAD_STATE_WARNINGS is None:
        import mujoco

        w = mujoco.mjtWarning
        codes = sorted(int(c) for c in (w.mjWARN_BADQPOS, w.mjWARN_BADQVEL, w.mjWARN_BADQACC, w.mjWARN_BADCTRL))
        # a slice (a view, no copy, on every control step) when the four codes are adjacent
        _BAD_STATE_WARNINGS = slice(codes[0], codes[-1] + 1) if codes == list(range(codes[0], codes[-1] + 1)) \
            else codes
    warning, status = np.asarray(sim.warning), np.asarray(sim.status)
    if not (np.count_nonzero(warning) or np.count_nonzero(status)):  # the usual case: no warning of any kind
        return np.zeros(status.shape[0], dtype=bool)
    return warning[:, _BAD_STATE_WARNINGS, 0].any(axis=1) | (status != 0)


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def check_params(params: Any, label: str, *, positive: Sequence[str] = (), nonnegative: Sequence[str] = (),
                 integers: Sequence[str] = ()) -> None:
    """The checks every plant's parameter dataclass repeats.

    Every field must be a real number (not a bool) and finite; the fields named in
    ``positive`` must be > 0, those in ``nonnegative`` >= 0, those in ``integers``
    integral and >= 1.

    Parameters
    ----------
    params : dataclass instance
    label : str
        Names the plant in the messages, e.g. ``"cart-pole"``.
    positive, nonnegative, integers : sequence of str
        Field names.

    Raises
    ------
    ValueError
        ``"<label> parameter <field> must be ..., got <value>"`` for the first failed check.
    """
    for f in fields(params):
        v = getattr(params, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"{label} parameter {f.name} must be a number, got {v!r}")
        if not np.isfinite(v):
            raise ValueError(f"{label} parameter {f.name} must be finite, got {v}")
    for names, ok, what in ((positive, lambda v: v > 0, "> 0"), (nonnegative, lambda v: v >= 0, ">= 0"),
                            (integers, lambda v: int(v) == v and v >= 1, "an int >= 1")):
        for name in names:
            if not ok(getattr(params, name)):
                raise ValueError(f"{label} parameter {name} must be {what}, got {getattr(params, name)}")


class MujocoPlant:
    """Base of the MuJoCo plants: a value (its parameters) that compiles a model and makes batches.

    A subclass sets ``params_class`` (a frozen dataclass with a ``control_period``
    field), ``batch_class`` (a :class:`MujocoBatch` subclass), ``n_inputs`` and the
    hook ``build_model(params) -> mujoco.MjModel``.

    Parameters
    ----------
    params : params_class, optional
        Default: ``params_class()``.

    Attributes
    ----------
    params : params_class
    model : mujoco.MjModel
        ``build_model(params)``.
    """

    params_class: type
    batch_class: type
    params: Any  # a params_class instance
    perturbable: tuple = ()  # see Plant
    if TYPE_CHECKING:  # declarations for type checkers: a subclass sets n_inputs (a class constant or a property)
        @property
        def n_inputs(self) -> int: ...
        def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int) -> np.ndarray | None: ...

    def __init__(self, params: Any = None):
        if params is None:
            params = self.params_class()
        if not isinstance(params, self.params_class):
            raise TypeError(f"params must be a {self.params_class.__name__} or None, got {type(params).__name__}")
        self.params = params
        self.model = self.build_model(params)

    @staticmethod
    def build_model(params: Any) -> mujoco.MjModel:
        """Compile the plant's MJCF with ``params`` written into it."""
        raise NotImplementedError

    def __reduce__(self) -> tuple[type[MujocoPlant], tuple[Any]]:
        # MjModel does not pickle; rebuilding it from the parameters lets plants go to worker processes.
        return (type(self), (self.params,))

    @property
    def control_period(self) -> float:
        """Seconds between control steps."""
        return self.params.control_period

    def batch(self, n_sims: int, nthread: int = 1) -> MujocoBatch:
        """A ``batch_class`` of ``n_sims`` simulations stepped on ``nthread`` threads."""
        return self.batch_class(self, n_sims, nthread)

    def check_starts(self, starts: Any) -> np.ndarray:
        """``starts`` as floats, if they are start states an episode of the task may begin from.

        The checks of the batch's ``reset`` (layout, finite values, a plant's own refusals), and those
        a plant adds here for starts its ``reset`` accepts on purpose (a cart-pole batch can be put
        beyond its failure limits, to test the failure rule; an episode cannot start there).

        Parameters
        ----------
        starts : array_like, shape (n, start_dim)
            One start state per row, in the plant's layout.

        Raises
        ------
        ValueError
            Naming the offending start and what was expected.
        """
        starts = np.asarray(starts, dtype=float)
        self.batch(starts.shape[0] if starts.ndim == 2 and starts.shape[0] >= 1 else 1).reset(starts)
        return starts


class MujocoBatch:
    """Base of the plant batches: N simulations of ``plant.model`` in one ``mujoco.batch.Batch``.

    Parameters
    ----------
    plant : MujocoPlant
    n_sims : int
        Simulations, >= 1.
    nthread : int
        Threads of the MuJoCo batch.

    Attributes
    ----------
    plant, params, n_sims
    sim : mujoco.batch.Batch
    qpos, qvel, ctrl : ndarray, shapes (n_sims, nq), (n_sims, nv), (n_sims, nu)
        Views bound to the simulations' state and controls (writes go to MuJoCo).
    physics : ndarray or None
        (n_sims, nq + nv) view of qpos then qvel, one block of each state row (None if MuJoCo's
        layout ever stops keeping them adjacent).
    """

    n_inputs: int
    params: Any  # plant.params
    if TYPE_CHECKING:  # what every subclass implements (the PlantBatch protocol); declared for type checkers only
        def reset(self, starts: ArrayLike) -> None: ...
        def controller_inputs(self, sensor_noise: np.ndarray | None) -> np.ndarray: ...
        def apply(self, u: np.ndarray) -> None: ...
        def outcome(self) -> StepOutcome: ...

    def __init__(self, plant: MujocoPlant, n_sims: int, nthread: int = 1):
        from mujoco import batch as mjbatch

        if not _is_int(n_sims) or n_sims < 1:
            raise ValueError(f"n_sims must be an int >= 1, got {n_sims!r}")
        self.plant = plant
        self.params = plant.params
        self.n_sims = int(n_sims)
        self.sim = mjbatch.Batch(plant.model, self.n_sims, nthread=nthread)
        self.qpos = self.sim.bind("qpos")
        self.qvel = self.sim.bind("qvel")
        self.ctrl = self.sim.bind("ctrl")
        self.physics = _physics_view(self.sim, self.qpos, self.qvel)

    def state(self) -> np.ndarray:
        """Physical state (N, nq + nv): qpos then qvel."""
        if self.physics is not None:
            return np.array(self.physics)
        return np.concatenate([self.qpos, self.qvel], axis=1)


def _physics_view(sim: mujoco.batch.Batch, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray | None:
    """(N, nq + nv) view of qpos then qvel in the state rows, or None if they are not adjacent.

    MuJoCo's state rows hold the mjtState components in the order of its bits (time, qpos,
    qvel, ...), so one view covers both and a check of the whole physical state reads it once.
    """
    import mujoco

    nq, nv = qpos.shape[1], qvel.shape[1]
    start = mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_TIME)
    view = sim.state[:, start : start + nq + nv]
    same = view.shape[1] == nq + nv and view[:, :nq].__array_interface__ == qpos.__array_interface__ \
        and view[:, nq:].__array_interface__ == qvel.__array_interface__
    return view if same else None
