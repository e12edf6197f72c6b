"""Cart-pole balancing (paper section V-A) on MuJoCo, observed through positions only.

Physics: ``cartpole.xml`` beside this file, the classic model of Barto, Sutton &
Anderson (1983). Task: reach |x| <= 0.1 m and |angle| <= 0.1 rad (reward 0, else
-1 per step, eq. 67) without failing (|angle| > 0.7 rad or |x| > 2.4 m), which
ends the episode and counts -1 for every remaining step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ..base import MujocoBatch, MujocoPlant, Outcome, check_params, unstable_mask

__all__ = [
    "CartPole", "CartPoleBatch", "CartPoleParams", "Outcome", "analytic_accelerations", "linearise",
    "discrete_lqr", "run_state_feedback", "state_feedback_episodes", "in_target",
]

XML_PATH = Path(__file__).with_name("cartpole.xml")


@dataclass(frozen=True)
class CartPoleParams:
    """Physical and task parameters (defaults: Barto et al. 1983 and eq. 67).

    Attributes
    ----------
    mass_cart, mass_pole : float
        kg.
    half_length : float
        Distance pivot to pole centre of mass, m (a uniform rod of twice this length).
    gravity : float
        m/s^2.
    force_max : float
        Actuator limit, N (the control is clipped to +-force_max).
    control_period : float
        s between control steps.
    substeps : int
        Physics steps per control step (timestep = control_period / substeps).
    cart_damping, pole_damping : float
        Viscous joint damping (N s/m, N m s/rad); 0 is frictionless.
    x_limit, angle_limit : float
        Failure thresholds, m and rad.
    target_x, target_angle : float
        The target region of eq. 67, m and rad.
    sensor_noise_x, sensor_noise_angle : float
        Standard deviation of Gaussian noise on the observed position and angle.
    """

    mass_cart: float = 1.0
    mass_pole: float = 0.1
    half_length: float = 0.5
    gravity: float = 9.8
    force_max: float = 10.0
    control_period: float = 0.02
    substeps: int = 1
    cart_damping: float = 0.0
    pole_damping: float = 0.0
    x_limit: float = 2.4
    angle_limit: float = 0.7
    target_x: float = 0.1
    target_angle: float = 0.1
    sensor_noise_x: float = 0.0
    sensor_noise_angle: float = 0.0

    def __post_init__(self) -> None:
        check_params(self, "cart-pole",
                     positive=("mass_cart", "mass_pole", "half_length", "force_max", "control_period", "x_limit",
                               "angle_limit", "target_x", "target_angle"),
                     nonnegative=("cart_damping", "pole_damping", "sensor_noise_x", "sensor_noise_angle", "gravity"),
                     integers=("substeps",))


def build_model(params: CartPoleParams) -> mujoco.MjModel:
    """Compile ``cartpole.xml`` and write ``params`` into the model."""
    model = mujoco.MjModel.from_xml_path(str(XML_PATH))
    cart = model.body("cart").id
    pole = model.body("pole").id
    length = 2 * params.half_length
    inertia = params.mass_pole * length**2 / 12.0
    model.body_mass[cart] = params.mass_cart
    model.body_mass[pole] = params.mass_pole
    model.body_ipos[pole] = [0.0, 0.0, params.half_length]
    model.body_inertia[pole] = [inertia, inertia, 1e-6]
    model.opt.gravity[:] = [0.0, 0.0, -params.gravity]
    model.opt.timestep = params.control_period / params.substeps
    model.actuator_ctrlrange[0] = [-params.force_max, params.force_max]
    model.dof_damping[model.joint("slider").dofadr[0]] = params.cart_damping
    model.dof_damping[model.joint("hinge").dofadr[0]] = params.pole_damping
    place_scenery(model, params)
    mujoco.mj_setConst(model, mujoco.MjData(model))
    return model


def place_scenery(model: mujoco.MjModel, params: CartPoleParams) -> None:
    """Draw the failure limits and the target region where ``params`` put them.

    The markers are scenery for :mod:`zpolicy.render`: massless geoms that never collide, so moving
    them changes no simulation (``tests/test_play.py`` compares with the model stripped of them).
    """
    model.geom_pos[model.geom("limit_low").id][0] = -params.x_limit
    model.geom_pos[model.geom("limit_high").id][0] = params.x_limit
    model.geom_size[model.geom("target").id][0] = params.target_x


def analytic_accelerations(params: CartPoleParams, x_dot: np.ndarray | float, angle: np.ndarray | float,
                           angle_dot: np.ndarray | float, force: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Cart and pole accelerations of the cart-pole equations (Barto et al. 1983, frictionless
    or with viscous damping), for the uniform rod with I = m (2l)^2 / 12.

    Returns
    -------
    x_ddot, angle_ddot : ndarray
    """
    m, M, half_length, g = params.mass_pole, params.mass_cart, params.half_length, params.gravity
    s, c = np.sin(angle), np.cos(angle)
    f = np.clip(force, -params.force_max, params.force_max) - params.cart_damping * x_dot
    tau = -params.pole_damping * angle_dot
    # Mass matrix [[M+m, m l c], [m l c, 4/3 m l^2]] and generalised forces.
    m11, m12, m22 = M + m, m * half_length * c, (4.0 / 3.0) * m * half_length**2
    q1 = f + m * half_length * angle_dot**2 * s
    q2 = m * g * half_length * s + tau
    det = m11 * m22 - m12**2
    return (m22 * q1 - m12 * q2) / det, (m11 * q2 - m12 * q1) / det


