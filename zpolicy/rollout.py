"""The lockstep closed-loop engine: N trials of a controller on a plant batch, one step at a time.

All trials advance together (one ``mujoco.batch.Batch`` call per control step,
one vectorised z-policy state-machine update), finished episodes are masked,
and the engine records what the estimators need. :func:`evaluate` runs
noise-free episodes on a batch it makes for them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .controllers import SumController
from .plants.base import Plant, PlantBatch

__all__ = ["Episodes", "rollout", "evaluate"]


@dataclass(frozen=True)
class Episodes:
    """Recorded episodes of N trials.

    Attributes
    ----------
    e : ndarray, shape (N, H, n_inputs)
        Controller inputs (0 after the episode ended).
    noise : ndarray, shape (N, H, n_noise)
        Exploration noise applied (0 after the end).
    applied : ndarray, shape (N, H, n_inputs)
        Per-filter outputs as fed back.
    u : ndarray, shape (N, H)
        Control before the actuator limit.
    rewards : ndarray, shape (N, H)
        Per-step reward; after an episode ended the plant's ``fill`` value.
    alive : ndarray of bool, shape (N, H)
        The trial took an action at step t.
    end_step : ndarray of int, shape (N,)
        Index of the step that ended the episode, H if it ran to the horizon.
    failed, diverged : ndarray of bool, shape (N,)
    final_state : ndarray, shape (N, n_state)
        Plant state at the end of the episode.
    """

    e: np.ndarray
    noise: np.ndarray
    applied: np.ndarray
    u: np.ndarray
    rewards: np.ndarray
    alive: np.ndarray
    end_step: np.ndarray
    failed: np.ndarray
    diverged: np.ndarray
    final_state: np.ndarray
    extra: dict

    @property
    def returns(self) -> np.ndarray:
        return self.rewards.sum(axis=1)


def rollout(batch: PlantBatch, controller: SumController, theta: ArrayLike, starts: ArrayLike, horizon: int,
            noise: ArrayLike | None = None, sensor_noise: ArrayLike | None = None,
            record_state: bool = False) -> Episodes:
    """Run N closed-loop episodes in lockstep.

    Parameters
    ----------
    batch : PlantBatch
        N simulations (see :mod:`zpolicy.plants.base`).
    controller : SumController
    theta : array_like, shape (N, n_params)
        Parameters of each trial.
    starts : array_like, shape (N, ...)
        Start state of each trial, in the plant's layout.
    horizon : int
        Control steps H.
    noise : array_like, shape (N, H, n_noise), optional
        Exploration noise eps (already scaled by sigma); None runs noise-free.
    sensor_noise : array_like, shape (N, H, n_inputs), optional
    record_state : bool
        Also record the plant state at every step in ``extra["states"]`` (N, H+1, n_state).

    Returns
    -------
    Episodes
    """
    n = batch.n_sims
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (n, controller.n_params):
        raise ValueError(f"theta must be ({n}, {controller.n_params}), got shape {theta.shape}")
    if int(horizon) != horizon or horizon < 1:
        raise ValueError(f"horizon must be an int >= 1, got {horizon}")
    horizon = int(horizon)
    k = controller.n_inputs
    if noise is not None:
        noise = np.asarray(noise, dtype=float)
        if noise.shape != (n, horizon, controller.n_noise):
            raise ValueError(f"noise must be ({n}, {horizon}, {controller.n_noise}), got shape {noise.shape}")
    if sensor_noise is not None:
        sensor_noise = np.asarray(sensor_noise, dtype=float)
    if sensor_noise is not None and sensor_noise.shape != (n, horizon, k):
        raise ValueError(f"sensor_noise must be ({n}, {horizon}, {k}), got shape {sensor_noise.shape}")

    batch.reset(starts)
    run = controller.start(theta)
    # Time-major records (one contiguous row per step), returned as (N, H, ...) views.
    e_rec = np.zeros((horizon, n, k))
    applied_rec = np.zeros((horizon, n, k))
    u_rec = np.zeros((horizon, n))
    rewards = np.zeros((horizon, n))
    alive = np.zeros((horizon, n), dtype=bool)
    noise_t = None if noise is None else np.ascontiguousarray(noise.transpose(1, 0, 2))
    sensor_t = None if sensor_noise is None else np.ascontiguousarray(sensor_noise.transpose(1, 0, 2))
    active = np.ones(n, dtype=bool)
    end_step = np.full(n, horizon)
    failed = np.zeros(n, dtype=bool)
    diverged = np.zeros(n, dtype=bool)
    fill = np.zeros(n)
    final_state = np.zeros_like(batch.state())
    states = np.zeros((n, horizon + 1, final_state.shape[1])) if record_state else None
    if record_state:
        assert states is not None  # made above when record_state
        states[:, 0] = batch.state()
    all_active = True  # no episode has ended
    any_diverged = False
    with np.errstate(over="ignore", invalid="ignore"):  # an unstable filter may overflow: caught below
        for t in range(horizon):
            e = batch.controller_inputs(None if sensor_t is None else sensor_t[t])
            u, applied = run.step(e, None if noise_t is None else noise_t[t])
            acting = active
            if not np.isfinite(u).all():
                # An unstable policy blew up: a diverged failure at this step. No NaN is applied, and
                # the step counts as not taken (alive False, inputs and outputs recorded as 0), so the
                # episode's record stays finite.
                bad_u = ~np.isfinite(u)
                newly = bad_u & active
                diverged |= newly
                any_diverged = True
                u = np.where(bad_u, 0.0, u)
                acting = active & ~newly
                e = np.where(acting[:, None], e, 0.0)
                applied = np.where(acting[:, None] & np.isfinite(applied), applied, 0.0)
            if not all_active:
                u = np.where(active, u, 0.0)
                e = np.where(active[:, None], e, 0.0)
                applied = np.where(active[:, None], applied, 0.0)
            e_rec[t] = e
            applied_rec[t] = applied
            u_rec[t] = u
            alive[t] = acting
            batch.apply(u)
            out = batch.outcome()
            if record_state:
                assert states is not None  # made above when record_state
                states[:, t + 1] = batch.state()
            if all_active and not any_diverged:
                rewards[t] = out.reward
                ended = out.done
            else:
                rewards[t] = np.where(active, np.where(diverged & active, out.fill, out.reward), fill)
                ended = active & (out.done | diverged)
            if ended.any():
                end_step[ended] = t
                failed |= ended & (out.failed | diverged)
                diverged |= ended & out.diverged
                fill = np.where(ended, out.fill, fill)
                final_state[ended] = batch.state()[ended]
                active = active & ~ended
                all_active = False
                if not active.any():
                    rewards[t + 1 :] = fill[None, :]
                    break
    if active.any():
        final_state[active] = batch.state()[active]
    alive = alive.T
    if noise is None:
        noise_rec = np.zeros((n, horizon, controller.n_noise))
    else:
        noise_rec = noise * alive[..., None]
    extra = {"states": states} if record_state else {}
    # rewards in trial-major memory: a return sums a contiguous row (numpy's pairwise order, as ever)
    return Episodes(e_rec.transpose(1, 0, 2), noise_rec, applied_rec.transpose(1, 0, 2), u_rec.T,
                    np.ascontiguousarray(rewards.T), alive, end_step, failed, diverged, final_state, extra)


def evaluate(plant: Plant, controller: SumController, thetas: ArrayLike, starts: ArrayLike, horizon: int,
             nthread: int = 1, sensor_noise: ArrayLike | None = None, record_state: bool = False) -> Episodes:
    """Noise-free episodes (no exploration) of every (theta, start) pair given row by row, in one batch.

    Parameters
    ----------
    plant : Plant
        Makes the batch of N = ``len(thetas)`` simulations.
    controller : SumController
    thetas : array_like, shape (N, n_params) or (n_params,)
        One row per episode; a single vector is one episode.
    starts : array_like, shape (N, ...)
        Start state of each episode, in the plant's layout.
    horizon : int
    nthread : int
        Threads of the MuJoCo batch.
    sensor_noise : array_like, shape (N, horizon, n_inputs), optional
    record_state : bool
        See :func:`rollout`.

    Returns
    -------
    Episodes
    """
    thetas = np.atleast_2d(np.asarray(thetas, float))
    batch = plant.batch(thetas.shape[0], nthread=nthread)
    return rollout(batch, controller, thetas, starts, horizon, None, sensor_noise, record_state)
