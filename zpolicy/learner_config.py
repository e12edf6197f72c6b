"""The settings of the policy-improvement loop of :mod:`zpolicy.learn`, checked once when made."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .estimators import BASELINES, REGULARISERS

__all__ = ["LearnerConfig", "STEP_RULES", "STEP_SIZES", "GUARDS", "ESTIMATORS"]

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
                raise ValueError(f"{name} must be {what}, got {getattr(self, name)!r}")

        def number(v):
            return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)

        def finite(name):
            return number(getattr(self, name)) and np.isfinite(getattr(self, name))

        for name in ("trials_per_update", "updates", "horizon", "guard_halvings", "line_search_trials"):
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
        object.__setattr__(self, "line_search_scales", tuple(float(c) for c in self.line_search_scales))
