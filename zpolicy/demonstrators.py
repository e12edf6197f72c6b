"""The demonstrators that produce the single demonstration of an experiment.

Cart-pole: two PD sample controllers run as FIR z-policies (section V-A).
Ball interception: a simulated human teleoperator (section V-B, Fig. 4).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .controllers import SumController

if TYPE_CHECKING:
    import control
    from numpy.typing import ArrayLike

    from .plants.ball_interception import BallInterception

__all__ = ["pd_controllers", "pd_sample_controllers", "lqr_pd_gains", "lqg_controllers", "Demonstration",
           "teleoperator_demo"]


def pd_controllers(dt: float, gains: Sequence[Sequence[float]]) -> tuple[SumController, np.ndarray]:
    """Discrete PD laws on finite differences, one per controller input, as degree-2 FIR z-policies.

    Input i reads e_i = w_i - y_i; its law is u_i = kp_i * y_i + kd_i * (y_i(t) - y_i(t-1)) / dt in
    deviations from the reference (the cart-pole's sample controllers are the case of two inputs).

    Parameters
    ----------
    dt : float
        Control period, > 0.
    gains : sequence of (kp, kd)
        One pair per input, finite.

    Returns
    -------
    controller : SumController
        Degrees (2, ..., 2), noise-free.
    theta : ndarray, shape (3 k,)
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")
    gains = [tuple(g) for g in gains]
    if not gains or any(len(g) != 2 or not np.all(np.isfinite(g)) for g in gains):
        raise ValueError(f"gains must be one finite (kp, kd) pair per input, got {gains!r}")

    def law(k: float, kd: float) -> list[float]:
        # u = -(k + kd/dt) e(t) + (kd/dt) e(t-1): theta = [w_e(t-1), w_e(t), w_u(t-1)]
        return [kd / dt, -(k + kd / dt), 0.0]

    theta = np.array([w for k, kd in gains for w in law(k, kd)], dtype=float)
    return SumController((2,) * len(gains), 0.0), theta


def lqr_pd_gains(plant_ss: control.StateSpace, q: ArrayLike, r: float) -> list[tuple[float, float]]:
    """A discrete LQR on a linearised plant, split into the per-input PD parts :func:`pd_controllers` runs.

    The full-state law u = -K s on the tangent state s = (dq, qvel) is the sum over the inputs of
    kp_i * y_i + kd_i * dy_i/dt with kp_i = -K[position of y_i], kd_i = -K[its velocity]; the PD laws
    then replace the velocity by the backward difference of the position.

    Parameters
    ----------
    plant_ss : control.StateSpace
        From :func:`zpolicy.analysis.linearise_plant`: 2 nv states, one input, outputs that each read
        one position coordinate (a row of C that is a unit vector on the first nv states).
    q : sequence of float
        Diagonal state weights, 2 nv values >= 0.
    r : float
        Control weight, > 0.

    Raises
    ------
    ValueError
        If an output is not a position coordinate, or a coordinate is no output (its gain would be
        dropped), or the weights are malformed.
    """
    import control

    A, B, C = (np.asarray(m, dtype=float) for m in (plant_ss.A, plant_ss.B, plant_ss.C))
    n = A.shape[0]
    nv = n // 2
    q = np.asarray(q, dtype=float)
    if q.shape != (n,) or not np.all(np.isfinite(q)) or q.min() < 0:
        raise ValueError(f"q must be {n} finite weights >= 0 (one per state), got {q.tolist()}")
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"r must be finite and > 0, got {r!r}")
    positions = []
    for i, row in enumerate(C):
        j = int(np.argmax(np.abs(row)))
        if j >= nv or row[j] != 1.0 or np.count_nonzero(row) != 1:
            raise ValueError(f"LQR split: output {i} is not one position coordinate (row of C {row.tolist()})")
        positions.append(j)
    missing = sorted(set(range(nv)) - set(positions))
    if missing:
        raise ValueError(f"LQR split: state coordinates {missing} are no controller input, their gains would be "
                         "dropped; make every joint an input or use PD gains")
    K, _, _ = control.dlqr(A, B, np.diag(q), np.array([[float(r)]]))
    K = np.asarray(K, dtype=float).ravel()
    return [(-K[j], -K[nv + j]) for j in positions]


def pd_sample_controllers(dt: float, kx: float, kx_dot: float, kangle: float,
                          kangle_dot: float) -> tuple[SumController, np.ndarray]:
    """The cart-pole demonstrator: two discrete PD laws on finite differences of positions.

    u1 = kx * x + kx_dot * (x(t) - x(t-1)) / dt on the cart position (R1) and
    u2 = kangle * angle + kangle_dot * (angle(t) - angle(t-1)) / dt on the pole angle (R2).
    With the controller inputs e = -y each law is a degree-2 FIR z-policy, so the
    demonstration runs on the same lockstep engine and its two outputs are recorded
    separately (the decomposition step of section V-A).

    Returns
    -------
    controller : SumController
        Degrees (2, 2), noise-free.
    theta : ndarray, shape (6,)
    """
    return pd_controllers(dt, [(kx, kx_dot), (kangle, kangle_dot)])


