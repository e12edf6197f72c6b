"""One policy-improvement loop for every experiment: rollouts -> scores -> estimator -> step rule.

Several independent learning experiments (seeds) run in lockstep: every round
puts all exploring trials and one noise-free evaluation episode of every seed
into one plant batch. Each seed has its own random streams, derived from the
root seed and the seed's index with ``numpy.random.SeedSequence``, so adding
seeds or splitting them over processes never changes a seed's numbers.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
from dataclasses import dataclass

import numpy as np

from .controllers import SumController
from .estimators import BASELINES, REGULARISERS, enac, reinforce
from .rollout import rollout

__all__ = ["LearnerConfig", "seed_streams", "propose_step", "train", "train_parallel", "evaluate"]

STEP_RULES = ("fixed", "line_search")
STEP_SIZES = ("fixed", "kl")
GUARDS = ("off", "shrink", "reject")
ESTIMATORS = ("enac", "reinforce")


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of the improvement loop (every field is a config key, see conf/learner/).

    Attributes
    ----------
    trials_per_update : int
        Exploring trials per update (the paper: ceil(1.5 n)).
    updates : int
        Parameter updates.
    horizon : int
        Control steps per episode.
    estimator : {"enac", "reinforce"}
    baseline : {"constant", "time-variant"}
        eNAC Listing 1 or 2.
    alpha : float
        Regularisation strength (eq. 65); 0 is unregularised.
    regulariser : {"paper", "fixed", "trace", "pinv"}
    step_rule : {"fixed", "line_search"}
        ``fixed``: theta += learning_rate * g. ``line_search``: the paper's three
        gradients: steps ``learning_rate * c * g`` for each c in ``line_search_scales``
        are each tried on ``line_search_trials`` exploring rollouts and the one
        with the best mean return is kept.
    learning_rate : float
    step_size : {"fixed", "kl"}
        ``fixed``: the step is ``learning_rate * g``. ``kl``: the step along the
        natural gradient w has the length that changes the policy by a KL divergence
        of ``learning_rate`` per trial (to second order, 1/2 d^T (F/N) d = learning_rate),
        the usual natural actor-critic step rule; it does not depend on how theta is scaled.
    max_step : float
        Cap on |learning_rate * g| per update (0: no cap); line-search scales apply after it.
    guard : {"off", "shrink", "reject"}
        Stability guard: an update that would put a pole at radius >= 1 - guard_margin
        is halved up to ``guard_halvings`` times (``shrink``) or dropped (``reject``).
    guard_margin : float
    guard_halvings : int
    line_search_scales : tuple of float
    line_search_trials : int
    """

    trials_per_update: int = 29
    updates: int = 200
    horizon: int = 500
    estimator: str = "enac"
    baseline: str = "constant"
    alpha: float = 0.01
    regulariser: str = "paper"
    step_rule: str = "fixed"
    learning_rate: float = 0.005
    step_size: str = "fixed"
    max_step: float = 0.0
    guard: str = "off"
    guard_margin: float = 0.0
    guard_halvings: int = 4
    line_search_scales: tuple = (0.5, 1.0, 2.0)
    line_search_trials: int = 4

    def __post_init__(self):
        def need(ok, name, what):
            if not ok:
                raise ValueError(f"learner.{name} must be {what}, got {getattr(self, name)!r}")

        for name in ("trials_per_update", "updates", "horizon", "guard_halvings", "line_search_trials"):
            value = getattr(self, name)
            need(isinstance(value, (int, np.integer)) and not isinstance(value, bool), name, "an int")
        need(self.trials_per_update >= 2, "trials_per_update", ">= 2")
        need(self.updates >= 0, "updates", ">= 0")
        need(self.horizon >= 1, "horizon", ">= 1")
        need(self.estimator in ESTIMATORS, "estimator", f"one of {ESTIMATORS}")
        need(self.baseline in BASELINES, "baseline", f"one of {BASELINES}")
        need(self.alpha >= 0, "alpha", ">= 0")
        need(self.regulariser in REGULARISERS, "regulariser", f"one of {REGULARISERS}")
        need(self.step_rule in STEP_RULES, "step_rule", f"one of {STEP_RULES}")
        need(self.learning_rate > 0, "learning_rate", "> 0")
        need(self.step_size in STEP_SIZES, "step_size", f"one of {STEP_SIZES}")
        need(not (self.step_size == "kl" and self.estimator != "enac"), "step_size", "'fixed' with reinforce")
        need(self.max_step >= 0, "max_step", ">= 0")
        need(self.guard in GUARDS, "guard", f"one of {GUARDS}")
        need(0 <= self.guard_margin < 1, "guard_margin", "in [0, 1)")
        need(self.guard_halvings >= 0, "guard_halvings", ">= 0")
        need(len(self.line_search_scales) >= 1 and all(c > 0 for c in self.line_search_scales),
             "line_search_scales", "a non-empty list of positive numbers")
        need(self.line_search_trials >= 1, "line_search_trials", ">= 1")
        object.__setattr__(self, "line_search_scales", tuple(float(c) for c in self.line_search_scales))


