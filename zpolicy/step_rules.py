"""The step rule: the estimate's step, capped, scaled and kept stable (:func:`propose_step`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .controllers import SumController
from .history import GuardEvent
from .learner_config import LearnerConfig

__all__ = ["propose_step"]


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
