"""The ball-interception model: parameters, the compiled MJCF, the dribbler's geometry and the bumper's restitution.

:mod:`zpolicy.plants.ball_interception` holds the plant and its batches and
re-exports everything here; the task's conventions are in its docstring.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ..base import check_params

__all__ = ["BallInterceptionParams", "build_model", "restitution", "roller_frames", "XML_PATH", "BUMPER_X",
           "CAPTURE_RULES", "ROLLERS"]

XML_PATH = Path(__file__).with_name("ball_interception.xml")
_ROBOT_GEOMS = ("chassis", "bumper", "arm_left", "arm_right")
# Footprint of the chassis box (m), for the yaw inertia of a uniform box.
_ROBOT_LENGTH, _ROBOT_WIDTH = 0.40, 0.50
# x of the bumper face in the robot frame (m), as in the XML; checked when the plant is built.
BUMPER_X = 0.22
CAPTURE_RULES = ("dribbler", "proximity")
# The rollers' names: of their bodies, joints, geoms, actuators, contact pairs and contact sensors.
ROLLERS = ("roller_left", "roller_right")
_ARMS = ("arm_left_press", "arm_right_press")  # the rollers' sprung slides
# Dribbler geometry (see the XML's comment): the roller touches the ball, resting on the bumper, at
# ROLLER_ELEVATION above its equator and ROLLER_AZIMUTH either side of the robot's axis (rad).
ROLLER_RADIUS = 0.03
ROLLER_ELEVATION = np.radians(45.0)
ROLLER_AZIMUTH = np.radians(40.0)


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
    dribbler : bool
        The two driven dribbler rollers are present (True) or removed from the model
        (False: the bumper and arms alone, bit for bit the physics of the plant
        before the dribbler, with state rows of 19).
    roller_speed : float
        Surface speed of the rollers, m/s, >= 0 (the velocity actuators' target is
        roller_speed / 0.03 m rad/s). The surface at the contact moves back towards
        the robot and down, giving the ball backspin, so that the floor's friction
        and the rollers' pull it against the bumper. The motors' torque limit
        (0.15 N m, 5 N at the tyre, in the XML) bounds the pull; 1 m/s keeps the
        rollers pulling while the ball rolls at up to about 1 m/s relative to them.
    roller_friction : float
        Sliding friction of the roller-ball contacts, > 0 (1.0: a rubber tyre on a
        ball's polyurethane cover).
    roller_timeconst, roller_dampratio : float
        solref of the roller-ball contacts: time constant, s (>= 2 timesteps; 0.02 is
        MuJoCo's default), and damping ratio (1: critically damped, a lossy tyre;
        underdamped roller contacts chatter against the light sprung rollers).
    roller_preload, roller_press : float
        Each roller rides on a sprung arm (a slide along the contact normal, as the
        sprung or damped arms of MSL dribblers). Without a ball the spring holds the
        roller ``roller_preload`` m (in (0, 0.01]) beyond where it touches a ball
        resting against the bumper, so the rollers touch the ball for d below about
        1.76 ``roller_preload`` (7 mm by default: a ball 1 cm away is not touched);
        at the touching position the spring pushes with ``roller_press`` N (> 0;
        stiffness press / preload, damping critical for the roller's 0.1 kg). 30 N
        holds the ball through a 1 m/s, 1 rad/s turn (keep test); 10 N lost it.
    capture_rule : str
        ``"dribbler"``: the ball touches both rollers and its planar speed relative
        to the robot is at most ``capture_speed``; ``"proximity"``: the ball centre is
        within ``capture_gap`` of touching the bumper, between the arms, with that
        speed (the rule before the dribbler). ``"dribbler"`` needs ``dribbler``.
    capture_gap : float
        How far, m, the ball may be from touching the bumper (and how far beyond
        the arms' lateral clearance) and still count as in the mouth; proximity rule only.
    capture_speed : float
        Largest speed of the ball relative to the robot that still holds it, m/s.
    capture_steps : int
        Consecutive control steps of holding that make a capture.
    keep_time, keep_speed, keep_yaw_rate : float
        Defaults of :meth:`BallInterception.keep_test`: s of driving on after the
        capture, m/s forward and rad/s of turning meanwhile.
    final_reward_scale : float
        Final reward per m/s of |v_robot - v_ball| at capture.
    lose_distance : float
        The ball is lost beyond this centre distance from the robot, m.
    max_ball_travel : float
        The ball is lost when pushed farther than this from its start, m.
    divergence_speed : float
        Any joint speed above this (m/s or rad/s) counts as an exploding state.

    Notes
    -----
    The start (the ball's distance and bearing) belongs to the experiment, not
    the plant; :meth:`BallInterceptionBatch.reset` checks it against ``lose_distance``.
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
    dribbler: bool = True
    roller_speed: float = 1.0
    roller_friction: float = 1.0
    roller_timeconst: float = 0.02
    roller_dampratio: float = 1.0
    roller_preload: float = 0.004
    roller_press: float = 30.0
    capture_rule: str = "dribbler"
    capture_gap: float = 0.03
    capture_speed: float = 0.2
    capture_steps: int = 3
    keep_time: float = 1.5
    keep_speed: float = 1.0
    keep_yaw_rate: float = 1.0
    final_reward_scale: float = 10.0
    lose_distance: float = 4.0
    max_ball_travel: float = 1.0
    divergence_speed: float = 50.0

    def __post_init__(self) -> None:
        if not isinstance(self.dribbler, (bool, np.bool_)):
            raise ValueError(f"ball-interception parameter dribbler must be a bool, got {self.dribbler!r}")
        if self.capture_rule not in CAPTURE_RULES:
            raise ValueError(f"ball-interception parameter capture_rule must be one of {CAPTURE_RULES}, "
                             f"got {self.capture_rule!r}")
        if self.capture_rule == "dribbler" and not self.dribbler:
            raise ValueError("ball-interception parameter capture_rule 'dribbler' needs dribbler=True (the rule "
                             "reads the rollers' contacts); use capture_rule='proximity' without the dribbler")
        check_params(_Numeric(self, ("dribbler", "capture_rule")), "ball-interception",
                     positive=("robot_mass", "max_speed", "max_force", "speed_gain", "max_yaw_rate",
                               "max_yaw_torque", "yaw_speed_gain", "yaw_gain", "ball_mass", "ball_radius",
                               "bumper_timeconst", "bumper_dampratio", "control_period", "capture_gap",
                               "capture_speed", "lose_distance", "max_ball_travel", "divergence_speed",
                               "roller_friction", "roller_timeconst", "roller_dampratio", "roller_preload",
                               "roller_press", "keep_time"),
                     nonnegative=("ball_friction", "ball_torsional_friction", "ball_rolling_friction",
                                  "bumper_friction", "sensor_noise_std", "outlier_magnitude", "final_reward_scale",
                                  "roller_speed", "keep_speed"),
                     integers=("substeps", "capture_steps"))
        if self.roller_preload > 0.01:
            raise ValueError(f"ball-interception parameter roller_preload must be in (0, 0.01] m, got "
                             f"{self.roller_preload}")
        if self.roller_timeconst < 2 * self.control_period / self.substeps:
            raise ValueError(f"ball-interception parameter roller_timeconst must be >= 2 timesteps "
                             f"({2 * self.control_period / self.substeps:.4g} s), got {self.roller_timeconst}")
        if not 0.0 <= self.outlier_probability <= 1.0:
            raise ValueError(f"ball-interception parameter outlier_probability must be in [0, 1], "
                             f"got {self.outlier_probability}")
        if not 0.05 < self.ball_radius < 0.13:
            raise ValueError(f"ball-interception parameter ball_radius must be in (0.05, 0.13) m to meet the "
                             f"bumper and fit the 0.26 m mouth, got {self.ball_radius}")
        if self.bumper_timeconst < 2 * self.control_period / self.substeps:
            raise ValueError(f"ball-interception parameter bumper_timeconst must be >= 2 timesteps "
                             f"({2 * self.control_period / self.substeps:.4g} s), got {self.bumper_timeconst}")


class _Numeric:
    """The fields of a params dataclass but ``skip``, for :func:`check_params` (which wants numbers only)."""

    def __init__(self, params: BallInterceptionParams, skip: tuple[str, ...]) -> None:
        self.__dataclass_fields__ = {f.name: f for f in fields(params) if f.name not in skip}
        self._params = params

    def __getattr__(self, name: str) -> object:
        return getattr(self._params, name)


def restitution(dampratio: ArrayLike) -> np.ndarray:
    """Coefficient of restitution of a linear spring-damper contact of damping ratio ``dampratio`` < 1.

    e = exp(-pi zeta / sqrt(1 - zeta^2)). MuJoCo's soft contact is such a
    spring-damper only approximately (its impedance varies with penetration).
    """
    zeta = np.asarray(dampratio, dtype=float)
    return np.exp(-np.pi * zeta / np.sqrt(1.0 - zeta**2))


def roller_frames(ball_radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose of each roller in the robot frame, touching a ball that rests on the bumper, and the contact normal.

    Parameters
    ----------
    ball_radius : float
        m.

    Returns
    -------
    pos : ndarray, shape (2, 3)
        Roller centres (left, right), m.
    quat : ndarray, shape (2, 4)
        Roller orientations (w, x, y, z): the frame's z axis is the roller's axle, its x axis points
        from the roller centre to the ball centre.
    normal : ndarray, shape (2, 3)
        Unit vectors from the ball centre to the contact points.

    Notes
    -----
    The contact normal is n = (-cos el cos az, +-cos el sin az, sin el) with el = 45 deg and az = 40 deg;
    the roller centre is c + (r + R) n, c = (0.22 + r, 0, r) the ball centre and R = 0.03 m; the arm's
    slide moves it along -n (its frame's x axis).
    The axle is t x n with t the direction, in the plane of n and the robot's x axis, of the ball
    surface's velocity at the contact under pure backspin, t ~ (-n_z, 0, n_x): a positive joint speed
    w moves the roller's surface at the contact by w R t, back towards the robot and down.
    """
    centre = np.array([BUMPER_X + ball_radius, 0.0, ball_radius])
    pos, quat, normal = np.zeros((2, 3)), np.zeros((2, 4)), np.zeros((2, 3))
    ce, se = np.cos(ROLLER_ELEVATION), np.sin(ROLLER_ELEVATION)
    for i, side in enumerate((1.0, -1.0)):
        n = np.array([-ce * np.cos(ROLLER_AZIMUTH), side * ce * np.sin(ROLLER_AZIMUTH), se])
        t = np.array([-n[2], 0.0, n[0]])
        t /= np.linalg.norm(t)
        axle = np.cross(t, n)
        axle /= np.linalg.norm(axle)
        x = -n
        frame = np.stack([x, np.cross(axle, x), axle], axis=1)
        mujoco.mju_mat2Quat(quat[i], frame.ravel())
        pos[i] = centre + (ball_radius + ROLLER_RADIUS) * n
        normal[i] = n
    return pos, quat, normal