def in_target(params: CartPoleParams, positions: ArrayLike) -> np.ndarray:
    """The target region of eq. 67 for rows (x, angle, ...): |x| <= target_x and |angle| <= target_angle."""
    positions = np.atleast_2d(np.asarray(positions, dtype=float))
    return _in_target(params, np.abs(positions[:, 0]), np.abs(positions[:, 1]))


def _in_target(params: CartPoleParams, abs_x: np.ndarray, abs_angle: np.ndarray) -> np.ndarray:
    return (abs_x <= params.target_x) & (abs_angle <= params.target_angle)


class CartPoleBatch(MujocoBatch):
    """N cart-poles stepped in lockstep by ``mujoco.batch.Batch``; qpos = (x, angle)."""

    n_inputs = 2

    def reset(self, starts: ArrayLike) -> None:
        starts = np.asarray(starts, dtype=float)
        if starts.ndim != 2 or starts.shape[0] != self.n_sims or starts.shape[1] not in (2, 4):
            raise ValueError(
                f"starts must be ({self.n_sims}, 2) rows (x, angle) or ({self.n_sims}, 4) rows "
                f"(x, angle, x_dot, angle_dot), got shape {starts.shape}"
            )
        if not np.all(np.isfinite(starts)):
            raise ValueError("starts contain NaN or inf")
        self.sim.reset()
        self.qpos[:] = starts[:, :2]
        self.qvel[:] = starts[:, 2:4] if starts.shape[1] == 4 else 0.0
        self.ctrl[:] = 0.0

    def controller_inputs(self, sensor_noise: np.ndarray | None = None) -> np.ndarray:
        y = self.qpos if sensor_noise is None else self.qpos + sensor_noise
        return -y  # e = w - y with w = 0

    def perturb(self, factors: ArrayLike) -> None:
        """Run simulation i with its physical parameters ``CartPole.perturbable`` times ``factors[i]``.

        ``factors`` is (n_sims, 3), (half_length, mass_cart, mass_pole) order, every entry > 0; rows of
        ones are the nominal plant. The pole stays a uniform rod (its inertia follows its mass and
        length, as :func:`build_model` writes it); MuJoCo's derived constants are recomputed per
        simulation. Holds until the next call (a reset keeps it).
        """
        f = np.asarray(factors, dtype=float)
        if f.shape != (self.n_sims, 3) or not np.all(np.isfinite(f)) or not np.all(f > 0):
            raise ValueError(f"factors must be ({self.n_sims}, 3) finite positive numbers, got shape {f.shape}")
        p, model = self.params, self.plant.model
        cart, pole = model.body("cart").id, model.body("pole").id
        half, m_pole = p.half_length * f[:, 0], p.mass_pole * f[:, 2]
        inertia = m_pole * (2 * half) ** 2 / 12.0
        mass, ipos, body_inertia = (self.sim.expand(n) for n in ("body_mass", "body_ipos", "body_inertia"))
        mass[:, cart], mass[:, pole] = p.mass_cart * f[:, 1], m_pole
        ipos[:, pole] = np.stack([np.zeros_like(half), np.zeros_like(half), half], axis=1)
        body_inertia[:, pole] = np.stack([inertia, inertia, np.full_like(inertia, 1e-6)], axis=1)
        self.sim.set_const()

    def apply(self, u: ArrayLike) -> None:
        self.ctrl[:, 0] = u
        self.sim.step(nstep=self.params.substeps)

    def outcome(self) -> Outcome:
        p = self.params
        q = self.qpos
        # |x|, |angle| as contiguous (N,) rows: every test below reads them once (NaN compares False)
        abs_x, abs_angle = np.abs(q[:, 0]), np.abs(q[:, 1])
        # MuJoCo resets a simulation whose state blew up, so its warning counters tell.
        diverged = unstable_mask(self.sim)
        # A sum is finite only if every term is (an overflowing sum of finite terms takes the exact test).
        if not math.isfinite(self.physics.sum() if self.physics is not None else q.sum() + self.qvel.sum()):
            finite = np.isfinite(q).all(axis=1) & np.isfinite(self.qvel).all(axis=1)
            diverged = diverged | ~finite
        failed = diverged | (abs_x > p.x_limit) | (abs_angle > p.angle_limit)
        reward = np.where(_in_target(p, abs_x, abs_angle) & ~failed, 0.0, -1.0)
        fill = self.__dict__.get("_fill")
        if fill is None:
            fill = self._fill = np.full(self.n_sims, -1.0)
            fill.flags.writeable = False  # shared by every step's outcome
        return Outcome(reward, failed, fill, failed, diverged)


