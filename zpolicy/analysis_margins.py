"""Classical and disk margins of the loop broken at the plant input (part of :mod:`zpolicy.analysis`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from .analysis_linear import _check_plant, policy_ss
from .controllers import SumController

if TYPE_CHECKING:  # python-control is slow to import (so is scipy.optimize): the functions import them when called
    from collections.abc import Callable

    import control

__all__ = ["loop_gain", "loop_margins", "lqr_loop_margins", "margins_of_loop"]

N_FREQUENCIES = 2001


def loop_gain(plant_ss: control.StateSpace, controller: SumController, theta: ArrayLike) -> control.StateSpace:
    """L(z) = K(z) P(z): the SISO loop from the plant input u back to the controller output.

    ``K`` is the controller from its inputs e to u (:func:`policy_ss`); with e = -y the
    signal returning to u is -K P u, so the closed loop is u = d - L u, the negative-feedback
    convention of ``control.stability_margins`` (closed-loop poles: zeros of 1 + L).
    """
    import control

    _, _, _, dt = _check_plant(plant_ss, controller.n_inputs)
    return control.series(plant_ss, policy_ss(controller, theta, dt))


def _frequency_grid(dt: float) -> np.ndarray:
    """0 < w < pi/dt: linear spacing for the high band, geometric spacing for the slow modes near z = 1."""
    nyquist = np.pi / dt
    w = np.unique(np.concatenate([np.linspace(0.0, nyquist, N_FREQUENCIES),
                                  np.geomspace(1e-6 * nyquist, nyquist, N_FREQUENCIES)]))
    return w[(w > 0) & (w < nyquist)]


def _response(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, z: np.ndarray) -> np.ndarray:
    """C (zI - A)^-1 B + D of a SISO system at the points z (shape (N,)), batched."""
    eye = np.eye(A.shape[0])
    x = np.linalg.solve(z[:, None, None] * eye - A, np.broadcast_to(B, (z.size,) + B.shape))
    return (C @ x)[:, 0, 0] + D[0, 0]


def _real_point(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, z: float) -> complex:
    """L at z = +-1 (real there), inf at a pole of L."""
    try:
        return complex(_response(A, B, C, D, np.array([z + 0.0j]))[0].real)
    except np.linalg.LinAlgError:
        return complex(np.inf)


def _roots(f: Callable[[float], float], w: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Refined zeros of f between grid points where ``values`` (f on the grid) changes sign."""
    from scipy import optimize

    cells = np.flatnonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)
    return np.array([optimize.brentq(f, w[i], w[i + 1], xtol=1e-14, rtol=4 * np.finfo(float).eps)
                     for i in cells])


