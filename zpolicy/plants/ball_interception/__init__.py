"""RoboCup ball interception (paper section V-B) on MuJoCo: drive to a ball at rest and get it.

Physics: ``ball_interception.xml`` beside this file, a 30 kg holonomic base with
a dribbling mouth (bumper, two short arms and, unless ``dribbler`` is False, two
driven rollers that pull the ball in with backspin as MSL dribblers do) and a
size-5 ball that rolls with rolling friction and bounces off the bumper. Task: from
a ball at rest ahead (2 m in the paper), get the ball into the mouth and keep it
there, moving with the robot.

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
    ``capture_rule`` "dribbler" (the default): the ball touches both rollers (MuJoCo
    contacts, read by the model's contact sensors, which describe the state one
    physics substep before the end of the control step) and its planar speed
    relative to the robot's translation is at most ``capture_speed``.
    "proximity" (the rule before the dribbler): the ball centre is at most
    ``capture_gap`` from touching the bumper, within the mouth laterally, with that
    relative speed. Either must hold for ``capture_steps`` consecutive control steps.
Kept
    :meth:`BallInterception.keep_test`: from the state at capture the robot drives
    on, forward and turning; the ball is kept if it touches both rollers after
    every control step.
Reward (eq. 68 plus the final reward of V-B)
    -1 per control step without the ball. At the step the ball is captured the
    reward is the final reward ``-final_reward_scale * |v_robot - v_ball|``
    (planar velocity vectors, m/s) and the episode ends with fill 0. The ball is
    lost, a failure with fill -1, when it is farther than ``lose_distance`` from
    the robot or has been pushed more than ``max_ball_travel`` from where it lay
    (an MSL ball shoved a metre away is the opponent's). A non-finite or exploding
    state, or a non-finite control, is a diverged failure (reward -1, fill -1).

One module of about 490 lines on purpose: its job is one plant (its parameters, its MJCF, its batch
and its outcome rule), and the outcome rule above is the paper's, stated once beside the code that
applies it; splitting the batch from the plant would split one rule over two files.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .model import (
    BUMPER_X,
    ROLLER_RADIUS,
    XML_PATH,
    BallInterceptionParams,
    build_model,
    restitution,
    roller_frames,
)
from ..base import MujocoBatch, MujocoPlant, unstable_mask

__all__ = [
    "BallInterception",
    "BallInterceptionBatch",
    "BallInterceptionParams",
    "Outcome",
    "build_model",
    "restitution",
    "roller_frames",
]


@dataclass(frozen=True)
class Outcome:
    """A control step's outcome, arrays of shape (N,).

    reward, done, fill, failed, diverged follow :class:`zpolicy.plants.base.StepOutcome`.
    ``captured`` and ``lost`` are latched (true from the step they happen on);
    ``has_ball`` is this step's holding condition (of ``capture_rule``). ``robot_speed``,
    ``relative_speed`` (m/s) and ``ball_distance`` (m, d of the module docstring)
    are measured after the step; ``in_contact`` is true where the ball touches both
    rollers (always false without the dribbler).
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
    in_contact: np.ndarray