class CartPole(MujocoPlant):
    """The cart-pole plant: a value that makes :class:`CartPoleBatch` es.

    Start states are rows (x, angle) or (x, angle, x_dot, angle_dot).
    Controller inputs are e = w - y with w = 0 and y = (x, angle): R1 sees the
    cart position, R2 the pole angle (Fig. 2).

    Parameters
    ----------
    params : CartPoleParams, optional
        Default ``CartPoleParams()``.
    """

    n_inputs = 2
    params_class = CartPoleParams
    batch_class = CartPoleBatch
    perturbable = ("half_length", "mass_cart", "mass_pole")  # what CartPoleBatch.perturb scales
    build_model = staticmethod(build_model)

    def check_starts(self, starts: ArrayLike) -> np.ndarray:
        """``starts`` as floats, if every episode may begin there: inside the failure limits.

        :meth:`CartPoleBatch.reset` checks the layout only (a batch may be put anywhere, e.g. to
        test the failure rule); an episode that starts with |x| >= ``x_limit`` or |angle| >=
        ``angle_limit`` fails at its first step and measures nothing.

        Raises
        ------
        ValueError
            ``starts: row i, (x, angle) = (...), is outside the failure limits ...``, or the
            reset's error for a malformed layout.
        """
        starts = super().check_starts(starts)
        p = self.params
        outside = (np.abs(starts[:, 0]) >= p.x_limit) | (np.abs(starts[:, 1]) >= p.angle_limit)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise ValueError(f"starts: row {i}, (x, angle) = ({starts[i, 0]:g}, {starts[i, 1]:g}), is outside the "
                             f"failure limits |x| < {p.x_limit:g} m, |angle| < {p.angle_limit:g} rad: the episode "
                             "would fail at its first step")
        return starts

    def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int) -> np.ndarray | None:
        p = self.params
        if p.sensor_noise_x == 0 and p.sensor_noise_angle == 0:
            return None
        scale = np.array([p.sensor_noise_x, p.sensor_noise_angle])
        return rng.standard_normal((n_trials, horizon, 2)) * scale