def build_model(params: BallInterceptionParams) -> mujoco.MjModel:
    """Compile ``ball_interception.xml`` with ``params`` written into the spec.

    With ``params.dribbler`` False the rollers (bodies, joints, actuators, contact pairs and
    sensors) are deleted from the spec before compiling: the model of the bumper and arms alone.
    """
    p = params
    spec = mujoco.MjSpec.from_file(str(XML_PATH))
    spec.option.timestep = p.control_period / p.substeps
    robot = spec.body("robot")
    robot.mass = p.robot_mass
    if p.dribbler:
        # the rollers ride on the robot: its total mass stays robot_mass
        robot.mass = p.robot_mass - sum(spec.geom(name).mass for name in ROLLERS)
        pos, quat, _ = roller_frames(p.ball_radius)
        speed = p.roller_speed / ROLLER_RADIUS
        stiffness = p.roller_press / p.roller_preload
        for i, name in enumerate(ROLLERS):
            body = spec.body(name)
            body.pos, body.quat = pos[i], quat[i]
            arm = spec.joint(_ARMS[i])
            arm.stiffness[0] = stiffness
            arm.springref = p.roller_preload
            arm.damping[0] = 2.0 * np.sqrt(stiffness * spec.geom(name).mass)  # critical
            pair = spec.pair(name)
            pair.friction = [p.roller_friction, p.roller_friction, pair.friction[2], pair.friction[3],
                             pair.friction[4]]
            pair.solref = [p.roller_timeconst, p.roller_dampratio]
            act = spec.actuator(name)
            act.ctrlrange = [-max(speed, 1.0), max(speed, 1.0)]
    else:
        for name in ROLLERS:
            spec.delete(spec.sensor(name))
            spec.delete(spec.pair(name))
            spec.delete(spec.actuator(name))
            spec.delete(spec.body(name))
    chassis = robot.mass  # the box's share of robot_mass
    izz = chassis * (_ROBOT_LENGTH**2 + _ROBOT_WIDTH**2) / 12.0
    robot.inertia = [chassis * (_ROBOT_WIDTH**2 + 0.8**2) / 12.0, chassis * (_ROBOT_LENGTH**2 + 0.8**2) / 12.0, izz]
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
