"""The settings of the policy-improvement loop of :mod:`zpolicy.learn`, checked once when made."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .estimators import BASELINES, REGULARISERS

__all__ = ["LearnerConfig", "STEP_RULES", "STEP_SIZES", "GUARDS", "ESTIMATORS", "TRIAL_STARTS"]

STEP_RULES = ("fixed", "line_search")
STEP_SIZES = ("fixed", "kl")
GUARDS = ("off", "shrink", "reject")
ESTIMATORS = ("enac", "reinforce")
TRIAL_STARTS = ("point", "distribution")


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
    certify : bool
        Certified step (off: the paper). The step that the rules above propose is halved up to
        ``certify_halvings`` times until the linearised closed loop of the new policy (the plant's
        linearisation, the z-policies in state space) has spectral radius <= ``rho_max`` and, with
        ``disk_min`` > 0, disk margin alpha >= ``disk_min``; an update that no halving certifies is
        skipped (``History.method`` ``"uncertified"``). :func:`zpolicy.learn.train` then needs the
        plant's linearisation (``plant_ss``).
    rho_max : float
        In (0, 1].
    disk_min : float
        >= 0; 0 does not compute the disk margin.
    certify_halvings : int
        >= 0.
    certify_perturbation : float
        With ``certify``, > 0 adds a sampled robustness certificate: of ``certify_draws`` copies of
        the new parameters, each times (1 + certify_perturbation z), z ~ N(0, 1) per entry (drawn
        once per run from its ``"certify"`` stream), the share whose linearised closed loop is
        unstable (spectral radius >= 1) must be at most ``certify_unstable``, or at most the current
        policy's share (a step may not make it worse). 0: off.
    certify_draws : int
        >= 1.
    certify_unstable : float
        In [0, 1].
    trial_starts : {"point", "distribution"}
        ``point``: every exploring trial starts at the training start (the paper).
        ``distribution``: each trial's start is drawn from the experiment's start distribution (the
        cart-pole: uniform over the box of its generalisation grid, the 66 starts; a configured
        plant: its ``plant.start``), from the run's ``"starts"`` stream. The evaluation episode
        stays at the training start.
    perturb : float
        Robust trials (0: off, the paper): each exploring trial runs on the plant with every
        perturbable physical parameter (the cart-pole: pole length, cart and pole masses) times
        (1 + perturb u), u ~ U(-1, 1) per trial and parameter, from the run's ``"perturb"``
        stream; in [0, 1), so that no parameter becomes non-positive. The evaluation episode and
        the line search run on the nominal plant.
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
    certify: bool = False
    rho_max: float = 1.0
    disk_min: float = 0.0
    certify_halvings: int = 8
    certify_perturbation: float = 0.0
    certify_draws: int = 64
    certify_unstable: float = 0.0
    trial_starts: str = "point"
    perturb: float = 0.0

    def __post_init__(self) -> None:
        def need(ok: bool | np.bool_, name: str, what: str) -> None:
            if not ok:
                raise ValueError(f"{name} must be {what}, got {getattr(self, name)!r}")

        def number(v: object) -> bool:
            return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)

        def finite(name: str) -> bool | np.bool_:
            return number(getattr(self, name)) and np.isfinite(getattr(self, name))

        for name in ("trials_per_update", "updates", "horizon", "guard_halvings", "line_search_trials",
                     "certify_halvings", "certify_draws"):
            value = getattr(self, name)
            need(isinstance(value, (int, np.integer)) and not isinstance(value, bool), name, "an int")
        need(self.trials_per_update >= 2, "trials_per_update", ">= 2")
        need(self.updates >= 0, "updates", ">= 0")
        need(self.horizon >= 1, "horizon", ">= 1")
        need(self.estimator in ESTIMATORS, "estimator", f"one of {ESTIMATORS}")
        need(self.baseline in BASELINES, "baseline", f"one of {BASELINES}")
        need(finite("alpha") and self.alpha >= 0, "alpha", "finite and >= 0")
        need(self.regulariser in REGULARISERS, "regulariser", f"one of {REGULARISERS}")
        need(self.step_rule in STEP_RULES, "step_rule", f"one of {STEP_RULES}")
        need(finite("learning_rate") and self.learning_rate > 0, "learning_rate", "finite and > 0")
        need(self.step_size in STEP_SIZES, "step_size", f"one of {STEP_SIZES}")
        need(not (self.step_size == "kl" and self.estimator != "enac"), "step_size", "'fixed' with reinforce")
        need(finite("max_step") and self.max_step >= 0, "max_step", "finite and >= 0")
        need(self.guard in GUARDS, "guard", f"one of {GUARDS}")
        need(finite("guard_margin") and 0 <= self.guard_margin < 1, "guard_margin", "finite and in [0, 1)")
        need(self.guard_halvings >= 0, "guard_halvings", ">= 0")
        scales = self.line_search_scales
        need(not isinstance(scales, (str, bytes)) and hasattr(scales, "__len__") and len(scales) >= 1
             and all(number(c) and np.isfinite(c) and c > 0 for c in scales),
             "line_search_scales", "a non-empty list of finite positive numbers")
        need(self.line_search_trials >= 1, "line_search_trials", ">= 1")
        need(isinstance(self.certify, (bool, np.bool_)), "certify", "true or false")
        need(finite("rho_max") and 0 < self.rho_max <= 1, "rho_max", "finite and in (0, 1]")
        need(finite("disk_min") and self.disk_min >= 0, "disk_min", "finite and >= 0")
        need(self.certify_halvings >= 0, "certify_halvings", ">= 0")
        need(finite("certify_perturbation") and self.certify_perturbation >= 0, "certify_perturbation",
             "finite and >= 0")
        need(self.certify_draws >= 1, "certify_draws", ">= 1")
        need(finite("certify_unstable") and 0 <= self.certify_unstable <= 1, "certify_unstable", "in [0, 1]")
        need(self.trial_starts in TRIAL_STARTS, "trial_starts", f"one of {TRIAL_STARTS}")
        need(finite("perturb") and 0 <= self.perturb < 1, "perturb",
             "finite and in [0, 1) (1 or more makes a plant parameter non-positive)")
        object.__setattr__(self, "line_search_scales", tuple(float(c) for c in self.line_search_scales))