def linearise(params: CartPoleParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time linearisation at the upright rest state, state (x, angle, x_dot, angle_dot).

    Returns
    -------
    A : ndarray, shape (4, 4)
    B : ndarray, shape (4, 1)
    """
    m, M, half_length, g = params.mass_pole, params.mass_cart, params.half_length, params.gravity
    m11, m12, m22 = M + m, m * half_length, (4.0 / 3.0) * m * half_length**2
    det = m11 * m22 - m12**2
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    # d(accelerations)/d(angle, x_dot, angle_dot, force) of analytic_accelerations at rest
    A[2, 1] = -m12 * m * g * half_length / det
    A[3, 1] = m11 * m * g * half_length / det
    A[2, 2] = -m22 * params.cart_damping / det
    A[3, 2] = m12 * params.cart_damping / det
    A[2, 3] = m12 * params.pole_damping / det
    A[3, 3] = -m11 * params.pole_damping / det
    B = np.array([[0.0], [0.0], [m22 / det], [-m12 / det]])
    return A, B


def discrete_lqr(params: CartPoleParams, q: ArrayLike, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Full-state discrete LQR gain K (u = -K s) for the zero-order-hold discretisation.

    Returns
    -------
    K : ndarray, shape (1, 4)
    P : ndarray, shape (4, 4)
        Solution of the discrete algebraic Riccati equation.
    """
    from scipy import linalg, signal

    A, B = linearise(params)
    Ad, Bd, *_ = signal.cont2discrete((A, B, np.eye(4), np.zeros((4, 1))), params.control_period)
    Q = np.diag(np.asarray(q, dtype=float))
    R = np.array([[float(r)]])
    P = linalg.solve_discrete_are(Ad, Bd, Q, R)
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    return K, P


def state_feedback_episodes(plant: CartPole, K: ArrayLike, starts: ArrayLike,
                            horizon: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Noise-free episodes of u = -K s (full state) from each start row.

    Parameters
    ----------
    plant : CartPole
    K : array_like, shape (4,), (1, 4) or (N, 4)
        One gain for every start, or (N > 1) one gain row per start row. The shared gain's
        control is ``-(state @ K.T)``, a row's ``-einsum("ij,ij->i", state, K)``: the same
        products, summed by different code, so equal to round-off.
    starts : array_like, shape (N, 2) or (N, 4)
        Rows (x, angle) or (x, angle, x_dot, angle_dot).
    horizon : int

    Returns
    -------
    returns : ndarray, shape (N,)
        Eq. 67 rewards summed; after a failure every remaining step counts -1.
    failed : ndarray of bool, shape (N,)
    final_state : ndarray, shape (N, 4)
        State at the failure, or after the last step.
    """
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    n = starts.shape[0]
    batch = plant.batch(n)
    batch.reset(starts)
    K = np.asarray(K, dtype=float)
    per_row = n > 1 and K.shape == (n, 4)
    if per_row:
        K = np.ascontiguousarray(K)
    elif K.size == 4:
        K = K.reshape(1, 4)
    else:
        raise ValueError(f"K must be (4,), (1, 4) or ({n}, 4) (one row per start), got shape {K.shape}")
    total = np.zeros(n)
    active = np.ones(n, dtype=bool)
    final = np.zeros((n, 4))
    for _t in range(horizon):
        # per row: row i's gain on row i's state, not the (N, N) matrix of every gain on every state
        u = -np.einsum("ij,ij->i", batch.state(), K) if per_row else -(batch.state() @ K.T)[:, 0]
        batch.apply(np.where(active, u, 0.0))
        out = batch.outcome()
        total += np.where(active, out.reward, -1.0)
        ended = active & out.done
        final[ended] = batch.state()[ended]
        active &= ~out.done
    final[active] = batch.state()[active]
    return total, ~active, final


def run_state_feedback(plant: CartPole, K: ArrayLike, starts: ArrayLike, horizon: int) -> np.ndarray:
    """Returns of u = -K s (full state, noise-free) from each start row, eq. 67 rewards."""
    return state_feedback_episodes(plant, K, starts, horizon)[0]