def seed_streams(root_seed: int, seed_index: int) -> dict:
    """Independent generators of one learning experiment: exploration, sensor, line search."""
    if root_seed is None or seed_index is None:
        raise ValueError("root_seed and seed_index must be given")
    ss = np.random.SeedSequence(int(root_seed), spawn_key=(int(seed_index),))
    explore, sensor, search = ss.spawn(3)
    return {
        "explore": np.random.default_rng(explore),
        "sensor": np.random.default_rng(sensor),
        "search": np.random.default_rng(search),
    }


def propose_step(controller: SumController, theta, gradient, cfg: LearnerConfig, scale: float = 1.0,
                 fisher_quadratic: float = float("nan")):
    """theta + step with the cap and the stability guard applied.

    Returns
    -------
    new_theta : ndarray
    step_norm : float
    guard_event : int
        0 no guard action, 1 the step was shrunk, 2 the step was rejected.
    """
    gradient = np.asarray(gradient, float)
    if cfg.step_size == "kl":
        if not (np.isfinite(fisher_quadratic) and fisher_quadratic > 0):
            step = np.zeros_like(gradient)  # no information in F along w: no step
        else:
            step = np.sqrt(2.0 * cfg.learning_rate / fisher_quadratic) * gradient
    else:
        step = cfg.learning_rate * gradient
    norm = float(np.linalg.norm(step))
    if cfg.max_step > 0 and norm > cfg.max_step:
        step *= cfg.max_step / norm
    step = step * scale  # line-search candidates scale the capped step
    event = 0
    if cfg.guard != "off":
        limit = 1.0 - cfg.guard_margin
        if controller.spectral_radius(theta + step) >= limit:
            event = 2
            if cfg.guard == "shrink":
                for _ in range(cfg.guard_halvings):
                    step = step / 2
                    if controller.spectral_radius(theta + step) < limit:
                        event = 1
                        break
            if event == 2:
                step = np.zeros_like(step)
    return theta + step, float(np.linalg.norm(step)), event


def _estimate(cfg: LearnerConfig, dlogpi, rewards):
    if cfg.estimator == "reinforce":
        res = reinforce(dlogpi, rewards)
        return res.gradient, 0.0, float("nan"), -1, float("nan"), "reinforce"
    res = enac(dlogpi, rewards, baseline=cfg.baseline, alpha=cfg.alpha, regulariser=cfg.regulariser)
    return res.gradient, res.lam, res.cond, res.rank, res.fisher_quadratic, res.method


def _tile(a, reps):
    return np.repeat(np.asarray(a, float)[None], reps, axis=0)


def evaluate(plant, controller: SumController, thetas, starts, horizon: int, nthread: int = 1,
             sensor_noise=None, record_state: bool = False):
    """Noise-free episodes of every (theta, start) pair given row by row, in one batch."""
    thetas = np.atleast_2d(np.asarray(thetas, float))
    batch = plant.batch(thetas.shape[0], nthread=nthread)
    return rollout(batch, controller, thetas, starts, horizon, None, sensor_noise, record_state)