def lqg_controllers(plant_ss: control.StateSpace, q: ArrayLike, r: float, w: ArrayLike,
                    v: ArrayLike) -> tuple[SumController, np.ndarray]:
    """An LQG controller on a linearised plant, split into one z-policy per measured output.

    A discrete LQR (state weights ``q``, control weight ``r``) on a current-estimate Kalman filter
    (process noise covariance ``diag(w)``, measurement noise ``diag(v)``): with the filter's state
    x_t = (estimate at t-1), the controller is x_(t+1) = Ac x_t + L y_t, u_t = -K Ac x_t - K L y_t,
    Ac = (I - L C)(A - B K). Its column i is one SISO transfer function from e_i = -y_i, of order
    n = number of states, so each part is exactly a z-policy of degree n + 1 (all parts share the
    denominator). The controller's own poles are those of Ac; where one is outside the unit circle,
    each part is an unstable filter, and the parts (k copies of the filter's state) are not a
    stable realisation: refused.

    Parameters
    ----------
    plant_ss : control.StateSpace
        Discrete, one input, k outputs (the controller inputs' quantities).
    q : sequence of float
        Diagonal state weights (one per state, >= 0).
    r : float
        Control weight, > 0.
    w : sequence of float
        Diagonal process-noise variances (one per state, >= 0).
    v : sequence of float
        Diagonal measurement-noise variances (one per output, > 0).

    Returns
    -------
    controller : SumController
        Degrees (n + 1,) * k, noise-free.
    theta : ndarray
    """
    import control
    from scipy import signal

    from .policy import ba_to_theta

    A, B, C = (np.asarray(m, dtype=float) for m in (plant_ss.A, plant_ss.B, plant_ss.C))
    n, k = A.shape[0], C.shape[0]
    for name, vals, size, low in (("q", q, n, 0.0), ("w", w, n, 0.0), ("v", v, k, None)):
        vals = np.asarray(vals, dtype=float)
        ok = (vals.shape == (size,) and np.all(np.isfinite(vals))
              and (vals.min() > 0 if low is None else vals.min() >= 0))
        if not ok:
            raise ValueError(f"{name} must be {size} finite variances/weights ({'> 0' if low is None else '>= 0'}), "
                             f"got {np.asarray(vals).tolist()}")
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"r must be finite and > 0, got {r!r}")
    K, _, _ = control.dlqr(A, B, np.diag(np.asarray(q, float)), np.array([[float(r)]]))
    # current-estimate gain L = P C' (C P C' + V)^-1 with P the predicted covariance (the dual Riccati equation)
    _, P, _ = control.dlqr(A.T, C.T, np.diag(np.asarray(w, float)), np.diag(np.asarray(v, float)))
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + np.diag(np.asarray(v, float)))
    K = np.asarray(K, dtype=float)
    Ac = (np.eye(n) - L @ C) @ (A - B @ K)
    radius = float(np.max(np.abs(np.linalg.eigvals(Ac))))
    if not radius < 1.0:
        raise ValueError(f"the LQG controller's own spectral radius is {radius:.4g} >= 1: its per-input parts would "
                         "be unstable filters; change q, r, w or v")
    Cc, Dc = -K @ Ac, -K @ L
    thetas = []
    for i in range(k):
        num, den = signal.ss2tf(Ac, L[:, [i]], Cc, Dc[:, [i]])
        b, a = -np.asarray(num, float).ravel() / den[0], np.asarray(den, float) / den[0]  # e_i = -y_i
        thetas.append(ba_to_theta(b, a))
    return SumController((n + 1,) * k, 0.0), np.concatenate(thetas)


@dataclass(frozen=True)
class Demonstration:
    """One teleoperated trial, per control step t = 0 .. T-1 (T = steps taken).

    Attributes
    ----------
    e : ndarray, shape (T,)
        Estimated ball distance the operator (and a policy) saw at step t, m.
    u : ndarray, shape (T,)
        Commanded speed at step t, m/s.
    rewards : ndarray, shape (T,)
    robot_speed, ball_distance : ndarray, shape (T,)
        Measured after step t (true distance d).
    captured, failed : bool
    capture_step : int
        Index of the capture step, -1 if none.
    control_period : float
    """

    e: np.ndarray
    u: np.ndarray
    rewards: np.ndarray
    robot_speed: np.ndarray
    ball_distance: np.ndarray
    captured: bool
    failed: bool
    capture_step: int
    control_period: float

    @property
    def capture_time(self) -> float:
        """Time from the start to the end of the capture step, s (NaN if not captured)."""
        return (self.capture_step + 1) * self.control_period if self.captured else float("nan")

    @property
    def total_reward(self) -> float:
        """Return of the trial (sum of the rewards)."""
        return float(self.rewards.sum())