def margins_of_loop(L: control.StateSpace | control.TransferFunction) -> dict:
    """Gain, phase, delay and disk margins of a discrete SISO loop gain L, negative feedback 1 + L.

    Parameters
    ----------
    L : control.StateSpace or control.TransferFunction
        Discrete-time SISO loop gain with sampling time dt.

    Returns
    -------
    dict
        ``gain_margin``: the phase-crossover gain 1/|L| (arg L = -180 deg) closest to 1 in
        log scale (the choice of ``control.stability_margins``; < 1 is a lower margin: the
        loop tolerates gains down to it); inf when L never crosses the negative real axis.
        ``gain_margin_db``: 20 log10 of it.
        ``gain_margin_lower``, ``gain_margin_upper``: the largest phase-crossover gain
        below 1 (0 if none; 0 also counts when L has a pole at z = +-1) and the smallest
        above 1 (inf if none): for a stable closed loop, every gain g in (lower, upper)
        keeps g L stable and the closed loop has a pole on the unit circle at both ends.
        ``phase_margin_deg``: 180 + arg L, wrapped to [-180, 180), at the gain crossover
        (|L| = 1) with the smallest |margin|; inf when |L| never equals 1.
        ``phase_crossover_frequency``, ``gain_crossover_frequency``: rad/s of those two
        crossings (nan when there is none).
        ``delay_margin_s``: the smallest extra loop delay tau that puts a closed-loop pole
        on the unit circle, min over gain crossovers w_c of (pm_c mod 360 deg) / w_c (in
        rad); inf without a crossover. ``delay_margin_periods``: the same in periods dt.
        ``stability_margin``: min over frequency of |1 + L|.
        ``disk_margin_alpha``, ``disk_gain_margin``, ``disk_gain_margin_db``,
        ``disk_phase_margin_deg``: ``control.disk_margins`` (balanced, skew 0) on the
        same frequency grid plus 0 and pi/dt.

    Notes
    -----
    Frequencies w in rad/s map to z = exp(j w dt), 0 <= w <= pi/dt. L is evaluated on a
    grid of ``N_FREQUENCIES`` linearly and as many geometrically (from 1e-6 pi/dt) spaced
    frequencies; every sign change of Im L with Re L < 0 (phase crossover) and of |L| - 1
    (gain crossover) between grid points is refined by ``scipy.optimize.brentq``; z = 1
    and z = -1, where L is real, are checked directly. Two crossings within one grid cell
    can be missed. ``control.stability_margins`` is not used: in python-control 0.10.2 its
    polynomial method drops crossings at z = -1 (``margins._z_filter`` keeps
    0 <= arg z < pi) and, for the cart-pole loop (double pole at z = 1, near-cancelling
    zeros), misses crossings altogether.

    The margins describe perturbations of a stable closed loop; for an unstable one they
    are reported but mean nothing. The delay margin is continuous in tau; only whole
    periods are realisable in the sampled loop.
    """
    import control
    from scipy import optimize

    dt = L.dt
    # cast: numpy's isscalar is typed a TypeGuard, which would narrow the float to numpy's scalars
    if isinstance(dt, bool) or not (np.isscalar(cast(float, dt)) and dt > 0):
        raise ValueError(f"L must be a discrete-time system with dt > 0, got dt={dt!r}")
    if not L.issiso():
        raise ValueError(f"L must be SISO, got {L.ninputs} inputs and {L.noutputs} outputs")
    sys = control.ss(L)
    A, B, C, D = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (sys.A, sys.B, sys.C, sys.D))
    if A.size == 0:  # a static gain
        A, B, C = np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1))

    def at(w: ArrayLike) -> np.ndarray:
        return _response(A, B, C, D, np.exp(1j * np.atleast_1d(w) * dt))

    w = _frequency_grid(dt)
    resp = at(w)
    # phase crossovers: Im L = 0 with Re L < 0, rejecting sign flips through a pole (|L| -> inf)
    gms: Any  # lists while the end points are added, then arrays
    w180: Any
    w180 = _roots(lambda x: at(x)[0].imag, w, resp.imag)
    l180 = at(w180) if w180.size else np.zeros(0, complex)
    keep = (l180.real < 0) & (np.abs(l180.imag) <= 1e-6 * np.abs(l180))
    gms, w180 = list(1.0 / np.abs(l180[keep])), list(w180[keep])
    ends = []
    for z, freq in ((1.0, 0.0), (-1.0, np.pi / dt)):
        value = _real_point(A, B, C, D, z)
        ends.append(value.real)
        if not np.isfinite(value.real):
            gms.append(0.0)
            w180.append(freq)
        elif value.real < 0:
            gms.append(1.0 / abs(value.real))
            w180.append(freq)
    gms, w180 = np.asarray(gms, dtype=float), np.asarray(w180, dtype=float)
    # gain crossovers
    wc = _roots(lambda x: abs(at(x)[0]) - 1.0, w, np.abs(resp) - 1.0)
    pms = np.remainder(np.angle(at(wc), deg=True), 360.0) - 180.0 if wc.size else np.zeros(0)

    positive = gms > 0
    if positive.any():
        pick = np.flatnonzero(positive)[np.argmin(np.abs(np.log(gms[positive])))]
        gm, wpc = float(gms[pick]), float(w180[pick])
    elif gms.size:
        gm, wpc = 0.0, float(w180[0])
    else:
        gm, wpc = float("inf"), float("nan")
    if pms.size:
        pick = int(np.argmin(np.abs(pms)))
        pm, wgc = float(pms[pick]), float(wc[pick])
        delay = float(np.min(np.deg2rad(np.remainder(pms, 360.0)) / wc))
    else:
        pm, wgc, delay = float("inf"), float("nan"), float("inf")
    distance = np.abs(1.0 + resp)
    i = int(np.argmin(distance))
    bracket = (w[max(i - 1, 0)], w[min(i + 1, w.size - 1)])
    best = optimize.minimize_scalar(lambda x: abs(1.0 + at(x)[0]), bounds=bracket, method="bounded",
                                    options={"xatol": 1e-12})
    ends = [abs(1.0 + v) for v in ends]
    sm = float(min([distance[i], best.fun] + ends))
    lower, upper = gms[gms < 1.0], gms[gms > 1.0]
    omega = np.concatenate([[0.0], w, [np.pi / dt]])
    alpha, dgm_db, dpm = control.disk_margins(sys, omega)
    with np.errstate(divide="ignore"):
        gm_db = float(20.0 * np.log10(gm))
    return {
        "gain_margin": gm, "gain_margin_db": gm_db,
        "gain_margin_lower": float(lower.max()) if lower.size else 0.0,
        "gain_margin_upper": float(upper.min()) if upper.size else float("inf"),
        "phase_margin_deg": pm, "phase_crossover_frequency": wpc, "gain_crossover_frequency": wgc,
        "delay_margin_s": delay, "delay_margin_periods": delay / dt,
        "stability_margin": sm,
        "disk_margin_alpha": float(alpha), "disk_gain_margin": float(10.0 ** (dgm_db / 20.0)),
        "disk_gain_margin_db": float(dgm_db), "disk_phase_margin_deg": float(dpm),
    }


def loop_margins(plant_ss: control.StateSpace, controller: SumController, theta: ArrayLike) -> dict:
    """Margins of the z-policy loop broken at the plant input, L = K P (:func:`loop_gain`).

    Parameters
    ----------
    plant_ss : control.StateSpace
        Discrete plant, one input, one output per controller input, D = 0.
    controller : SumController
    theta : array_like, shape (n_params,)

    Returns
    -------
    dict
        See :func:`margins_of_loop` for the keys, units and when a value is inf or nan.
    """
    return margins_of_loop(loop_gain(plant_ss, controller, theta))


def lqr_loop_margins(plant_ss: control.StateSpace, K: ArrayLike) -> dict:
    """Margins of full-state feedback u = -K s at the plant input: L(z) = K (zI - A)^-1 B.

    Parameters
    ----------
    plant_ss : control.StateSpace
    K : array_like, shape (1, n_states)

    Returns
    -------
    dict
        See :func:`margins_of_loop`.
    """
    import control

    A = np.asarray(plant_ss.A, dtype=float)
    B = np.asarray(plant_ss.B, dtype=float)
    K = np.asarray(K, dtype=float)
    if K.shape != (1, A.shape[0]) or B.shape[1] != 1:
        raise ValueError(f"K must have shape (1, {A.shape[0]}) for a single-input plant, got {K.shape}")
    return margins_of_loop(control.ss(A, B, K, np.zeros((1, 1)), plant_ss.dt))
