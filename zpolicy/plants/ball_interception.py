"""RoboCup ball interception (paper section V-B) on MuJoCo: drive to a ball at rest and get it.

Physics: ``ball_interception.xml`` beside this file, a 30 kg holonomic base with
a dribbling mouth (bumper and two short arms) and a size-5 ball that rolls with
rolling friction and bounces off the bumper. Task: from a ball at rest 2 m ahead,
get the ball into the mouth and keep it there, moving with the robot.

The z-policy sees one input, the estimated ball distance, and commands the
translational speed towards the ball; the heading is held on the ball by a fixed
proportional yaw controller inside the plant (the paper learns the translation
only).

Conventions
-----------
Ball distance d
    The planar distance between the robot centre and the ball centre minus
    ``bumper_x + ball_radius`` (``bumper_x`` = 0.22 m, the bumper face): for a ball
    straight ahead it is the gap between the bumper face and the ball surface, 0
    when they touch (slightly negative while the soft contact is compressed).
Controller input
    e = d + n, the distance with sensor noise n (Gaussian plus outliers, see
    :meth:`BallInterception.sample_sensor_noise`); the reference is "distance 0".
Control
    u, m/s, desired speed towards the (true) ball centre, clipped to
    +-``max_speed``; the plant turns it into world-frame x/y velocity targets.
Has the ball
    The ball centre is at most ``capture_gap`` from touching the bumper, within
    the mouth laterally, and its planar speed relative to the robot's translation
    is at most ``capture_speed``, for ``capture_steps`` consecutive control steps.
Reward (eq. 68 plus the final reward of V-B)
    -1 per control step without the ball. At the step the ball is captured the
    reward is the final reward ``-final_reward_scale * |v_robot - v_ball|``
    (planar velocity vectors, m/s) and the episode ends with fill 0. The ball is
    lost, a failure with fill -1, when it is farther than ``lose_distance`` from
    the robot or has been pushed more than ``max_ball_travel`` from where it lay
    (an MSL ball shoved a metre away is the opponent's). A non-finite or exploding
    state, or a non-finite control, is a diverged failure (reward -1, fill -1).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import mujoco
import numpy as np
from mujoco import batch as mjbatch

from .base import unstable_mask

__all__ = [
    "BallInterception",
    "BallInterceptionBatch",
    "BallInterceptionParams",
    "Demonstration",
    "Outcome",
    "build_model",
    "restitution",
    "teleoperator_demo",
]

XML_PATH = Path(__file__).with_name("ball_interception.xml")
_ROBOT_GEOMS = ("chassis", "bumper", "arm_left", "arm_right")
# Footprint of the chassis box (m), for the yaw inertia of a uniform box.
_ROBOT_LENGTH, _ROBOT_WIDTH = 0.40, 0.50
# x of the bumper face in the robot frame (m), as in the XML; checked when the plant is built.
_BUMPER_X = 0.22


@dataclass(frozen=True)
class BallInterceptionParams:
    """Physical, sensing and task parameters.

    Attributes
    ----------
    robot_mass : float
        kg (MSL robots weigh up to 40 kg). The yaw inertia is that of a uniform
        0.40 m x 0.50 m box of this mass.
    max_speed : float
        Translational speed limit, m/s; u is clipped to +-max_speed.
    max_force : float
        Force limit of each slide actuator, N: the acceleration is bounded by
        max_force / robot_mass (3 m/s^2 by default) per axis.
    speed_gain : float
        Velocity-loop gain kv of the slide actuators, N s/m (force =
        kv (v_target - v) before the limit; time constant robot_mass / kv = 0.1 s).
    max_yaw_rate, max_yaw_torque, yaw_speed_gain : float
        The same for the yaw hinge: rad/s, N m, N m s.
    yaw_gain : float
        Proportional heading controller, 1/s: yaw rate target =
        yaw_gain * (bearing of the true ball - heading), clipped to +-max_yaw_rate.
    ball_mass, ball_radius : float
        kg and m (FIFA size 5: 0.43 kg, 0.11 m). The ball is a thin shell,
        I = 2/3 m r^2. The radius must fit the mouth: 0.05 < r < 0.13 m.
    ball_friction, ball_torsional_friction, ball_rolling_friction : float
        Ball-floor friction (condim 6): sliding (-), torsional (m) and rolling (m).
        Rolling friction 0.006 m decelerates a rolling ball by about
        mu_roll g / (r (1 + 2/3)) = 0.32 m/s^2.
    bumper_friction : float
        Sliding friction between the robot's geoms and the ball.
    bumper_dampratio, bumper_timeconst : float
        solref of the robot-ball contact. An underdamped contact (dampratio < 1)
        bounces; a robot much heavier than the ball sends a ball at rest off at
        about (1 + e) v_robot, with e ~ :func:`restitution` (dampratio) (0.53 for
        0.2). timeconst (s) must be at least twice the physics timestep.
    control_period : float
        s between control steps (30 Hz).
    substeps : int
        Physics steps per control step (timestep = control_period / substeps).
    sensor_noise_std : float
        Standard deviation of the Gaussian noise on the estimated distance, m.
    outlier_probability : float
        Probability per step that the estimate is an outlier, in [0, 1].
    outlier_magnitude : float
        An outlier adds an offset of random sign and size uniform in
        [outlier_magnitude / 2, outlier_magnitude], m.
    capture_gap : float
        How far, m, the ball may be from touching the bumper (and how far beyond
        the arms' lateral clearance) and still count as in the mouth.
    capture_speed : float
        Largest speed of the ball relative to the robot that still holds it, m/s.
    capture_steps : int
        Consecutive control steps of holding that make a capture.
    final_reward_scale : float
        Final reward per m/s of |v_robot - v_ball| at capture.
    lose_distance : float
        The ball is lost beyond this centre distance from the robot, m.
    max_ball_travel : float
        The ball is lost when pushed farther than this from its start, m.
    divergence_speed : float
        Any joint speed above this (m/s or rad/s) counts as an exploding state.
    start_distance : float
        Ball distance d of :meth:`BallInterception.default_starts`, m (2 m, V-B).
    """

    robot_mass: float = 30.0
    max_speed: float = 3.0
    max_force: float = 90.0
    speed_gain: float = 300.0
    max_yaw_rate: float = 6.0
    max_yaw_torque: float = 20.0
    yaw_speed_gain: float = 10.0
    yaw_gain: float = 4.0
    ball_mass: float = 0.43
    ball_radius: float = 0.11
    ball_friction: float = 0.8
    ball_torsional_friction: float = 0.005
    ball_rolling_friction: float = 0.006
    bumper_friction: float = 0.5
    bumper_dampratio: float = 0.2
    bumper_timeconst: float = 0.03
    control_period: float = 1.0 / 30.0
    substeps: int = 10
    sensor_noise_std: float = 0.03
    outlier_probability: float = 0.03
    outlier_magnitude: float = 0.5
    capture_gap: float = 0.03
    capture_speed: float = 0.2
    capture_steps: int = 3
    final_reward_scale: float = 10.0
    lose_distance: float = 4.0
    max_ball_travel: float = 1.0
    divergence_speed: float = 50.0
    start_distance: float = 2.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise ValueError(f"ball-interception parameter {f.name} must be a number, got {v!r}")
            if not np.isfinite(v):
                raise ValueError(f"ball-interception parameter {f.name} must be finite, got {v}")
        positive = ("robot_mass", "max_speed", "max_force", "speed_gain", "max_yaw_rate", "max_yaw_torque",
                    "yaw_speed_gain", "yaw_gain", "ball_mass", "ball_radius", "bumper_timeconst",
                    "bumper_dampratio", "control_period", "capture_gap", "capture_speed", "lose_distance",
                    "max_ball_travel", "divergence_speed", "start_distance")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"ball-interception parameter {name} must be > 0, got {getattr(self, name)}")
        nonnegative = ("ball_friction", "ball_torsional_friction", "ball_rolling_friction", "bumper_friction",
                       "sensor_noise_std", "outlier_magnitude", "final_reward_scale")
        for name in nonnegative:
            if getattr(self, name) < 0:
                raise ValueError(f"ball-interception parameter {name} must be >= 0, got {getattr(self, name)}")
        for name in ("substeps", "capture_steps"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ValueError(f"ball-interception parameter {name} must be an int >= 1, got {v}")
        if not 0.0 <= self.outlier_probability <= 1.0:
            raise ValueError(f"ball-interception parameter outlier_probability must be in [0, 1], "
                             f"got {self.outlier_probability}")
        if not 0.05 < self.ball_radius < 0.13:
            raise ValueError(f"ball-interception parameter ball_radius must be in (0.05, 0.13) m to meet the "
                             f"bumper and fit the 0.26 m mouth, got {self.ball_radius}")
        if self.bumper_timeconst < 2 * self.control_period / self.substeps:
            raise ValueError(f"ball-interception parameter bumper_timeconst must be >= 2 timesteps "
                             f"({2 * self.control_period / self.substeps:.4g} s), got {self.bumper_timeconst}")
        if self.lose_distance <= self.start_distance + _BUMPER_X + self.ball_radius:
            raise ValueError(f"ball-interception parameter lose_distance must exceed the start's centre distance "
                             f"start_distance + {_BUMPER_X} m + ball_radius, got {self.lose_distance}")


def restitution(dampratio):
    """Coefficient of restitution of a linear spring-damper contact of damping ratio ``dampratio`` < 1.

    e = exp(-pi zeta / sqrt(1 - zeta^2)). MuJoCo's soft contact is such a
    spring-damper only approximately (its impedance varies with penetration).
    """
    zeta = np.asarray(dampratio, dtype=float)
    return np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2))


def build_model(params: BallInterceptionParams) -> mujoco.MjModel:
    """Compile ``ball_interception.xml`` with ``params`` written into the spec."""
    p = params
    spec = mujoco.MjSpec.from_file(str(XML_PATH))
    spec.option.timestep = p.control_period / p.substeps
    robot = spec.body("robot")
    robot.mass = p.robot_mass
    izz = p.robot_mass * (_ROBOT_LENGTH**2 + _ROBOT_WIDTH**2) / 12.0
    robot.inertia = [p.robot_mass * (_ROBOT_WIDTH**2 + 0.8**2) / 12.0,
                     p.robot_mass * (_ROBOT_LENGTH**2 + 0.8**2) / 12.0, izz]
    ball = spec.body("ball")
    ball.mass = p.ball_mass
    ball.inertia = [2.0 / 3.0 * p.ball_mass * p.ball_radius**2] * 3
    ball.pos = [ball.pos[0], ball.pos[1], p.ball_radius]
    ball_geom = spec.geom("ball")
    ball_geom.size = [p.ball_radius, 0.0, 0.0]
    ball_geom.friction = [p.ball_friction, p.ball_torsional_friction, p.ball_rolling_friction]
    for name in _ROBOT_GEOMS:
        g = spec.geom(name)
        g.friction = [p.bumper_friction, g.friction[1], g.friction[2]]
        g.solref = [p.bumper_timeconst, p.bumper_dampratio]
    for name, kv, limit, force in (("vx", p.speed_gain, p.max_speed, p.max_force),
                                   ("vy", p.speed_gain, p.max_speed, p.max_force),
                                   ("yaw_rate", p.yaw_speed_gain, p.max_yaw_rate, p.max_yaw_torque)):
        act = spec.actuator(name)
        act.gainprm[0] = kv
        act.biasprm[2] = -kv
        act.ctrlrange = [-limit, limit]
        act.forcerange = [-force, force]
    return spec.compile()


@dataclass(frozen=True)
class Outcome:
    """A control step's outcome, arrays of shape (N,).

    reward, done, fill, failed, diverged follow :class:`zpolicy.plants.base.StepOutcome`.
    ``captured`` and ``lost`` are latched (true from the step they happen on);
    ``has_ball`` is this step's holding condition. ``robot_speed``,
    ``relative_speed`` (m/s) and ``ball_distance`` (m, d of the module docstring)
    are measured after the step.
    """

    reward: np.ndarray
    done: np.ndarray
    fill: np.ndarray
    failed: np.ndarray
    diverged: np.ndarray
    captured: np.ndarray
    lost: np.ndarray
    has_ball: np.ndarray
    robot_speed: np.ndarray
    relative_speed: np.ndarray
    ball_distance: np.ndarray


class BallInterception:
    """The ball-interception plant: a value that makes :class:`BallInterceptionBatch` es.

    Start states are rows (d,) or (d, bearing): the ball at rest at distance d
    (m, see the module docstring) and bearing (rad, 0 = straight ahead, positive
    to the robot's left) from a robot at the origin heading along +x.
    """

    n_inputs = 1

    def __init__(self, params: BallInterceptionParams | None = None):
        self.params = params or BallInterceptionParams()
        self.model = build_model(self.params)
        bumper = self.model.geom("bumper")
        arm = self.model.geom("arm_left")
        self.bumper_x = float(bumper.pos[0] + bumper.size[0])
        self.mouth_half_width = float(arm.pos[1] - arm.size[1])
        if not np.isclose(self.bumper_x, _BUMPER_X):
            raise RuntimeError(f"{XML_PATH.name} puts the bumper face at {self.bumper_x} m, the code expects "
                               f"{_BUMPER_X} m")
        # Centre distance at which the ball touches the bumper face (d = 0).
        self.touch_distance = self.bumper_x + self.params.ball_radius

    def __reduce__(self):
        # MjModel is rebuilt from the parameters, so the plant pickles to worker processes.
        return (BallInterception, (self.params,))

    @property
    def control_period(self) -> float:
        return self.params.control_period

    def batch(self, n_sims: int, nthread: int = 1) -> "BallInterceptionBatch":
        return BallInterceptionBatch(self, n_sims, nthread)

    def default_starts(self, n_sims: int) -> np.ndarray:
        """(n_sims, 1) rows of ``start_distance``: the ball at rest straight ahead."""
        return np.full((int(n_sims), 1), self.params.start_distance)

    def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int):
        """Additive noise on the estimated distance, (n_trials, horizon, 1), or None if noise-free.

        Notes
        -----
        n = sigma xi + o s m (1 + w) / 2 with xi ~ N(0, 1), o ~ Bernoulli(p),
        s = +-1 equally likely, w ~ U(0, 1), sigma = ``sensor_noise_std``,
        p = ``outlier_probability``, m = ``outlier_magnitude``. All four are drawn
        for every entry, so a seed gives the same Gaussian part whatever p is.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        for name, v in (("n_trials", n_trials), ("horizon", horizon)):
            if int(v) != v or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v}")
        p = self.params
        outliers_on = p.outlier_probability > 0 and p.outlier_magnitude > 0
        if p.sensor_noise_std == 0 and not outliers_on:
            return None
        shape = (int(n_trials), int(horizon), 1)
        gauss = rng.standard_normal(shape)
        is_outlier = rng.random(shape) < p.outlier_probability
        sign = np.where(rng.random(shape) < 0.5, -1.0, 1.0)
        size = p.outlier_magnitude * (1.0 + rng.random(shape)) / 2.0
        return p.sensor_noise_std * gauss + np.where(is_outlier, sign * size, 0.0)


class BallInterceptionBatch:
    """N ball interceptions stepped in lockstep by ``mujoco.batch.Batch``.

    The episode bookkeeping (holding counter, capture, loss, divergence) is
    updated once per :meth:`apply`; :meth:`outcome` returns it and may be called
    any number of times.
    """

    n_inputs = 1

    def __init__(self, plant: BallInterception, n_sims: int, nthread: int = 1):
        if int(n_sims) != n_sims or n_sims < 1:
            raise ValueError(f"n_sims must be an int >= 1, got {n_sims}")
        self.plant = plant
        self.params = plant.params
        self.n_sims = int(n_sims)
        self.sim = mjbatch.Batch(plant.model, self.n_sims, nthread=nthread)
        self.qpos = self.sim.bind("qpos")  # robot x, y, yaw; ball x, y, z, quaternion
        self.qvel = self.sim.bind("qvel")  # robot vx, vy, yaw rate; ball linear (world), angular
        self.ctrl = self.sim.bind("ctrl")  # vx, vy targets (world), yaw-rate target
        self._touch = plant.touch_distance
        self._lateral = plant.mouth_half_width - self.params.ball_radius + self.params.capture_gap
        self._started = False

    def reset(self, starts) -> None:
        p = self.params
        starts = np.asarray(starts, dtype=float)
        if starts.ndim != 2 or starts.shape[0] != self.n_sims or starts.shape[1] not in (1, 2):
            raise ValueError(f"starts must be ({self.n_sims}, 1) rows (d,) or ({self.n_sims}, 2) rows "
                             f"(d, bearing), got shape {starts.shape}")
        if not np.all(np.isfinite(starts)):
            raise ValueError("starts contain NaN or inf")
        d = starts[:, 0]
        bearing = starts[:, 1] if starts.shape[1] == 2 else np.zeros(self.n_sims)
        if np.any(d < 0):
            raise ValueError(f"starts: ball distance d must be >= 0 (ball outside the robot), got min {d.min()}")
        # Off the mouth's axis a ball closer than 0.12 m could overlap the chassis or an arm.
        if np.any((d < 0.12) & (np.abs(bearing) > 0.05)):
            raise ValueError("starts: a ball off the mouth's axis (|bearing| > 0.05 rad) must be at d >= 0.12 m")
        centre = d + self._touch
        if np.any(centre >= p.lose_distance):
            raise ValueError(f"starts: centre distance d + {self._touch:.2f} m must be < lose_distance "
                             f"{p.lose_distance}, got max {centre.max()}")
        self.sim.reset()
        self.qpos[:] = 0.0
        self.qpos[:, 3] = centre * np.cos(bearing)
        self.qpos[:, 4] = centre * np.sin(bearing)
        self.qpos[:, 5] = p.ball_radius
        self.qpos[:, 6] = 1.0
        self.qvel[:] = 0.0
        self.ctrl[:] = 0.0
        n = self.n_sims
        self.ball_start = self.qpos[:, 3:5].copy()
        self.steps = 0
        self.hold_count = np.zeros(n, dtype=int)
        self.capture_step = np.full(n, -1)
        self.ended = np.zeros(n, dtype=bool)
        self.captured = np.zeros(n, dtype=bool)
        self.lost = np.zeros(n, dtype=bool)
        self.diverged = np.zeros(n, dtype=bool)
        self.fill = np.zeros(n)
        self._bad_control = np.zeros(n, dtype=bool)
        zeros = np.zeros(n)
        self._outcome = Outcome(zeros, self.ended.copy(), zeros, self.ended.copy(), self.ended.copy(),
                                self.ended.copy(), self.ended.copy(), self.ended.copy(), zeros, zeros,
                                self.ball_distance())
        self._started = True

    def _check_started(self):
        if not self._started:
            raise RuntimeError("call reset(starts) before stepping the batch")

    def ball_distance(self) -> np.ndarray:
        """True ball distance d (N,), m."""
        rel = self.qpos[:, 3:5] - self.qpos[:, 0:2]
        return np.hypot(rel[:, 0], rel[:, 1]) - self._touch

    def robot_speed(self) -> np.ndarray:
        """Planar speed of the robot (N,), m/s."""
        return np.hypot(self.qvel[:, 0], self.qvel[:, 1])

    def ball_speed(self) -> np.ndarray:
        """Planar speed of the ball centre (N,), m/s."""
        return np.hypot(self.qvel[:, 3], self.qvel[:, 4])

    def controller_inputs(self, sensor_noise=None) -> np.ndarray:
        """e = d + n, shape (N, 1); ``sensor_noise`` is n, (N, 1), or None."""
        self._check_started()
        d = self.ball_distance()[:, None]
        if sensor_noise is None:
            return d
        sensor_noise = np.asarray(sensor_noise, dtype=float)
        if sensor_noise.shape != (self.n_sims, 1):
            raise ValueError(f"sensor_noise must have shape ({self.n_sims}, 1), got {sensor_noise.shape}")
        return d + sensor_noise

    def apply(self, u) -> None:
        """Drive at speed u (N,) towards the ball for one control period, heading on the ball."""
        self._check_started()
        p = self.params
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (self.n_sims,):
            raise ValueError(f"u must have shape ({self.n_sims},), got {np.shape(u)}")
        bad = ~np.isfinite(u)
        self._bad_control = bad
        u = np.clip(np.where(bad, 0.0, u), -p.max_speed, p.max_speed)
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = self.qpos[:, 3:5] - self.qpos[:, 0:2]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            scale = np.where(dist > 1e-9, u / np.maximum(dist, 1e-9), 0.0)
            bearing = np.arctan2(rel[:, 1], rel[:, 0])
            heading_error = np.angle(np.exp(1j * (bearing - self.qpos[:, 2])))
            targets = np.stack([rel[:, 0] * scale, rel[:, 1] * scale,
                                np.clip(p.yaw_gain * heading_error, -p.max_yaw_rate, p.max_yaw_rate)], axis=1)
        # A simulation already blown up gets zero targets rather than NaN.
        self.ctrl[:] = np.where(np.isfinite(targets), targets, 0.0)
        self.sim.step(nstep=p.substeps)
        self.steps += 1
        self._update()

    def _update(self) -> None:
        p = self.params
        qpos, qvel = self.qpos, self.qvel
        with np.errstate(invalid="ignore", over="ignore"):
            finite = np.all(np.isfinite(qpos), axis=1) & np.all(np.isfinite(qvel), axis=1)
            exploding = np.any(np.abs(qvel) > p.divergence_speed, axis=1) | (qpos[:, 5] < 0.5 * p.ball_radius)
            # A simulation MuJoCo stopped stepping (its warnings rose) counts as diverged too.
            diverged_now = ~finite | exploding | unstable_mask(self.sim) | self._bad_control
            rel = qpos[:, 3:5] - qpos[:, 0:2]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            cos, sin = np.cos(qpos[:, 2]), np.sin(qpos[:, 2])
            along = rel[:, 0] * cos + rel[:, 1] * sin
            lateral = -rel[:, 0] * sin + rel[:, 1] * cos
            relative_speed = np.hypot(qvel[:, 3] - qvel[:, 0], qvel[:, 4] - qvel[:, 1])
            # in front of the robot (along > 0), at the back of the mouth, between the arms
            in_mouth = (along > 0) & (along - self._touch <= p.capture_gap) & (np.abs(lateral) <= self._lateral)
            has_ball = in_mouth & (relative_speed <= p.capture_speed) & ~diverged_now
            travel = np.hypot(qpos[:, 3] - self.ball_start[:, 0], qpos[:, 4] - self.ball_start[:, 1])
            lost_now = ~diverged_now & ((dist > p.lose_distance) | (travel > p.max_ball_travel))
        self.hold_count = np.where(has_ball, self.hold_count + 1, 0)
        active = ~self.ended
        captured_now = active & (self.hold_count >= p.capture_steps) & ~lost_now & ~diverged_now
        lost_now &= active
        diverged_now &= active
        reward = np.where(captured_now, -p.final_reward_scale * np.where(captured_now, relative_speed, 0.0), -1.0)
        reward = np.where(active, reward, self.fill)
        self.capture_step = np.where(captured_now, self.steps - 1, self.capture_step)
        self.captured |= captured_now
        self.lost |= lost_now
        self.diverged |= diverged_now
        self.fill = np.where(active & (lost_now | diverged_now), -1.0, self.fill)
        self.ended = self.captured | self.lost | self.diverged
        failed = self.lost | self.diverged
        with np.errstate(invalid="ignore"):
            robot_speed = np.where(finite, self.robot_speed(), np.nan)
        self._outcome = Outcome(reward, self.ended.copy(), self.fill.copy(), failed, self.diverged.copy(),
                                self.captured.copy(), self.lost.copy(), has_ball, robot_speed,
                                relative_speed, dist - self._touch)

    def outcome(self) -> Outcome:
        self._check_started()
        return self._outcome

    def state(self) -> np.ndarray:
        """(N, 19): qpos (robot x, y, yaw, ball x, y, z, quaternion) then qvel (robot 3, ball 6)."""
        return np.concatenate([self.qpos, self.qvel], axis=1)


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
        return float(self.rewards.sum())


def teleoperator_demo(plant: BallInterception, rng: np.random.Generator, *, start_distance: float | None = None,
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
    start_distance : float, optional
        Ball distance d at the start, m; default ``plant.params.start_distance``.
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
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    args = {"cruise_speed": cruise_speed, "creep_speed": creep_speed, "brake_gain": brake_gain,
            "hand_rate": hand_rate, "jitter_time": jitter_time, "max_time": max_time}
    for name, v in args.items():
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v}")
    for name, v in (("reaction_delay", reaction_delay), ("jitter_std", jitter_std)):
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name} must be finite and >= 0, got {v}")
    dt = plant.control_period
    d0 = plant.params.start_distance if start_distance is None else float(start_distance)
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
