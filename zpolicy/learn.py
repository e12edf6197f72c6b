"""One policy-improvement loop for every experiment: rollouts -> scores -> estimator -> step rule.

Several independent learning experiments (seeds) run in lockstep: every round
puts all exploring trials and one noise-free evaluation episode of every seed
into one plant batch. Each seed has its own random streams, derived from the
root seed and the seed's index (:mod:`zpolicy.streams`, purpose ``"learning"``),
so adding seeds or splitting them over processes never changes a seed's numbers.
"""

from __future__ import annotations

import concurrent.futures as cf
import enum
import multiprocessing as mp
import os
import signal  # the standard library's (SIGINT), not scipy.signal
import threading
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from . import streams as _streams
from .certify import certify_step
from .controllers import SumController
from .estimators import enac, reinforce
from .learner_config import LearnerConfig
from .lifeline import watch_parent
from .plants.base import Plant
from .rollout import rollout

if TYPE_CHECKING:  # python-control is slow to import: _worker imports it when it rebuilds a plant_ss
    import control

# LearnerConfig lives in its own module (the settings, validated once) and is part of this API.
__all__ = ["LearnerConfig", "GuardEvent", "Estimate", "History", "seed_streams", "propose_step", "train",
           "train_parallel"]

# History fields recorded per round (U+1 of them); the others are per update (U).
# trial_starts(rng, n) -> (n, start_dim) start rows (a configured plant's start_states, say)
StartSampler = Callable[[np.random.Generator, int], np.ndarray]

_ROUND_FIELDS = ("theta", "trial_reward", "eval_reward", "trial_failures", "eval_failed", "diverged",
                 "spectral_radius", "trial_steps", "eval_steps")

# History.method of an update that was skipped (no step taken), by reason
SKIPPED_DIVERGED = "diverged"  # fewer than two exploring trials stayed finite
SKIPPED_OVERFLOW = "overflow"  # the estimate or the step overflowed (FloatingPointError)
SKIPPED_UNCERTIFIED = "uncertified"  # certify: no halving of the step certified the new policy
SKIPPED = (SKIPPED_DIVERGED, SKIPPED_OVERFLOW, SKIPPED_UNCERTIFIED)


def is_skipped(method: ArrayLike) -> np.ndarray:
    """Which updates were skipped, from ``History.method`` (an array of str)."""
    return np.isin(np.asarray(method), SKIPPED)


class GuardEvent(enum.IntEnum):
    """What the stability guard of :func:`propose_step` did to a step (``History.guard`` holds the values)."""

    NONE = 0  # the step kept its poles inside the margin, or the guard is off
    SHRUNK = 1  # the step was halved until its poles were inside the margin
    REJECTED = 2  # no halving helped (or ``guard="reject"``): the step was dropped


@dataclass(frozen=True)
class Estimate:
    """One update's gradient estimate and its diagnostics (see :class:`zpolicy.estimators.ENACResult`).

    Attributes
    ----------
    gradient : ndarray, shape (n_params,)
    lam : float
        Regularisation weight (0 for REINFORCE).
    cond : float
        Condition number of the unregularised Fisher estimate (NaN for REINFORCE).
    rank : int
        Its numerical rank (-1 for REINFORCE).
    fisher_quadratic : float
        w^T F w / n_trials (NaN for REINFORCE), used by ``step_size="kl"``.
    method : str
        How eNAC solved (``"listing"``, ``"lstsq"``, ``"ridge-lstsq"``) or ``"reinforce"``.
    """

    gradient: np.ndarray
    lam: float
    cond: float
    rank: int
    fisher_quadratic: float
    method: str