class BallInterceptionBatch(MujocoBatch):
    """N ball interceptions stepped in lockstep by ``mujoco.batch.Batch``.

    The episode bookkeeping (holding counter, capture, loss, divergence) is
    updated once per :meth:`apply`; :meth:`outcome` returns it and may be called
    any number of times.
    """

    n_inputs = 1
    plant: BallInterception

    def __init__(self, plant: BallInterception, n_sims: int, nthread: int = 1):
        # qpos: robot x, y, yaw; [left arm slide, left roller, right arm slide, right roller;] ball x,
        # y, z, quaternion. qvel likewise, ball linear (world) then angular. ctrl: vx, vy targets
        # (world), yaw-rate target[, roller speed targets]. Bracketed entries: with the dribbler only.
        super().__init__(plant, n_sims, nthread)
        self._touch = plant.touch_distance
        self._lateral = plant.mouth_half_width - self.params.ball_radius + self.params.capture_gap
        bq, bv = plant.ball_qpos, plant.ball_qvel
        self._ball_xy, self._ball_vxy = slice(bq, bq + 2), slice(bv, bv + 2)
        self._ball_z, self._ball_w = bq + 2, bq + 3
        # dofs checked against divergence_speed: the robot's and the ball's (not the spinning rollers')
        self._checked_dofs = np.r_[0:3, bv : bv + 6]
        self._contacts = self.sim.bind("sensordata") if self.params.dribbler else None
        self._started = False

    def reset(self, starts: ArrayLike) -> None:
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
        self.qpos[:] = 0.0  # the rollers at rest, at angle 0
        self.qpos[:, self._ball_xy.start] = centre * np.cos(bearing)
        self.qpos[:, self._ball_xy.start + 1] = centre * np.sin(bearing)
        self.qpos[:, self._ball_z] = p.ball_radius
        self.qpos[:, self._ball_w] = 1.0
        self.qvel[:] = 0.0
        self.ctrl[:] = 0.0
        self._rollers_on()
        self._restart_bookkeeping()

    def _restart_bookkeeping(self) -> None:
        n = self.n_sims
        self.ball_start = self.qpos[:, self._ball_xy].copy()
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
                                self.ball_distance(), self.ended.copy())
        self._started = True

    def _rollers_on(self) -> None:
        """Roller speed targets (rad/s) for the rollers' surface speed ``roller_speed``."""
        if self.params.dribbler:
            self.ctrl[:, 3:5] = self.params.roller_speed / self.plant.roller_radius

    def _check_started(self) -> None:
        if not self._started:
            raise RuntimeError("call reset(starts) before stepping the batch")

    def ball_distance(self) -> np.ndarray:
        """True ball distance d (N,), m."""
        rel = self.qpos[:, self._ball_xy] - self.qpos[:, 0:2]
        return np.hypot(rel[:, 0], rel[:, 1]) - self._touch

    def in_contact(self) -> np.ndarray:
        """Bool (N,): the ball touches both rollers (all False without the dribbler).

        MuJoCo's contacts at the start of the last physics substep (the contact sensors are
        computed with the forward dynamics of each substep).
        """
        if self._contacts is None:
            return np.zeros(self.n_sims, dtype=bool)
        return (self._contacts[:, 0] > 0) & (self._contacts[:, 1] > 0)

    def robot_speed(self) -> np.ndarray:
        """Planar speed of the robot (N,), m/s."""
        return np.hypot(self.qvel[:, 0], self.qvel[:, 1])

    def ball_speed(self) -> np.ndarray:
        """Planar speed of the ball centre (N,), m/s."""
        v = self.qvel[:, self._ball_vxy]
        return np.hypot(v[:, 0], v[:, 1])

    def controller_inputs(self, sensor_noise: ArrayLike | None = None) -> np.ndarray:
        """e = d + n, shape (N, 1); ``sensor_noise`` is n, (N, 1), or None."""
        self._check_started()
        d = self.ball_distance()[:, None]
        if sensor_noise is None:
            return d
        sensor_noise = np.asarray(sensor_noise, dtype=float)
        if sensor_noise.shape != (self.n_sims, 1):
            raise ValueError(f"sensor_noise must have shape ({self.n_sims}, 1), got {sensor_noise.shape}")
        return d + sensor_noise

    def apply(self, u: ArrayLike) -> None:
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
            rel = self.qpos[:, self._ball_xy] - self.qpos[:, 0:2]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            scale = np.where(dist > 1e-9, u / np.maximum(dist, 1e-9), 0.0)
            bearing = np.arctan2(rel[:, 1], rel[:, 0])
            heading_error = np.angle(np.exp(1j * (bearing - self.qpos[:, 2])))
            targets = np.stack([rel[:, 0] * scale, rel[:, 1] * scale,
                                np.clip(p.yaw_gain * heading_error, -p.max_yaw_rate, p.max_yaw_rate)], axis=1)
        # A simulation already blown up gets zero targets rather than NaN.
        self.ctrl[:, 0:3] = np.where(np.isfinite(targets), targets, 0.0)
        self.sim.step(nstep=p.substeps)
        self.steps += 1
        self._update()

    def _update(self) -> None:
        p = self.params
        qpos, qvel = self.qpos, self.qvel
        with np.errstate(invalid="ignore", over="ignore"):
            finite = np.all(np.isfinite(qpos), axis=1) & np.all(np.isfinite(qvel), axis=1)
            checked = qvel if self._contacts is None else qvel[:, self._checked_dofs]
            exploding = np.any(np.abs(checked) > p.divergence_speed, axis=1) \
                | (qpos[:, self._ball_z] < 0.5 * p.ball_radius)
            # A simulation MuJoCo stopped stepping (its warnings rose) counts as diverged too.
            diverged_now = ~finite | exploding | unstable_mask(self.sim) | self._bad_control
            ball, ball_v = qpos[:, self._ball_xy], qvel[:, self._ball_vxy]
            rel = ball - qpos[:, 0:2]
            dist = np.hypot(rel[:, 0], rel[:, 1])
            relative_speed = np.hypot(ball_v[:, 0] - qvel[:, 0], ball_v[:, 1] - qvel[:, 1])
            in_contact = self.in_contact()
            if p.capture_rule == "dribbler":
                held = in_contact
            else:
                cos, sin = np.cos(qpos[:, 2]), np.sin(qpos[:, 2])
                along = rel[:, 0] * cos + rel[:, 1] * sin
                lateral = -rel[:, 0] * sin + rel[:, 1] * cos
                # in front of the robot (along > 0), at the back of the mouth, between the arms
                held = (along > 0) & (along - self._touch <= p.capture_gap) & (np.abs(lateral) <= self._lateral)
            has_ball = held & (relative_speed <= p.capture_speed) & ~diverged_now
            travel = np.hypot(ball[:, 0] - self.ball_start[:, 0], ball[:, 1] - self.ball_start[:, 1])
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
                                relative_speed, dist - self._touch, in_contact)

    def outcome(self) -> Outcome:
        self._check_started()
        return self._outcome

    def state(self) -> np.ndarray:
        """Physical state (N, nq + nv), everything needed to resume the physics (:meth:`set_state`).

        With the dribbler (N, 27): qpos (14: robot x, y, yaw; left arm slide, left roller angle,
        right arm slide, right roller angle; ball x, y, z, quaternion) then qvel (13: robot vx, vy,
        yaw rate; the four dribbler joints' speeds; ball linear (world) 3, angular 3). Without it
        (N, 19): the same without the dribbler's entries. ``plant.ball_qpos`` and
        ``plant.ball_qvel`` locate the ball's entries.
        """
        return super().state()

    def set_state(self, states: ArrayLike) -> None:
        """Put simulation i in state ``states[i]`` (rows as :meth:`state` returns), rollers driven.

        The episode bookkeeping restarts (step 0, nothing captured, the ball's start where it is now).

        Parameters
        ----------
        states : array_like, shape (N, nq + nv)
            Finite rows.

        Raises
        ------
        ValueError
            If ``states`` has the wrong shape or a non-finite entry.
        """
        states = np.asarray(states, dtype=float)
        width = self.qpos.shape[1] + self.qvel.shape[1]
        if states.shape != (self.n_sims, width):
            raise ValueError(f"states must have shape ({self.n_sims}, {width}) (rows of state()), got {states.shape}")
        if not np.all(np.isfinite(states)):
            raise ValueError("states contain NaN or inf")
        self.sim.reset()
        nq = self.qpos.shape[1]
        self.qpos[:] = states[:, :nq]
        self.qvel[:] = states[:, nq:]
        self.ctrl[:] = 0.0
        self._rollers_on()
        self._restart_bookkeeping()

    def drive(self, speed: ArrayLike, yaw_rate: ArrayLike) -> None:
        """One control period driving forward along the heading at ``speed`` (m/s) and turning at ``yaw_rate``.

        The rollers stay driven; nothing of the episode's bookkeeping changes (see :meth:`in_contact`).
        Both are clipped to the plant's limits.
        """
        self._check_started()
        p = self.params
        speed = float(np.clip(speed, -p.max_speed, p.max_speed))
        yaw = self.qpos[:, 2]
        self.ctrl[:, 0] = speed * np.cos(yaw)
        self.ctrl[:, 1] = speed * np.sin(yaw)
        self.ctrl[:, 2] = float(np.clip(yaw_rate, -p.max_yaw_rate, p.max_yaw_rate))
        self.sim.step(nstep=p.substeps)


