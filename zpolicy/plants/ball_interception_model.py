"""The ball-interception model: parameters, the compiled MJCF and the bumper's restitution.

:mod:`zpolicy.plants.ball_interception` holds the plant and its batches and
re-exports everything here; the task's conventions are in its docstring.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .base import check_params

__all__ = ["BallInterceptionParams", "build_model", "restitution", "XML_PATH", "BUMPER_X"]

XML_PATH = Path(__file__).with_name("ball_interception.xml")
_ROBOT_GEOMS = ("chassis", "bumper", "arm_left", "arm_right")
# Footprint of the chassis box (m), for the yaw inertia of a uniform box.
_ROBOT_LENGTH, _ROBOT_WIDTH = 0.40, 0.50
# x of the bumper face in the robot frame (m), as in the XML; checked when the plant is built.
BUMPER_X = 0.22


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
    capture_gap: float = 0.03
    capture_speed: float = 0.2
    capture_steps: int = 3
    final_reward_scale: float = 10.0
    lose_distance: float = 4.0
    max_ball_travel: float = 1.0
    divergence_speed: float = 50.0

    def __post_init__(self):
        check_params(self, "ball-interception",
                     positive=("robot_mass", "max_speed", "max_force", "speed_gain", "max_yaw_rate",
                               "max_yaw_torque", "yaw_speed_gain", "yaw_gain", "ball_mass", "ball_radius",
                               "bumper_timeconst", "bumper_dampratio", "control_period", "capture_gap",
                               "capture_speed", "lose_distance", "max_ball_travel", "divergence_speed"),
                     nonnegative=("ball_friction", "ball_torsional_friction", "ball_rolling_friction",
                                  "bumper_friction", "sensor_noise_std", "outlier_magnitude", "final_reward_scale"),
                     integers=("substeps", "capture_steps"))
        if not 0.0 <= self.outlier_probability <= 1.0:
            raise ValueError(f"ball-interception parameter outlier_probability must be in [0, 1], "
                             f"got {self.outlier_probability}")
        if not 0.05 < self.ball_radius < 0.13:
            raise ValueError(f"ball-interception parameter ball_radius must be in (0.05, 0.13) m to meet the "
                             f"bumper and fit the 0.26 m mouth, got {self.ball_radius}")
        if self.bumper_timeconst < 2 * self.control_period / self.substeps:
            raise ValueError(f"ball-interception parameter bumper_timeconst must be >= 2 timesteps "
                             f"({2 * self.control_period / self.substeps:.4g} s), got {self.bumper_timeconst}")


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