def teleoperator_demo(plant: BallInterception, rng: np.random.Generator, *, start_distance: float,
                      cruise_speed: float = 0.45, creep_speed: float = 0.1, brake_gain: float = 0.45,
                      hand_rate: float = 0.4, reaction_delay: float = 0.3, jitter_std: float = 0.03,
                      jitter_time: float = 0.2, max_time: float = 15.0) -> Demonstration:
    """A human driving the robot to the ball by joystick, from the noisy distance estimate (V-B, Fig. 4).

    The operator sees e(t - delay) and wants v(t) = min(cruise, creep + brake_gain
    * max(e(t - delay), 0)) (0 before the first reaction); the hand moves the stick
    towards v at most ``hand_rate`` m/s per second, and trembles:
    u(t) = clip(h(t) + j(t), 0, max_speed) with j an AR(1) jitter of standard
    deviation ``jitter_std`` and correlation time ``jitter_time``. So the robot
    accelerates, cruises and slows down near the ball.

    Parameters
    ----------
    plant : BallInterception
        Run here on a batch of 1, with its sensor noise.
    rng : numpy.random.Generator
        Sensor noise first, then the jitter.
    start_distance : float
        Ball distance d at the start (the ball at rest straight ahead), m, >= 0;
        the experiment's training start (2 m in V-B).
    cruise_speed, creep_speed : float
        m/s; the creep speed is the wanted speed at d = 0.
    brake_gain : float
        1/s, slope of the wanted speed over distance in the slow-down zone.
    hand_rate : float
        m/s^2, largest rate of change of the stick.
    reaction_delay : float
        s, rounded to whole control steps.
    jitter_std, jitter_time : float
        m/s and s.
    max_time : float
        s; the trial stops earlier when the episode ends.

    Returns
    -------
    Demonstration

    Raises
    ------
    TypeError
        If ``rng`` is not a ``numpy.random.Generator``.
    ValueError
        For an argument out of range (naming it), or a start the plant rejects.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    is_number = isinstance(start_distance, (int, float, np.integer, np.floating))
    is_number = is_number and not isinstance(start_distance, bool)
    if not (is_number and np.isfinite(start_distance) and start_distance >= 0):
        raise ValueError(f"start_distance must be finite and >= 0, got {start_distance!r}")
    args = {"cruise_speed": cruise_speed, "creep_speed": creep_speed, "brake_gain": brake_gain,
            "hand_rate": hand_rate, "jitter_time": jitter_time, "max_time": max_time}
    for name, v in args.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v}")
    for name, v in (("reaction_delay", reaction_delay), ("jitter_std", jitter_std)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be finite and >= 0, got {v}")
    dt = plant.control_period
    d0 = float(start_distance)
    horizon = max(1, int(round(max_time / dt)))
    delay = int(round(reaction_delay / dt))
    noise = plant.sample_sensor_noise(rng, 1, horizon)
    decay = np.exp(-dt / jitter_time)
    kicks = rng.standard_normal(horizon) * jitter_std * np.sqrt(1.0 - decay**2)
    batch = plant.batch(1)
    batch.reset([[d0]])
    e_rec, u_rec, r_rec, v_rec, d_rec = (np.zeros(horizon) for _ in range(5))
    hand, jitter = 0.0, jitter_std * rng.standard_normal()
    out = batch.outcome()
    t = -1
    for t in range(horizon):
        e_rec[t] = batch.controller_inputs(None if noise is None else noise[:, t])[0, 0]
        want = 0.0 if t < delay else min(cruise_speed, creep_speed + brake_gain * max(e_rec[t - delay], 0.0))
        hand += np.clip(want - hand, -hand_rate * dt, hand_rate * dt)
        jitter = decay * jitter + kicks[t]
        u_rec[t] = np.clip(hand + jitter, 0.0, plant.params.max_speed)
        batch.apply(u_rec[t : t + 1])
        out = batch.outcome()
        r_rec[t], v_rec[t], d_rec[t] = out.reward[0], out.robot_speed[0], out.ball_distance[0]
        if out.done[0]:
            break
    n = t + 1
    return Demonstration(e_rec[:n], u_rec[:n], r_rec[:n], v_rec[:n], d_rec[:n], bool(out.captured[0]),
                         bool(out.failed[0]), int(batch.capture_step[0]), dt)
