"""Control-theory analysis of a z-policy controller on the linearised cart-pole.

Pure functions, no file or config access:

* :func:`linearise_plant` -- MuJoCo's own discrete linearisation over one control period;
* :func:`policy_ss`, :func:`closed_loop`, :func:`closed_loop_spectral_radius` -- the
  controller and the loop as the rollouts connect them (:mod:`zpolicy.analysis_linear`);
* :func:`loop_margins`, :func:`lqr_loop_margins` -- margins at the plant input
  (:mod:`zpolicy.analysis_margins`);
* :func:`spectral_radius_gradient`, :func:`destabilising_change`, :func:`step_components` --
  how far the parameters are from a closed-loop pole on the unit circle (this module).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from .analysis_linear import (
    closed_loop,
    closed_loop_matrix,
    closed_loop_spectral_radius,
    linearise_plant,
    lqr_closed_loop_spectral_radius,
    policy_ss,
)
from .analysis_margins import loop_gain, loop_margins, lqr_loop_margins, margins_of_loop
from .controllers import SumController

if TYPE_CHECKING:  # python-control (slow to import) is only named in annotations here
    import control

__all__ = [
    "linearise_plant", "policy_ss", "closed_loop", "closed_loop_matrix", "closed_loop_spectral_radius",
    "lqr_closed_loop_spectral_radius", "loop_gain", "loop_margins", "lqr_loop_margins", "margins_of_loop",
    "spectral_radius_gradient", "destabilising_change", "step_components",
]

# Ray scan of destabilising_change, in multiples of the linear prediction |1 - rho| / |grad rho|:
# consecutive points 10^(10/800) ~ 1.03 apart, so a crossing and recrossing of rho = 1 within 3 %
# of the distance is the only thing the scan can miss.
SCAN = np.geomspace(1e-4, 1e6, 801)


def _check_theta(controller: SumController, theta: ArrayLike) -> np.ndarray:
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (controller.n_params,):
        raise ValueError(f"theta must have shape ({controller.n_params},), got {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise ValueError("theta contains NaN or inf")
    return theta


def spectral_radius_gradient(plant_ss: control.StateSpace, controller: SumController,
                             theta: ArrayLike) -> tuple[float, np.ndarray]:
    """Closed-loop spectral radius rho(theta) and its gradient from the dominant eigenvalue's sensitivity.

    Parameters
    ----------
    plant_ss : control.StateSpace
    controller : SumController
    theta : array_like, shape (n_params,)

    Returns
    -------
    rho : float
    gradient : ndarray, shape (n_params,)

    Notes
    -----
    For a simple eigenvalue lam of A_cl with right and left eigenvectors v, w
    (A_cl v = lam v, w^H A_cl = lam w^H)::

        d lam / d theta_j = w^H (d A_cl / d theta_j) v / (w^H v),
        d rho / d theta_j = Re(conj(lam) d lam / d theta_j) / |lam|,

    for the eigenvalue of largest modulus (either one of a conjugate pair gives the same
    value). A_cl (:func:`closed_loop_matrix`) is affine in each single theta_j (its only
    products, b_0 a_i in the filters' input matrix, join two different parameters), so
    d A_cl / d theta_j = A_cl(theta + e_j) - A_cl(theta) exactly (up to rounding). rho is not differentiable
    where two eigenvalues of different position share the largest modulus, or at a
    defective one (w^H v = 0); there the value returned is one one-sided derivative, or
    inf/nan.
    """
    from scipy import linalg

    theta = _check_theta(controller, theta)
    probes = theta + np.vstack([np.zeros(theta.size), np.eye(theta.size)])
    mats = closed_loop_matrix(plant_ss, controller, probes)
    A = mats[0]
    dA = mats[1:] - A
    lam, w, v = linalg.eig(A, left=True, right=True)
    i = int(np.argmax(np.abs(lam)))
    rho = float(np.abs(lam[i]))
    if rho == 0.0:
        return 0.0, np.zeros(theta.size)
    wi, vi = w[:, i], v[:, i]
    with np.errstate(divide="ignore", invalid="ignore"):
        dlam = np.einsum("i,jik,k->j", wi.conj(), dA, vi) / (wi.conj() @ vi)
    return rho, np.real(np.conj(lam[i]) * dlam) / rho


def destabilising_change(plant_ss: control.StateSpace, controller: SumController, theta: ArrayLike,
                         tol: float = 1e-9) -> dict:
    """Smallest parameter change along the most sensitive direction that puts rho(theta) on 1.

    Parameters
    ----------
    plant_ss : control.StateSpace
    controller : SumController
    theta : array_like, shape (n_params,)
    tol : float
        Absolute tolerance on the returned norm (> 0; raised to 4 ulp of the norm when that is larger).

    Returns
    -------
    dict
        ``norm``: the step s along d at which rho(theta + s d) first reaches the other
        side of 1 from rho(theta), to within ``tol``: rho(theta + s d) is on the other
        side, rho(theta + (s - tol) d) is not. inf if rho does not cross 1 within 1e6
        times the linear prediction, nan if the gradient vanishes.
        ``relative``: norm / |theta| (inf for theta = 0).
        ``direction``: d, the unit gradient of rho (the opposite if ``crossed``), shape
        (n_params,); zeros if the gradient vanishes. ``spectral_radius``: rho(theta).
        ``crossed``: rho(theta) >= 1 already, so the change found is the one that makes
        the loop stable (rho < 1).

    Raises
    ------
    ValueError
        If ``tol`` is not > 0 or ``theta`` has the wrong shape or non-finite entries.

    Notes
    -----
    The gradient comes from :func:`spectral_radius_gradient`. Along d the radius is scanned
    at s = s_lin * ``SCAN`` with s_lin = |1 - rho| / |grad rho| (the distance a first-order
    model predicts; rho is far from affine along d, for the PD demonstrator s_lin is 0.4
    of the true distance), and the first bracket where it passes 1 is bisected to ``tol``.
    A crossing and recrossing of 1 between two scan points (3 % apart) is not seen.
    """
    # cast: numpy's isscalar is typed a TypeGuard, which would narrow the float to numpy's scalars
    if isinstance(tol, bool) or not (np.isscalar(cast(float, tol)) and np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be finite and > 0, got {tol!r}")
    theta = _check_theta(controller, theta)
    rho, grad = spectral_radius_gradient(plant_ss, controller, theta)
    crossed = rho >= 1.0
    size = float(np.linalg.norm(theta))
    slope = float(np.linalg.norm(grad))
    result: dict[str, Any] = {"spectral_radius": rho, "crossed": bool(crossed)}
    if not (np.isfinite(slope) and slope > 0):
        result.update(norm=float("nan"), relative=float("nan"), direction=np.zeros(theta.size))
        return result
    direction = (-grad if crossed else grad) / slope

    def past(s: np.ndarray) -> np.ndarray:
        r = closed_loop_spectral_radius(plant_ss, controller, theta + np.multiply.outer(s, direction))
        return r < 1.0 if crossed else r >= 1.0

    if rho == 1.0:
        norm = 0.0
    else:
        steps = abs(1.0 - rho) / slope * SCAN
        hit = np.flatnonzero(past(steps))
        if not hit.size:
            norm = float("inf")
        else:
            lo = steps[hit[0] - 1] if hit[0] > 0 else 0.0
            hi = float(steps[hit[0]])
            for _ in range(200):
                if hi - lo <= max(tol, 4 * np.spacing(hi)):
                    break
                mid = 0.5 * (lo + hi)
                if past(np.array([mid]))[0]:
                    hi = mid
                else:
                    lo = mid
            norm = hi
    result.update(norm=float(norm), relative=float(norm / size) if size > 0 else float("inf"), direction=direction)
    return result


def step_components(direction: ArrayLike, steps: ArrayLike) -> np.ndarray:
    """Component of each step along a direction: steps @ direction / |direction|.

    Parameters
    ----------
    direction : array_like, shape (n_params,)
        Non-zero, finite; normalised here.
    steps : array_like, shape (..., n_params)
        Parameter changes, one per row.

    Returns
    -------
    ndarray, shape (...)
    """
    direction = np.asarray(direction, dtype=float)
    steps = np.asarray(steps, dtype=float)
    if direction.ndim != 1:
        raise ValueError(f"direction must be one-dimensional, got shape {direction.shape}")
    length = np.linalg.norm(direction)
    if not (np.isfinite(length) and length > 0):
        raise ValueError(f"direction must be finite and non-zero, got norm {length}")
    if steps.ndim < 1 or steps.shape[-1] != direction.size:
        raise ValueError(f"steps must have shape (..., {direction.size}), got {steps.shape}")
    return steps @ (direction / length)
