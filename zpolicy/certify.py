"""The certified step of :mod:`zpolicy.learn`: a proposed step is shrunk until the linearised closed loop of
the new policy is certified (spectral radius at most ``rho_max``, optionally disk margin at least ``disk_min``).

The certificate is the control analysis of :mod:`zpolicy.analysis_linear` and :mod:`zpolicy.analysis_margins`
applied while learning: the plant's linearisation (one input, one output per z-policy) closed with the
z-policies in state space.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .analysis_linear import closed_loop_spectral_radius
from .analysis_margins import loop_margins
from .controllers import SumController
from .learner_config import LearnerConfig

if TYPE_CHECKING:  # python-control (slow to import) is only named in annotations here
    import control

__all__ = ["Certified", "certify_step", "unstable_share"]


@dataclass(frozen=True)
class Certified:
    """What :func:`certify_step` kept.

    Attributes
    ----------
    theta : ndarray
        The certified parameters (the old theta if no shrink certified).
    scale : float
        The factor applied to the proposed step (1: unchanged, 0: no shrink certified).
    rho : float
        Closed-loop spectral radius of ``theta``.
    disk : float
        Its disk margin alpha (NaN when ``disk_min`` is 0: not computed).
    unstable : float
        The share of its perturbed copies whose loop is unstable (NaN without
        ``certify_perturbation``).
    ok : bool
        Some shrink of the step was certified.
    """

    theta: np.ndarray
    scale: float
    rho: float
    disk: float
    unstable: float
    ok: bool


def _disk(plant_ss: control.StateSpace, controller: SumController, theta: np.ndarray) -> float:
    try:
        return float(loop_margins(plant_ss, controller, theta)["disk_margin_alpha"])
    except (ValueError, np.linalg.LinAlgError):  # an unstable loop has no disk margin
        return 0.0


def unstable_share(plant_ss: control.StateSpace, controller: SumController, thetas: np.ndarray, relative: float,
                   z: np.ndarray) -> np.ndarray:
    """Per row of ``thetas`` (n, d): the share of its copies ``theta * (1 + relative * z_j)`` (z: (m, d)) whose
    linearised closed loop has spectral radius >= 1."""
    copies = thetas[:, None, :] * (1.0 + relative * z[None])
    return (closed_loop_spectral_radius(plant_ss, controller, copies) >= 1.0).mean(axis=1)


def certify_step(plant_ss: control.StateSpace, controller: SumController, theta: np.ndarray, new: np.ndarray,
                 cfg: LearnerConfig, z: np.ndarray | None = None) -> Certified:
    """Halve ``new - theta`` up to ``cfg.certify_halvings`` times until the new policy is certified.

    The spectral radii of every candidate are one batched eigenvalue call; the perturbed copies
    (``cfg.certify_perturbation`` > 0: ``z`` of shape (certify_draws, n_params)) and the disk margin
    (``cfg.disk_min > 0``) are checked for the candidates whose radius passes, largest step first.
    """
    step = np.asarray(new, float) - theta
    scales = 0.5 ** np.arange(cfg.certify_halvings + 1)
    candidates = theta[None] + scales[:, None] * step[None]
    radii = closed_loop_spectral_radius(plant_ss, controller, candidates)
    sampled = cfg.certify_perturbation > 0
    if sampled:
        if z is None or z.shape != (cfg.certify_draws, theta.size):
            raise ValueError(f"certify_perturbation needs z of shape ({cfg.certify_draws}, {theta.size})")
        current = float(unstable_share(plant_ss, controller, theta[None], cfg.certify_perturbation, z)[0])
        allowed = max(cfg.certify_unstable, current)
    for c, cand, rho in zip(scales, candidates, radii):  # largest step first; the costly checks only where needed
        if not rho <= cfg.rho_max:
            continue
        share = float("nan")
        if sampled:
            assert z is not None  # checked above when sampled
            share = float(unstable_share(plant_ss, controller, cand[None], cfg.certify_perturbation, z)[0])
            if not share <= allowed:
                continue
        disk = _disk(plant_ss, controller, cand) if cfg.disk_min > 0 else float("nan")
        if cfg.disk_min > 0 and not disk >= cfg.disk_min:
            continue
        return Certified(cand, float(c), float(rho), disk, share, True)
    rho = float(closed_loop_spectral_radius(plant_ss, controller, theta[None])[0])
    disk = _disk(plant_ss, controller, theta) if cfg.disk_min > 0 else float("nan")
    return Certified(np.array(theta, float), 0.0, rho, disk, current if sampled else float("nan"), False)