def train(plant, controller: SumController, theta0, start, cfg: LearnerConfig, root_seed: int,
          seed_indices, nthread: int = 1, progress: bool = False, position: int = 0) -> dict:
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

    Returns
    -------
    dict of ndarray
        Keyed by history field, each with leading axis (n_seeds, ...):
        ``theta`` (S, U+1, d), ``trial_reward`` (S, U+1) mean return of the round's
        exploring trials, ``eval_reward`` (S, U+1) noise-free return, ``trial_failures``
        (S, U+1), ``eval_failed`` (S, U+1), ``diverged`` (S, U+1), ``lam``, ``grad_norm``,
        ``cond``, ``rank``, ``step_norm``, ``guard`` (S, U), ``step_scale`` (S, U).
    """
    seed_indices = [int(s) for s in seed_indices]
    if not seed_indices:
        raise ValueError("seed_indices must name at least one learning experiment")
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
        "lam": np.zeros((S, U)),
        "grad_norm": np.zeros((S, U)),
        "cond": np.zeros((S, U)),
        "rank": np.zeros((S, U), int),
        "step_norm": np.zeros((S, U)),
        "guard": np.zeros((S, U), int),
        "step_scale": np.ones((S, U)),
        "method": np.full((S, U), "", dtype="<U12"),
    }
    thetas = _tile(theta0, S)
    rounds = range(U + 1)
    if progress:
        from tqdm.auto import tqdm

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
        theta_rows = np.repeat(thetas, per_seed, axis=0)
        ep = rollout(batch, controller, theta_rows, starts, H, noise, sensor)
        returns = ep.returns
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
            if k == U:
                continue
            dlogpi = controller.scores(thetas[i], ep.e[trials], ep.noise[trials], ep.applied[trials],
                                       ep.alive[trials])
            g, lam, cond, rank, quad, method = _estimate(cfg, dlogpi, ep.rewards[trials])
            hist["method"][i, k] = method
            grads.append(g)
            quads.append(quad)
            hist["lam"][i, k], hist["cond"][i, k], hist["rank"][i, k] = lam, cond, rank
            hist["grad_norm"][i, k] = float(np.linalg.norm(g))
        if k == U:
            break
        scales = np.ones(S)
        if cfg.step_rule == "line_search":
            scales = _line_search(plant, controller, search_batch, thetas, grads, quads, start, cfg, streams)
        for i in range(S):
            new, norm, event = propose_step(controller, thetas[i], grads[i], cfg, scales[i], quads[i])
            hist["step_norm"][i, k], hist["guard"][i, k], hist["step_scale"][i, k] = norm, event, scales[i]
            thetas[i] = new
    hist["seed_index"] = np.asarray(seed_indices)
    return hist


def _line_search(plant, controller, batch, thetas, grads, quads, start, cfg, streams):
    """The paper's "three gradients" step-size rule: best mean return among scaled steps."""
    S, C, L, H = len(streams), len(cfg.line_search_scales), cfg.line_search_trials, cfg.horizon
    rows, noise, sensor_parts = [], np.zeros((S * C * L, H, controller.n_noise)), []
    for i, st in enumerate(streams):
        for j, c in enumerate(cfg.line_search_scales):
            cand, _, _ = propose_step(controller, thetas[i], grads[i], cfg, c, quads[i])
            rows.append(_tile(cand, L))
        block = slice(i * C * L, (i + 1) * C * L)
        noise[block] = controller.sigma * st["search"].standard_normal((C * L, H, controller.n_noise))
        sensor_parts.append(plant.sample_sensor_noise(st["search"], C * L, H))
    sensor = None if sensor_parts[0] is None else np.concatenate(sensor_parts, axis=0)
    ep = rollout(batch, controller, np.concatenate(rows), _tile(start, S * C * L), H, noise, sensor)
    means = ep.returns.reshape(S, C, L).mean(axis=2)
    best = np.argmax(means, axis=1)
    return np.asarray(cfg.line_search_scales)[best]


def _worker(args):
    return train(*args[:-3], nthread=args[-3], progress=args[-2], position=args[-1])


def train_parallel(plant, controller, theta0, start, cfg: LearnerConfig, root_seed: int, seed_indices,
                   workers: int = 2, progress: bool = False) -> dict:
    """:func:`train` with the seeds split over ``workers`` processes (one MuJoCo thread each).

    The result equals a single-process :func:`train` of the same seeds, since every
    seed draws from its own streams.
    """
    seed_indices = [int(s) for s in seed_indices]
    workers = max(1, min(int(workers), len(seed_indices)))
    if workers == 1:
        return train(plant, controller, theta0, start, cfg, root_seed, seed_indices, 1, progress)
    chunks = [list(c) for c in np.array_split(seed_indices, workers) if len(c)]
    ctx = mp.get_context("spawn")
    jobs = [(plant, controller, theta0, start, cfg, root_seed, c, 1, progress, p) for p, c in enumerate(chunks)]
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        parts = list(pool.map(_worker, jobs))
    return {key: np.concatenate([p[key] for p in parts], axis=0) for key in parts[0]}
