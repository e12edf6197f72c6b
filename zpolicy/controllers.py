"""Controllers built from z-policies: the sum of per-input policies of the paper's Fig. 2.

The learner sees one parameter vector: the concatenation of the z-policies'
thetas, in the order of the controller's inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exploration import check_mode, mean_gradient_output, regressor_rows, score
from .policy import BatchedFilter, ZPolicy, n_params, spectral_radius, theta_to_ba

__all__ = ["SumController", "ControllerRun"]


@dataclass(frozen=True)
class SumController:
    """u = R_1(e_1) + ... + R_k(e_k), each R_i a z-policy of ``degrees[i]`` (Fig. 2).

    Parameters
    ----------
    degrees : tuple of int
        Degree of each z-policy, one per controller input.
    sigma : float
        Standard deviation of the Gaussian exploration (> 0 to learn; 0 runs
        the noise-free policy).
    mode : {"output", "state"}
        How the noise enters, see :mod:`zpolicy.exploration`. ``output``: one
        noise eps on u, every filter runs on its noise-free mean. ``state``: each
        filter i gets its own eps_i and feeds back its applied output
        mu_i + eps_i; u = sum_i (mu_i + eps_i).
    """

    degrees: tuple
    sigma: float
    mode: str = "output"

    def __post_init__(self):
        degrees = tuple(self.degrees)
        if not degrees:
            raise ValueError("degrees must name at least one z-policy")
        for d in degrees:
            n_params(d)  # rejects non-integers and degree < 1 with a message naming degree
        degrees = tuple(int(d) for d in degrees)
        object.__setattr__(self, "degrees", degrees)
        check_mode(self.mode)
        if not (np.isfinite(self.sigma) and self.sigma >= 0):
            raise ValueError(f"sigma must be finite and >= 0, got {self.sigma}")

    @property
    def n_inputs(self) -> int:
        return len(self.degrees)

    @property
    def sizes(self) -> tuple:
        return tuple(2 * d - 1 for d in self.degrees)

    @property
    def n_params(self) -> int:
        return sum(self.sizes)

    @property
    def n_noise(self) -> int:
        """Noise samples per step: 1 in ``output`` mode, one per filter in ``state`` mode."""
        return 1 if self.mode == "output" else self.n_inputs

    def split(self, theta) -> list:
        """Per-filter slices of theta, shape (..., n_params) -> list of (..., size_i)."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1] != self.n_params:
            raise ValueError(f"theta must have {self.n_params} entries on its last axis, got shape {theta.shape}")
        edges = np.cumsum((0,) + self.sizes)
        return [theta[..., edges[i] : edges[i + 1]] for i in range(self.n_inputs)]

    def policies(self, theta) -> list:
        return [ZPolicy(t, d) for t, d in zip(self.split(theta), self.degrees)]

    def spectral_radius(self, theta) -> np.ndarray:
        """Largest pole magnitude over the filters, per row of theta (..., n_params) -> (...)."""
        radii = [spectral_radius(theta_to_ba(t, d)[1]) for t, d in zip(self.split(theta), self.degrees)]
        return np.max(np.stack(radii, axis=0), axis=0)

    def start(self, theta) -> "ControllerRun":
        """Closed-loop state machines for N trials with per-trial theta (N, n_params)."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        return ControllerRun(self, [BatchedFilter(t, d) for t, d in zip(self.split(theta), self.degrees)])

    def scores(self, theta, e, noise, applied=None, alive=None) -> np.ndarray:
        """grad log pi per step of recorded episodes that share one theta.

        Parameters
        ----------
        theta : array_like, shape (n_params,)
        e : array_like, shape (n_trials, horizon, n_inputs)
            Controller inputs as recorded.
        noise : array_like, shape (n_trials, horizon, n_noise)
            Exploration noise as applied (eps, not eps / sigma).
        applied : array_like, shape (n_trials, horizon, n_inputs), optional
            Per-filter applied outputs mu_i + eps_i (``state`` mode only).
        alive : array_like of bool, shape (n_trials, horizon), optional

        Returns
        -------
        ndarray, shape (n_trials, horizon, n_params)
        """
        e = np.asarray(e, dtype=float)
        noise = np.asarray(noise, dtype=float)
        if e.ndim != 3 or e.shape[-1] != self.n_inputs:
            raise ValueError(f"e must be (n_trials, horizon, {self.n_inputs}), got shape {e.shape}")
        if noise.shape != e.shape[:2] + (self.n_noise,):
            raise ValueError(f"noise must be {e.shape[:2] + (self.n_noise,)}, got shape {noise.shape}")
        parts = []
        for i, (t, d) in enumerate(zip(self.split(theta), self.degrees)):
            if self.mode == "output":
                _, dmu = mean_gradient_output(t, d, e[..., i])
                parts.append(score(noise[..., 0], self.sigma, dmu, alive))
            else:
                if applied is None:
                    raise ValueError("state mode needs the applied per-filter outputs")
                dmu = regressor_rows(e[..., i], np.asarray(applied, float)[..., i], d)
                parts.append(score(noise[..., i], self.sigma, dmu, alive))
        return np.concatenate(parts, axis=-1)


class ControllerRun:
    """Running state machines of a :class:`SumController` for N trials."""

    def __init__(self, controller: SumController, filters: list):
        self.controller = controller
        self.filters = filters

    def step(self, e, noise=None):
        """Advance one step.

        Parameters
        ----------
        e : ndarray, shape (N, n_inputs)
        noise : ndarray, shape (N, n_noise), optional
            Exploration noise eps for this step (already scaled by sigma); None is noise-free.

        Returns
        -------
        u : ndarray, shape (N,)
            Applied control (before any actuator limit of the plant).
        applied : ndarray, shape (N, n_inputs)
            Per-filter outputs as fed back (mu_i, or mu_i + eps_i in ``state`` mode).
        """
        mode = self.controller.mode
        outs = []
        u = 0.0
        for i, f in enumerate(self.filters):
            mu = f.output(e[:, i])
            if mode == "state" and noise is not None:
                fed = mu + noise[:, i]
            else:
                fed = mu
            f.advance(e[:, i], fed)
            outs.append(fed)
            u = u + fed
        if mode == "output" and noise is not None:
            u = u + noise[:, 0]
        return u, np.stack(outs, axis=-1)
