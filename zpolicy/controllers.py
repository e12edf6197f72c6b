"""Controllers built from z-policies: the sum of per-input policies of the paper's Fig. 2.

The learner sees one parameter vector: the concatenation of the z-policies'
thetas, in the order of the controller's inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from .exploration import check_mode, lagged_score_sums, mean_gradient_output, regressor_rows, score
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

    degrees: tuple[int, ...]
    sigma: float
    mode: str = "output"

    def __post_init__(self) -> None:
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
    def sizes(self) -> tuple[int, ...]:
        return tuple(2 * d - 1 for d in self.degrees)

    @property
    def n_params(self) -> int:
        return sum(self.sizes)

    @property
    def n_noise(self) -> int:
        """Noise samples per step: 1 in ``output`` mode, one per filter in ``state`` mode."""
        return 1 if self.mode == "output" else self.n_inputs

    def split(self, theta: ArrayLike) -> list[np.ndarray]:
        """Per-filter slices of theta, shape (..., n_params) -> list of (..., size_i)."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1] != self.n_params:
            raise ValueError(f"theta must have {self.n_params} entries on its last axis, got shape {theta.shape}")
        edges = np.cumsum((0,) + self.sizes)
        return [theta[..., edges[i] : edges[i + 1]] for i in range(self.n_inputs)]

    def policies(self, theta: ArrayLike) -> list[ZPolicy]:
        return [ZPolicy(t, d) for t, d in zip(self.split(theta), self.degrees)]

    def spectral_radius(self, theta: ArrayLike) -> np.ndarray:
        """Largest pole magnitude over the filters, per row of theta (..., n_params) -> (...)."""
        radii = [spectral_radius(theta_to_ba(t, d)[1]) for t, d in zip(self.split(theta), self.degrees)]
        return np.max(np.stack(radii, axis=0), axis=0)

    def start(self, theta: ArrayLike) -> ControllerRun:
        """Closed-loop state machines for N trials with per-trial theta (N, n_params).

        When every z-policy has the same degree m > 1 the k machines run as one stacked
        machine (:class:`FusedRun`): the same arithmetic per element, a k-th of the calls.
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        filters = [BatchedFilter(t, d) for t, d in zip(self.split(theta), self.degrees)]
        if len(set(self.degrees)) == 1 and self.degrees[0] > 1:
            return FusedRun(self, filters)
        return ControllerRun(self, filters)

    def scores(self, theta: ArrayLike, e: ArrayLike, noise: ArrayLike, applied: ArrayLike | None = None,
               alive: ArrayLike | None = None) -> np.ndarray:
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


    def score_sums(self, thetas: ArrayLike, e: ArrayLike, noise: ArrayLike, applied: ArrayLike | None = None,
                   alive: ArrayLike | None = None) -> np.ndarray:
        """psi_n = sum_t grad log pi of recorded episodes, in groups that share one theta.

        Bit for bit ``scores(thetas[g], e[g], ...).sum(axis=1)`` for every group g, without the
        (n_trials, horizon, n_params) score tensor (:func:`zpolicy.exploration.lagged_score_sums`):
        what the constant-baseline eNAC and REINFORCE need.

        Parameters
        ----------
        thetas : array_like, shape (G, n_params)
        e : array_like, shape (G, n_trials, horizon, n_inputs)
        noise : array_like, shape (G, n_trials, horizon, n_noise)
            Exploration noise as applied; zero on steps not taken (as :func:`zpolicy.rollout.rollout`
            records it).
        applied : array_like, shape (G, n_trials, horizon, n_inputs), optional
            ``state`` mode only.
        alive : array_like of bool, shape (G, n_trials, horizon), optional
            Steps taken (a prefix of each episode); the filters' derivative signals are taken as 0
            after it, which the scores never use.

        Returns
        -------
        ndarray, shape (G, n_trials, n_params)
        """
        from scipy import signal

        thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
        e = np.asarray(e, dtype=float)
        noise = np.asarray(noise, dtype=float)
        G = thetas.shape[0]
        if e.ndim != 4 or e.shape[0] != G or e.shape[-1] != self.n_inputs:
            raise ValueError(f"e must be ({G}, n_trials, horizon, {self.n_inputs}), got shape {e.shape}")
        if noise.shape != e.shape[:3] + (self.n_noise,):
            raise ValueError(f"noise must be {e.shape[:3] + (self.n_noise,)}, got shape {noise.shape}")
        if self.mode == "state" and applied is None:
            raise ValueError("state mode needs the applied per-filter outputs")
        n = e.shape[0] * e.shape[1]
        horizon = e.shape[2]
        # Everything below is time-major, (horizon, n): lfilter runs along axis 0 and the lagged
        # sums reduce over it, with no transposed copy (the arithmetic per element is unchanged).
        live_t = None if alive is None else np.asarray(alive, dtype=bool).reshape(n, horizon).T
        if live_t is not None and live_t.all():
            live_t = None  # where(True, x, 0) is x
        weights = {}
        parts = []
        for i, (thetas_i, d) in enumerate(zip(self.split(thetas), self.degrees)):
            col = 0 if self.mode == "output" else i
            if col not in weights:
                c_t = np.divide(noise[..., col].reshape(n, horizon).T, self.sigma**2, order="C")
                weights[col] = c_t if live_t is None else np.where(live_t, c_t, 0.0)
            if self.mode == "output":
                firsts, seconds = [], []
                for g in range(G):
                    b, a = theta_to_ba(thetas_i[g], d)
                    e_t = e[g, ..., i].T  # (horizon, n_trials)
                    mu = signal.lfilter(b, a, e_t, axis=0)
                    firsts.append(signal.lfilter([1.0], a, e_t, axis=0))
                    seconds.append(signal.lfilter([1.0], a, mu, axis=0))
                first, second = np.concatenate(firsts, axis=1), np.concatenate(seconds, axis=1)
            else:
                first = e[..., i].reshape(n, horizon).T
                second = np.asarray(applied, dtype=float)[..., i].reshape(n, horizon).T
            if live_t is not None:
                first, second = np.where(live_t, first, 0.0), np.where(live_t, second, 0.0)
            # lagged_score_sums takes (n, horizon) arrays: transposed views, made contiguous for free
            parts.append(lagged_score_sums(weights[col].T, (first.T, second.T), d))
        return np.concatenate(parts, axis=-1).reshape(e.shape[0], e.shape[1], self.n_params)


class ControllerRun:
    """Running state machines of a :class:`SumController` for N trials."""

    def __init__(self, controller: SumController, filters: list[BatchedFilter]):
        self.controller = controller
        self.filters = filters

    def step(self, e: np.ndarray, noise: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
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
        u: np.ndarray | float = 0.0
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
        return cast(np.ndarray, u), np.stack(outs, axis=-1)  # every controller has a filter: u is an array


class FusedRun(ControllerRun):
    """:class:`ControllerRun` for k z-policies of one degree m > 1, stepped as one (N, k, m-1) state.

    Each element goes through the operations of :class:`zpolicy.policy.BatchedFilter`, in the
    same order, so the outputs are bit for bit those of the k separate machines.
    """

    def __init__(self, controller: SumController, filters: list[BatchedFilter]):
        super().__init__(controller, filters)
        # delay-major layout (m-1, N, k): every operand of a step is one contiguous block
        b = np.stack([f.b for f in filters], axis=-1)  # (N, m, k)
        a = np.stack([f.a for f in filters], axis=-1)
        self.b0 = np.ascontiguousarray(b[:, 0])  # (N, k)
        self.b_rest = np.ascontiguousarray(b[:, 1:].transpose(1, 0, 2))  # (m-1, N, k)
        self.a_rest = np.ascontiguousarray(a[:, 1:].transpose(1, 0, 2))
        self.state = np.zeros(self.b_rest.shape)
        self._spare, self._product = np.zeros(self.b_rest.shape), np.zeros(self.b_rest.shape)
        self._state_mode = controller.mode == "state"

    def step(self, e: np.ndarray, noise: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        e = np.asarray(e, dtype=float)
        state = self.state
        mu = self.b0 * e
        mu += state[0]
        fed = mu + noise if self._state_mode and noise is not None else mu
        # new = b_rest e - a_rest fed, then += the shifted state: written into the spare buffer
        new, product = self._spare, self._product
        np.multiply(self.b_rest, e, out=new)
        np.multiply(self.a_rest, fed, out=product)
        np.subtract(new, product, out=new)
        new[:-1] += state[1:]
        self.state, self._spare = new, state
        u = 0.0 + fed[:, 0]
        for i in range(1, fed.shape[1]):
            u += fed[:, i]
        if not self._state_mode and noise is not None:
            u += noise[:, 0]
        return u, fed