@dataclass(frozen=True)
class History:
    """The record of S learning runs (seeds) of U updates each, as :func:`train` returns it.

    Round k = 0 .. U evaluates theta_k; updates k = 0 .. U-1 go from theta_k to theta_(k+1).

    Attributes
    ----------
    theta : ndarray, shape (S, U+1, n_params)
        Parameters of each round.
    trial_reward : ndarray, shape (S, U+1)
        Mean return of the round's exploring trials.
    eval_reward : ndarray, shape (S, U+1)
        Return of the round's noise-free evaluation episode.
    trial_failures : ndarray of int, shape (S, U+1)
        Exploring trials that failed.
    eval_failed : ndarray of bool, shape (S, U+1)
        The evaluation episode failed.
    diverged : ndarray of int, shape (S, U+1)
        Diverged episodes among the round's trials and evaluation.
    spectral_radius : ndarray, shape (S, U+1)
        Largest pole magnitude over the round's z-policies (>= 1: the policy itself is unstable).
    lam, grad_norm, cond : ndarray, shape (S, U)
        Regularisation weight, gradient norm and condition number (see :class:`Estimate`);
        NaN for a skipped update.
    rank : ndarray of int, shape (S, U)
        Numerical rank of F (-1 for REINFORCE and for a skipped update).
    excluded : ndarray of int, shape (S, U)
        Exploring trials left out of the update's estimate: the episode diverged, or its
        scores or rewards are not finite.
    step_norm : ndarray, shape (S, U)
        Length of the step taken, after cap, line-search scale and guard.
    guard : ndarray of int, shape (S, U)
        :class:`GuardEvent` values (0 none, 1 shrunk, 2 rejected).
    step_scale : ndarray, shape (S, U)
        Line-search scale kept (1 without line search).
    trial_steps, eval_steps : ndarray of int, shape (S, U+1)
        Control steps simulated by the round's exploring trials (summed) and by its evaluation
        episode, up to each episode's end: the environment steps a real plant would take.
    search_steps : ndarray of int, shape (S, U)
        Control steps of the update's line-search rollouts (0 without line search).
    certified_scale, certified_rho, certified_disk, certified_unstable : ndarray, shape (S, U)
        With ``certify``: the factor the certificate applied to the step (1 unchanged, 0 none
        certified), and the closed-loop spectral radius, disk margin alpha and unstable share of
        the perturbed copies of the policy kept (NaN without ``certify``; the disk margin NaN also
        when ``disk_min`` is 0, the share without ``certify_perturbation``).
    method : ndarray of str, shape (S, U)
        The estimator's method (see :class:`Estimate`), or why the update was skipped:
        ``"diverged"`` (fewer than two finite exploring trials), ``"overflow"`` (the
        estimate or the step overflowed) or ``"uncertified"`` (``certify``: no halving of the
        step was certified). A skipped update keeps theta.
    seed_index : ndarray of int, shape (S,)
        The run's index in the learning streams (:func:`seed_streams`).
    """

    theta: np.ndarray
    trial_reward: np.ndarray
    eval_reward: np.ndarray
    trial_failures: np.ndarray
    eval_failed: np.ndarray
    diverged: np.ndarray
    spectral_radius: np.ndarray
    lam: np.ndarray
    grad_norm: np.ndarray
    cond: np.ndarray
    rank: np.ndarray
    excluded: np.ndarray
    step_norm: np.ndarray
    guard: np.ndarray
    step_scale: np.ndarray
    method: np.ndarray
    trial_steps: np.ndarray
    eval_steps: np.ndarray
    search_steps: np.ndarray
    certified_scale: np.ndarray
    certified_rho: np.ndarray
    certified_disk: np.ndarray
    certified_unstable: np.ndarray
    seed_index: np.ndarray

    @property
    def n_runs(self) -> int:
        """S, the number of learning runs."""
        return int(self.seed_index.shape[0])

    @property
    def n_updates(self) -> int:
        """U, the number of updates per run."""
        return int(self.lam.shape[1])

    @property
    def skipped(self) -> np.ndarray:
        """(S, U) bool: the update was skipped (see ``method``)."""
        return is_skipped(self.method)

    def arrays(self) -> dict[str, np.ndarray]:
        """Field name -> array, in field order (the order files are written in)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, ArrayLike]) -> History:
        """The history from a mapping of field name -> array (e.g. a loaded ``.npz``).

        Raises
        ------
        ValueError
            If a field is missing, a key is not a field, or the arrays' shapes disagree.
        """
        names = [f.name for f in fields(cls)]
        missing = [n for n in names if n not in arrays]
        unexpected = sorted(str(k) for k in arrays if k not in names)
        if missing:
            raise ValueError(f"arrays lack the history field(s) {missing}")
        if unexpected:
            raise ValueError(f"arrays have unexpected key(s) {unexpected}; the fields are {names}")
        out = {n: np.asarray(arrays[n]) for n in names}
        if out["seed_index"].ndim != 1 or out["theta"].ndim != 3:
            raise ValueError(f"history fields seed_index and theta must be 1-d and 3-d, got shapes "
                             f"{out['seed_index'].shape} and {out['theta'].shape}")
        S, U = out["seed_index"].shape[0], out["theta"].shape[1] - 1
        for n, a in out.items():
            want = (S,) if n == "seed_index" else (S, U + 1) if n in _ROUND_FIELDS else (S, U)
            if a.shape[:2] != want or a.ndim != len(want) + (n == "theta"):
                raise ValueError(f"history field {n} has shape {a.shape}, expected {want}"
                                 f"{' + (n_params,)' if n == 'theta' else ''} for {S} runs of {U} updates")
        return cls(**out)

    @classmethod
    def concatenate(cls, parts: Iterable[History]) -> History:
        """Histories of disjoint runs (same updates) joined along the run axis, in the given order."""
        parts = list(parts)
        if not parts:
            raise ValueError("parts must hold at least one History")
        return cls(**{f.name: np.concatenate([getattr(p, f.name) for p in parts], axis=0) for f in fields(cls)})


def seed_streams(root_seed: int, seed_index: int) -> dict[str, np.random.Generator]:
    """Independent generators of one learning run: ``"explore"``, ``"sensor"``, ``"search"``, ``"starts"``,
    ``"perturb"``, ``"certify"``.

    The six children of ``streams.sequence(root_seed, "learning", seed_index)`` (spawned in that
    order; a child depends on its index only, so the first three are those of the runs before
    ``"starts"`` and the others existed).
    """
    explore, sensor, search, starts, perturb, certify = _streams.sequence(root_seed, "learning", seed_index).spawn(6)
    return {
        "explore": np.random.default_rng(explore),
        "sensor": np.random.default_rng(sensor),
        "search": np.random.default_rng(search),
        "starts": np.random.default_rng(starts),
        "perturb": np.random.default_rng(perturb),
        "certify": np.random.default_rng(certify),
    }


def propose_step(controller: SumController, theta: ArrayLike, gradient: ArrayLike, cfg: LearnerConfig,
                 scale: float = 1.0, fisher_quadratic: float = float("nan")) -> tuple[np.ndarray, float, GuardEvent]:
    """theta + step with the cap and the stability guard applied.

    Returns
    -------
    new_theta : ndarray
    step_norm : float
    guard_event : GuardEvent

    Raises
    ------
    ValueError
        If ``gradient`` is not finite (an estimator's failure must not become a NaN theta).
    FloatingPointError
        If the step overflows (a finite gradient so large that theta + step is not finite).
    """
    gradient = np.asarray(gradient, float)
    if not np.all(np.isfinite(gradient)):
        raise ValueError("the gradient contains NaN or inf; no step can be taken")
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is checked for below
        if cfg.step_size == "kl":
            if not (np.isfinite(fisher_quadratic) and fisher_quadratic > 0):
                step = np.zeros_like(gradient)  # no information in F along w: no step
            else:
                step = np.sqrt(2.0 * cfg.learning_rate / fisher_quadratic) * gradient
        else:
            step = cfg.learning_rate * gradient
        norm = _norm(step)
        if cfg.max_step > 0 and norm > cfg.max_step:
            step *= cfg.max_step / norm
        step = step * scale  # line-search candidates scale the capped step
        new = theta + step
    if not (np.all(np.isfinite(step)) and np.all(np.isfinite(new))):
        raise FloatingPointError(f"the step overflowed (|gradient| = {_norm(gradient):.3g}, "
                                 f"step rule {cfg.step_size!r}, learning rate {cfg.learning_rate:g})")
    event = GuardEvent.NONE
    if cfg.guard != "off":
        limit = 1.0 - cfg.guard_margin
        if controller.spectral_radius(theta + step) >= limit:
            event = GuardEvent.REJECTED
            if cfg.guard == "shrink":
                for _ in range(cfg.guard_halvings):
                    step = step / 2
                    if controller.spectral_radius(theta + step) < limit:
                        event = GuardEvent.SHRUNK
                        break
            if event == GuardEvent.REJECTED:
                step = np.zeros_like(step)
    return theta + step, float(np.linalg.norm(step)), event


def _norm(x: np.ndarray) -> float:
    """|x|, also when |x|^2 overflows although x is finite."""
    with np.errstate(over="ignore"):
        norm = float(np.linalg.norm(x))
    if np.isfinite(norm) or not np.all(np.isfinite(x)):
        return norm
    big = float(np.max(np.abs(x)))
    return big * float(np.linalg.norm(x / big))


def _estimate(cfg: LearnerConfig, dlogpi, rewards) -> Estimate:
    if cfg.estimator == "reinforce":
        res = reinforce(dlogpi, rewards)
        return Estimate(res.gradient, 0.0, float("nan"), -1, float("nan"), "reinforce")
    res = enac(dlogpi, rewards, baseline=cfg.baseline, alpha=cfg.alpha, regulariser=cfg.regulariser)
    return Estimate(res.gradient, res.lam, res.cond, res.rank, res.fisher_quadratic, res.method)


def _summed(cfg: LearnerConfig) -> bool:
    """The estimator needs only psi_n = sum_t dlogpi and R_n (constant-baseline eNAC, REINFORCE)."""
    return cfg.estimator == "reinforce" or cfg.baseline == "constant"


def _robust_estimate(cfg: LearnerConfig, controller, theta, ep, trials, psi=None):
    """The update's estimate from the exploring trials that stayed finite.

    ``psi`` (n_trials, n_params), when given, is the trials' summed scores
    (:meth:`SumController.score_sums`, for an estimator that needs no more, see
    :func:`_summed`): the estimator then gets one-step "episodes" (psi_n, R_n), which gives
    bit for bit the estimate from the full score tensor without forming it.

    Returns ``(estimate, n_excluded)``; the estimate is the skip reason (a str) when fewer than
    two trials are usable or the estimator overflowed. A diverged episode (non-finite control
    or simulation), or one whose scores or rewards are not finite, is left out: its record
    says nothing reliable about the gradient.
    """
    rewards = ep.rewards[trials]
    if psi is None:
        with np.errstate(over="ignore", invalid="ignore"):  # checked just below
            dlogpi = controller.scores(theta, ep.e[trials], ep.noise[trials], ep.applied[trials],
                                       ep.alive[trials])
    else:
        dlogpi, rewards = psi[:, None, :], rewards.sum(axis=1)[:, None]
    usable = ~ep.diverged[trials] & np.isfinite(dlogpi).all(axis=(1, 2)) & np.isfinite(rewards).all(axis=1)
    n_usable = int(usable.sum())
    excluded = usable.size - n_usable
    if n_usable < 2:
        return SKIPPED_DIVERGED, excluded
    if excluded:
        dlogpi, rewards = dlogpi[usable], rewards[usable]
    try:
        return _estimate(cfg, dlogpi, rewards), excluded
    except FloatingPointError:
        return SKIPPED_OVERFLOW, excluded


def _tile(a, reps):
    return np.repeat(np.asarray(a, float)[None], reps, axis=0)


def train(plant: Plant, controller: SumController, theta0: ArrayLike, start: ArrayLike, cfg: LearnerConfig,
          root_seed: int, seed_indices: Iterable[int], nthread: int = 1, progress: bool = False,
          position: int = 0, trial_starts: StartSampler | None = None,
          plant_ss: control.StateSpace | None = None) -> History:
    """Run independent learning experiments in lockstep.

    Parameters
    ----------
    plant : Plant
    controller : SumController
    theta0 : array_like, shape (n_params,)
        Initial parameters (the imitation).
    start : array_like
        The training start state (one row in the plant's layout).
    cfg : LearnerConfig
    root_seed : int
    seed_indices : sequence of int
        Which learning experiments to run; each has its own streams.
    nthread : int
        Threads of the MuJoCo batch.
    progress : bool
        Show a progress bar.
    position : int
        Line of the progress bar (one per worker process).
    trial_starts : callable, optional
        ``trial_starts(rng, n) -> (n, len(start))`` start rows (e.g. a configured plant's
        ``start_states``), needed by ``cfg.trial_starts="distribution"``: each round's exploring
        trials and line-search rollouts then start from rows drawn from the run's ``"starts"``
        stream; the evaluation episode stays at ``start``. With ``"point"`` it is not used.
    plant_ss : control.StateSpace, optional
        The plant's linearisation (:func:`zpolicy.analysis.linearise_plant`), needed by
        ``cfg.certify`` (:func:`zpolicy.certify.certify_step`).

    Returns
    -------
    History
        One row per entry of ``seed_indices``, in that order.
    """
    seed_indices = [int(s) for s in seed_indices]
    if not seed_indices:
        raise ValueError("seed_indices must name at least one learning experiment")
    if cfg.certify and plant_ss is None:
        raise ValueError("certify needs the plant's linearisation (plant_ss); this plant has none")
    if cfg.trial_starts == "distribution" and trial_starts is None:
        raise ValueError("trial_starts='distribution' needs a start distribution (trial_starts); this plant has none")
    if cfg.trial_starts == "point":
        trial_starts = None
    perturbable = tuple(getattr(plant, "perturbable", ()))
    if cfg.perturb > 0 and not perturbable:
        raise ValueError("perturb > 0 needs a plant with perturbable physical parameters; this plant has none")
    if not controller.sigma > 0:
        raise ValueError(f"policy sigma must be > 0 to explore and learn, got {controller.sigma}")
    S, T, H, U = len(seed_indices), cfg.trials_per_update, cfg.horizon, cfg.updates
    d = controller.n_params
    theta0 = np.asarray(theta0, float)
    if theta0.shape != (d,):
        raise ValueError(f"theta0 must have {d} entries for this controller, got shape {theta0.shape}")
    streams = [seed_streams(root_seed, s) for s in seed_indices]
    start = np.asarray(start, float)
    per_seed = T + 1  # T exploring trials and one noise-free evaluation episode
    batch = plant.batch(S * per_seed, nthread=nthread)
    starts = _tile(start, S * per_seed)
    n_scales = len(cfg.line_search_scales)
    search_batch = None
    if cfg.step_rule == "line_search" and U > 0:
        search_batch = plant.batch(S * n_scales * cfg.line_search_trials, nthread=nthread)

    hist = {
        "theta": np.zeros((S, U + 1, d)),
        "trial_reward": np.zeros((S, U + 1)),
        "eval_reward": np.zeros((S, U + 1)),
        "trial_failures": np.zeros((S, U + 1), int),
        "eval_failed": np.zeros((S, U + 1), bool),
        "diverged": np.zeros((S, U + 1), int),
        "spectral_radius": np.zeros((S, U + 1)),
        "lam": np.zeros((S, U)),
        "grad_norm": np.zeros((S, U)),
        "cond": np.zeros((S, U)),
        "rank": np.zeros((S, U), int),
        "excluded": np.zeros((S, U), int),
        "step_norm": np.zeros((S, U)),
        "guard": np.zeros((S, U), int),
        "step_scale": np.ones((S, U)),
        "method": np.full((S, U), "", dtype="<U12"),
        "trial_steps": np.zeros((S, U + 1), int),
        "eval_steps": np.zeros((S, U + 1), int),
        "search_steps": np.zeros((S, U), int),
        "certified_scale": np.full((S, U), np.nan),
        "certified_rho": np.full((S, U), np.nan),
        "certified_disk": np.full((S, U), np.nan),
        "certified_unstable": np.full((S, U), np.nan),
    }
    # the sampled certificate's perturbations: fixed per run, so every update is held to the same test
    certify_z = [st["certify"].standard_normal((cfg.certify_draws, d)) if cfg.certify and cfg.certify_perturbation > 0
                 else None for st in streams]
    thetas = _tile(theta0, S)
    rounds = range(U + 1)
    if progress:
        try:
            from tqdm.auto import tqdm
        except ImportError as err:  # an optional dependency of the library: zpolicy[progress]
            raise ImportError("progress=True needs tqdm (pip install 'zpolicy[progress]' or tqdm)") from err

        rounds = tqdm(rounds, desc=f"train seeds {seed_indices[0]}..{seed_indices[-1]}", position=position,
                      leave=True, dynamic_ncols=True)
    sigma = controller.sigma
    for k in rounds:
        noise = np.zeros((S * per_seed, H, controller.n_noise))
        sensor = None
        sensor_parts = []
        for i, st in enumerate(streams):
            noise[i * per_seed : i * per_seed + T] = sigma * st["explore"].standard_normal((T, H, controller.n_noise))
            sensor_parts.append(plant.sample_sensor_noise(st["sensor"], per_seed, H))
        if sensor_parts[0] is not None:
            sensor = np.concatenate(sensor_parts, axis=0)
        if trial_starts is not None:
            for i, st in enumerate(streams):
                starts[i * per_seed : i * per_seed + T] = _drawn(trial_starts, st["starts"], T, start)
        if cfg.perturb > 0:  # the exploring trials on perturbed plants, the evaluation on the nominal one
            factors = np.ones((S * per_seed, len(perturbable)))
            for i, st in enumerate(streams):
                factors[i * per_seed : i * per_seed + T] += cfg.perturb * st["perturb"].uniform(
                    -1.0, 1.0, (T, len(perturbable)))
            batch.perturb(factors)
        theta_rows = np.repeat(thetas, per_seed, axis=0)
        ep = rollout(batch, controller, theta_rows, starts, H, noise, sensor)
        returns = ep.returns
        steps = ep.alive.sum(axis=1)
        radii = controller.spectral_radius(thetas)
        psi = None
        if k < U and _summed(cfg):
            def trials_of(a):
                return a.reshape((S, per_seed) + a.shape[1:])[:, :T]

            with np.errstate(over="ignore", invalid="ignore"):  # non-finite sums are excluded below
                psi = controller.score_sums(thetas, trials_of(ep.e), trials_of(ep.noise), trials_of(ep.applied),
                                            trials_of(ep.alive))
        grads, quads = [], []
        for i in range(S):
            trials = slice(i * per_seed, i * per_seed + T)
            ev = i * per_seed + T
            hist["theta"][i, k] = thetas[i]
            hist["trial_reward"][i, k] = returns[trials].mean()
            hist["eval_reward"][i, k] = returns[ev]
            hist["trial_failures"][i, k] = int(ep.failed[trials].sum())
            hist["eval_failed"][i, k] = bool(ep.failed[ev])
            hist["diverged"][i, k] = int(ep.diverged[i * per_seed : (i + 1) * per_seed].sum())
            hist["spectral_radius"][i, k] = radii[i]
            hist["trial_steps"][i, k] = int(steps[trials].sum())
            hist["eval_steps"][i, k] = int(steps[ev])
            if k == U:
                continue
            est, excluded = _robust_estimate(cfg, controller, thetas[i], ep, trials, None if psi is None else psi[i])
            hist["excluded"][i, k] = excluded
            if isinstance(est, str):  # skipped: the reason
                hist["method"][i, k] = est
                hist["lam"][i, k] = hist["cond"][i, k] = hist["grad_norm"][i, k] = np.nan
                hist["rank"][i, k] = -1
                grads.append(None)
                quads.append(np.nan)
                continue
            hist["method"][i, k] = est.method
            grads.append(est.gradient)
            quads.append(est.fisher_quadratic)
            hist["lam"][i, k], hist["cond"][i, k], hist["rank"][i, k] = est.lam, est.cond, est.rank
            hist["grad_norm"][i, k] = float(np.linalg.norm(est.gradient))
        if k == U:
            break
        scales = np.ones(S)
        if cfg.step_rule == "line_search":
            scales, hist["search_steps"][:, k] = _line_search(plant, controller, search_batch, thetas, grads, quads,
                                                              start, cfg, streams, trial_starts)
        for i in range(S):
            if grads[i] is None:
                continue  # skipped: theta stays, step 0
            try:
                new, norm, event = propose_step(controller, thetas[i], grads[i], cfg, scales[i], quads[i])
            except FloatingPointError:
                hist["method"][i, k] = SKIPPED_OVERFLOW
                continue
            if cfg.certify:
                kept = certify_step(plant_ss, controller, thetas[i], new, cfg, certify_z[i])
                hist["certified_scale"][i, k], hist["certified_rho"][i, k] = kept.scale, kept.rho
                hist["certified_disk"][i, k], hist["certified_unstable"][i, k] = kept.disk, kept.unstable
                if not kept.ok:
                    hist["method"][i, k] = SKIPPED_UNCERTIFIED
                    continue
                new, norm = kept.theta, norm * kept.scale
            hist["step_norm"][i, k], hist["guard"][i, k], hist["step_scale"][i, k] = norm, event, scales[i]
            thetas[i] = new
    hist["seed_index"] = np.asarray(seed_indices)
    return History(**hist)


def _drawn(trial_starts, rng, n: int, start: np.ndarray) -> np.ndarray:
    rows = np.asarray(trial_starts(rng, n), dtype=float)
    if rows.shape != (n,) + start.shape:
        raise ValueError(f"trial_starts returned shape {rows.shape}, expected {(n,) + start.shape} (rows like start)")
    return rows


def _line_search(plant, controller, batch, thetas, grads, quads, start, cfg, streams, trial_starts=None):
    """The paper's "three gradients" step-size rule: best mean return among scaled steps.

    Returns the scale kept per run, (S,), and the control steps its rollouts simulated per run, (S,).
    """
    S, C, L, H = len(streams), len(cfg.line_search_scales), cfg.line_search_trials, cfg.horizon
    rows, noise, sensor_parts = [], np.zeros((S * C * L, H, controller.n_noise)), []
    for i, st in enumerate(streams):
        for _j, c in enumerate(cfg.line_search_scales):
            cand = thetas[i]
            if grads[i] is not None:  # a skipped update's candidates all stay at theta
                try:
                    cand, _, _ = propose_step(controller, thetas[i], grads[i], cfg, c, quads[i])
                except FloatingPointError:
                    pass
            rows.append(_tile(cand, L))
        block = slice(i * C * L, (i + 1) * C * L)
        noise[block] = controller.sigma * st["search"].standard_normal((C * L, H, controller.n_noise))
        sensor_parts.append(plant.sample_sensor_noise(st["search"], C * L, H))
    sensor = None if sensor_parts[0] is None else np.concatenate(sensor_parts, axis=0)
    starts = _tile(start, S * C * L)
    if trial_starts is not None:
        starts = np.concatenate([_drawn(trial_starts, st["starts"], C * L, start) for st in streams])
    ep = rollout(batch, controller, np.concatenate(rows), starts, H, noise, sensor)
    means = ep.returns.reshape(S, C, L).mean(axis=2)
    best = np.argmax(np.where(np.isfinite(means), means, -np.inf), axis=1)  # argmax would pick a NaN
    return np.asarray(cfg.line_search_scales)[best], ep.alive.sum(axis=1).reshape(S, C * L).sum(axis=1)


def _worker(args):
    ss = args[-4]
    if ss is not None:  # python-control's StateSpace does not pickle: its matrices travel
        import control

        ss = control.ss(*ss)
    return train(*args[:-5], trial_starts=args[-5], plant_ss=ss, nthread=args[-3], progress=args[-2],
                 position=args[-1])


def _start_worker(parent: int) -> None:
    """A training worker ignores Ctrl-C (its parent ends it) and ends with its parent (:func:`watch_parent`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch_parent(parent)


def train_parallel(plant: Plant, controller: SumController, theta0: ArrayLike, start: ArrayLike,
                   cfg: LearnerConfig, root_seed: int, seed_indices: Iterable[int], workers: int = 2,
                   progress: bool = False, trial_starts: StartSampler | None = None,
                   plant_ss: control.StateSpace | None = None) -> History:
    """:func:`train` with the seeds split over ``workers`` processes (one MuJoCo thread each).

    The result equals a single-process :func:`train` of the same seeds, since every
    seed draws from its own streams.

    The workers ignore SIGINT: a Ctrl-C (sent by the terminal to the whole process group)
    interrupts this process only, which then terminates the workers and raises
    ``KeyboardInterrupt``, so that the caller reports it once and no worker prints a traceback.
    Any other error in a worker also ends the others at once and is raised here.
    """
    seed_indices = [int(s) for s in seed_indices]
    workers = max(1, min(int(workers), len(seed_indices)))
    if workers == 1:
        return train(plant, controller, theta0, start, cfg, root_seed, seed_indices, 1, progress,
                     trial_starts=trial_starts, plant_ss=plant_ss)
    chunks = [list(c) for c in np.array_split(seed_indices, workers) if len(c)]
    ctx = mp.get_context("spawn")
    ss = None if plant_ss is None else (plant_ss.A, plant_ss.B, plant_ss.C, plant_ss.D, plant_ss.dt)
    jobs = [(plant, controller, theta0, start, cfg, root_seed, c, trial_starts, ss, 1, progress, p)
            for p, c in enumerate(chunks)]
    # the workers end with this process (a killed stage leaves no orphan that keeps training)
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_start_worker,
                                  initargs=(os.getpid(),))
    try:
        # map starts the workers now; started while SIGINT is ignored, they ignore it from their first
        # instruction (an ignored signal stays ignored across exec), before their initializer runs
        # (signal.signal works in the main thread only, and a handler not set from Python, None, could not
        # be put back: then the initializer alone makes the workers ignore it)
        previous = signal.getsignal(signal.SIGINT)
        ignore = previous is not None and threading.current_thread() is threading.main_thread()
        if ignore:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            results = pool.map(_worker, jobs)
        finally:
            if ignore:
                signal.signal(signal.SIGINT, previous)
        parts = list(results)
    except BaseException:
        # interrupted, or a worker failed: end the other workers now rather than wait for their training
        # (the executor has no public call for it before Python 3.14's terminate_workers)
        for process in list((pool._processes or {}).values()):
            process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return History.concatenate(parts)
