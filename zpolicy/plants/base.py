"""The plant protocol that the lockstep rollout engine drives.

A plant is a value (its physical and task parameters) that makes batches: a
:class:`PlantBatch` holds N simulations stepped together by one
``mujoco.batch.Batch``. Per control step the engine asks the batch for the
controller inputs, applies the control and asks for rewards and terminations.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["Plant", "PlantBatch", "StepOutcome"]


class StepOutcome(Protocol):
    """What a batch reports after a control step (all arrays of shape (N,))."""

    reward: np.ndarray  # reward of this step
    done: np.ndarray  # bool: the episode ends with this step
    fill: np.ndarray  # reward counted for every remaining step after ``done``
    failed: np.ndarray  # bool: ended by a failure (subset of done)
    diverged: np.ndarray  # bool: the simulation produced a non-finite or exploding state


class PlantBatch(Protocol):
    n_sims: int
    n_inputs: int

    def reset(self, starts: np.ndarray) -> None:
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
    control_period: float
    n_inputs: int

    def batch(self, n_sims: int, nthread: int = 1) -> PlantBatch:
        """A batch of ``n_sims`` simulations run on ``nthread`` threads."""

    def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int) -> np.ndarray | None:
        """Sensor noise for whole episodes, (n_trials, horizon, n_inputs), or None if noise-free."""


_BAD_STATE_WARNINGS = None


def unstable_mask(sim) -> np.ndarray:
    """Simulations of a ``mujoco.batch.Batch`` that hit MuJoCo's bad-state warnings since reset.

    MuJoCo resets a simulation whose qpos, qvel, qacc or ctrl turn NaN, inf or huge
    and raises the warning counter, so a diverged simulation does not show NaN in its
    state: the counters (and ``status``) are what tell.
    """
    global _BAD_STATE_WARNINGS
    if _BAD_STATE_WARNINGS is None:
        import mujoco

        w = mujoco.mjtWarning
        _BAD_STATE_WARNINGS = [int(w.mjWARN_BADQPOS), int(w.mjWARN_BADQVEL), int(w.mjWARN_BADQACC),
                               int(w.mjWARN_BADCTRL)]
    counts = sim.warning[:, _BAD_STATE_WARNINGS, 0]
    return (counts.sum(axis=1) > 0) | (np.asarray(sim.status) != 0)