class BallInterception(MujocoPlant):
    """The ball-interception plant: a value that makes :class:`BallInterceptionBatch` es.

    Start states are rows (d,) or (d, bearing): the ball at rest at distance d
    (m, see the module docstring) and bearing (rad, 0 = straight ahead, positive
    to the robot's left) from a robot at the origin heading along +x.

    Parameters
    ----------
    params : BallInterceptionParams, optional
        Default ``BallInterceptionParams()``.

    Attributes
    ----------
    bumper_x, mouth_half_width : float
        x of the bumper face and lateral clearance of the arms in the robot frame, m.
    touch_distance : float
        Centre distance at which the ball touches the bumper face (d = 0), m.
    roller_radius : float
        m (the dribbler's rollers; set even without them).
    ball_qpos, ball_qvel : int
        Index of the ball's first entry in qpos (x) and qvel (vx): 7 and 7 with the
        dribbler, 3 and 3 without. A state row's qvel part starts at ``model.nq``.
    """

    n_inputs = 1
    params_class = BallInterceptionParams
    batch_class = BallInterceptionBatch
    build_model = staticmethod(build_model)
    if TYPE_CHECKING:  # batch_class's batches
        def batch(self, n_sims: int, nthread: int = 1) -> BallInterceptionBatch: ...

    def __init__(self, params: BallInterceptionParams | None = None):
        super().__init__(params)
        bumper = self.model.geom("bumper")
        arm = self.model.geom("arm_left")
        self.bumper_x = float(bumper.pos[0] + bumper.size[0])
        self.mouth_half_width = float(arm.pos[1] - arm.size[1])
        if not np.isclose(self.bumper_x, BUMPER_X):
            raise RuntimeError(f"{XML_PATH.name} puts the bumper face at {self.bumper_x} m, the code expects "
                               f"{BUMPER_X} m")
        # Centre distance at which the ball touches the bumper face (d = 0).
        self.touch_distance = self.bumper_x + self.params.ball_radius
        self.roller_radius = ROLLER_RADIUS
        ball = self.model.joint("ball")
        self.ball_qpos, self.ball_qvel = int(ball.qposadr[0]), int(ball.dofadr[0])

    def keep_test(self, states: ArrayLike, duration: float | None = None, speed: float | None = None,
                  yaw_rate: float | None = None, nthread: int = 1) -> np.ndarray:
        """Whether the dribbler keeps the ball while the robot drives on from each state.

        A fresh batch is put in each row of ``states`` (e.g. ``Episodes.final_state``, the state at
        capture) and drives forward along its heading at ``speed`` while turning at ``yaw_rate``,
        rollers driven, for ``duration``; a row is kept if the ball touches both rollers after every
        control step (the hold condition of the "dribbler" capture rule without its speed bound).

        Parameters
        ----------
        states : array_like, shape (N, nq + nv)
            Rows of :meth:`BallInterceptionBatch.state`. A row with a NaN or inf (a diverged
            episode) is not kept.
        duration : float, optional
            s, > 0, rounded to whole control steps (at least one). Default ``params.keep_time``.
        speed : float, optional
            m/s, >= 0, clipped to ``max_speed``. Default ``params.keep_speed``.
        yaw_rate : float, optional
            rad/s, positive to the left, clipped to ``max_yaw_rate``. Default ``params.keep_yaw_rate``.
        nthread : int
            Threads of the batch.

        Returns
        -------
        kept : ndarray of bool, shape (N,)

        Raises
        ------
        ValueError
            Without the dribbler (nothing holds the ball), for ``states`` of the wrong shape, or an
            argument out of range (naming it).
        """
        p = self.params
        if not p.dribbler:
            raise ValueError("keep_test needs the dribbler (params.dribbler=True): without rollers nothing holds "
                             "the ball")
        duration = p.keep_time if duration is None else duration
        speed = p.keep_speed if speed is None else speed
        yaw_rate = p.keep_yaw_rate if yaw_rate is None else yaw_rate
        for name, v, ok, what in (("duration", duration, lambda v: v > 0, "> 0"),
                                  ("speed", speed, lambda v: v >= 0, ">= 0"),
                                  ("yaw_rate", yaw_rate, lambda v: True, "a number")):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(v) or not ok(v):
                raise ValueError(f"{name} must be finite and {what}, got {v!r}")
        states = np.asarray(states, dtype=float)
        width = self.model.nq + self.model.nv
        if states.ndim != 2 or states.shape[1] != width or states.shape[0] < 1:
            raise ValueError(f"states must have shape (N >= 1, {width}) (rows of the batch's state()), "
                             f"got {states.shape}")
        finite = np.all(np.isfinite(states), axis=1)
        batch = self.batch(states.shape[0], nthread)
        # a non-finite row is replaced by a harmless copy of a finite one (or zeros) and reported not kept
        fallback = states[np.argmax(finite)] if finite.any() else np.zeros(width)
        batch.set_state(np.where(finite[:, None], states, fallback))
        kept = finite.copy()
        for _ in range(max(1, int(round(duration / p.control_period)))):
            batch.drive(speed, yaw_rate)
            kept &= batch.in_contact() & ~unstable_mask(batch.sim)
        return kept

    def sample_sensor_noise(self, rng: np.random.Generator, n_trials: int, horizon: int) -> np.ndarray | None:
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
