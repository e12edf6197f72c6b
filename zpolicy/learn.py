"""One policy-improvement loop for every experiment: rollouts -> scores -> estimator -> step rule.

The loop and its line search are here; what a run records is :mod:`zpolicy.history`, the step
rule and its stability guard :mod:`zpolicy.step_rules`, the seeds split over processes
:func:`zpolicy.parallel.train_parallel`.

Several independent learning experiments (seeds) run in lockstep: every round
puts all exploring trials and one noise-free evaluation episode of every seed
into one plant batch. Each seed has its own random streams, derived from the
root seed and the seed's index (:mod:`zpolicy.streams`, purpose ``"learning"``),
so adding seeds or splitting them over processes never changes a seed's numbers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from . import streams as _streams
from .certify import certify_step
from .controllers import SumController
from .estimators import enac, reinforce
from .history import (
    SKIPPED,
    SKIPPED_DIVERGED,
    SKIPPED_OVERFLOW,
    SKIPPED_UNCERTIFIED,
    Estimate,
    GuardEvent,
    History,
    is_skipped,
)
from .learner_config import LearnerConfig
from .plants.base import Plant
from .rollout import rollout
from .step_rules import propose_step

if TYPE_CHECKING:  # python-control (slow to import) is only named in annotations here
    import control

    from .plants.base import PlantBatch
    from .rollout import Episodes

# LearnerConfig (the settings, validated once), the history records (zpolicy.history) and the step rule
# (zpolicy.step_rules) live in their own modules and are part of this API.
__all__ = ["SKIPPED", "is_skipped", "LearnerConfig", "GuardEvent", "Estimate", "History", "seed_streams",
           "propose_step", "train"]

# trial_starts(rng, n) -> (n, start_dim) start rows (a configured plant's start_states, say)
StartSampler = Callable[[np.random.Generator, int], np.ndarray]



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


def _estimate(cfg: LearnerConfig, dlogpi: np.ndarray, rewards: np.ndarray) -> Estimate:
    if cfg.estimator == "reinforce":
        res_reinforce = reinforce(dlogpi, rewards)
        return Estimate(res_reinforce.gradient, 0.0, float("nan"), -1, float("nan"), "reinforce")
    res = enac(dlogpi, rewards, baseline=cfg.baseline, alpha=cfg.alpha, regulariser=cfg.regulariser)
    return Estimate(res.gradient, res.lam, res.cond, res.rank, res.fisher_quadratic, res.method)


def _summed(cfg: LearnerConfig) -> bool:
    """The estimator needs only psi_n = sum_t dlogpi and R_n (constant-baseline eNAC, REINFORCE)."""
    return cfg.estimator == "reinforce" or cfg.baseline == "constant"


def _robust_estimate(cfg: LearnerConfig, controller: SumController, theta: np.ndarray, ep: Episodes, trials: slice,
                     psi: np.ndarray | None = None) -> tuple[Estimate | str, int]:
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


def _tile(a: ArrayLike, reps: int) -> np.ndarray:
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
        sensor: np.ndarray | None = None
        sensor_parts: list[np.ndarray | None] = []
        for i, st in enumerate(streams):
            noise[i * per_seed : i * per_seed + T] = sigma * st["explore"].standard_normal((T, H, controller.n_noise))
            sensor_parts.append(plant.sample_sensor_noise(st["sensor"], per_seed, H))
        if sensor_parts[0] is not None:
            sensor = np.concatenate(cast("list[np.ndarray]", sensor_parts), axis=0)  # a plant's noise: all or none
        if trial_starts is not None:
            for i, st in enumerate(streams):
                starts[i * per_seed : i * per_seed + T] = _drawn(trial_starts, st["starts"], T, start)
        if cfg.perturb > 0:  # the exploring trials on perturbed plants, the evaluation on the nominal one
            factors = np.ones((S * per_seed, len(perturbable)))
            for i, st in enumerate(streams):
                factors[i * per_seed : i * per_seed + T] += cfg.perturb * st["perturb"].uniform(
                    -1.0, 1.0, (T, len(perturbable)))
            cast(Any, batch).perturb(factors)  # a perturbable plant's batch (checked against plant.perturbable)
        theta_rows = np.repeat(thetas, per_seed, axis=0)
        ep = rollout(batch, controller, theta_rows, starts, H, noise, sensor)
        returns = ep.returns
        steps = ep.alive.sum(axis=1)
        radii = controller.spectral_radius(thetas)
        psi = None
        if k < U and _summed(cfg):
            def trials_of(a: np.ndarray) -> np.ndarray:
                return a.reshape((S, per_seed) + a.shape[1:])[:, :T]

            with np.errstate(over="ignore", invalid="ignore"):  # non-finite sums are excluded below
                psi = controller.score_sums(thetas, trials_of(ep.e), trials_of(ep.noise), trials_of(ep.applied),
                                            trials_of(ep.alive))
        grads: list[Any]  # per seed: its gradient, or None for a skipped update
        quads: list[float]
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
            # cast: search_batch is made above whenever step_rule is "line_search" (and U > 0, since k < U here)
            scales, hist["search_steps"][:, k] = _line_search(plant, controller, cast("PlantBatch", search_batch),
                                                              thetas, grads, quads, start, cfg, streams, trial_starts)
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


def _drawn(trial_starts: StartSampler, rng: np.random.Generator, n: int, start: np.ndarray) -> np.ndarray:
    rows = np.asarray(trial_starts(rng, n), dtype=float)
    if rows.shape != (n,) + start.shape:
        raise ValueError(f"trial_starts returned shape {rows.shape}, expected {(n,) + start.shape} (rows like start)")
    return rows


def _line_search(plant: Plant, controller: SumController, batch: PlantBatch, thetas: np.ndarray,
                 grads: list[Any], quads: list[float], start: np.ndarray, cfg: LearnerConfig,
                 streams: list[dict[str, np.random.Generator]],
                 trial_starts: StartSampler | None = None) -> tuple[np.ndarray, np.ndarray]:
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
    # cast: a plant's sensor noise is all or none (as in train), so no part is None past the first's test
    sensor = None if sensor_parts[0] is None else np.concatenate(cast("list[np.ndarray]", sensor_parts), axis=0)
    starts = _tile(start, S * C * L)
    if trial_starts is not None:
        starts = np.concatenate([_drawn(trial_starts, st["starts"], C * L, start) for st in streams])
    ep = rollout(batch, controller, np.concatenate(rows), starts, H, noise, sensor)
    means = ep.returns.reshape(S, C, L).mean(axis=2)
    best = np.argmax(np.where(np.isfinite(means), means, -np.inf), axis=1)  # argmax would pick a NaN
    return np.asarray(cfg.line_search_scales)[best], ep.alive.sum(axis=1).reshape(S, C * L).sum(axis=1)
