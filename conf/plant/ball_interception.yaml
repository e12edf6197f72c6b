# Omnidirectional robot and size-5 ball; fields of
# zpolicy.plants.ball_interception.BallInterceptionParams (its docstring has the details).
robot_mass: 30.0              # kg
max_speed: 3.0                # m/s, translational speed limit (the policy's output is clipped to it)
max_force: 90.0               # N per axis: bounds the acceleration to 3 m/s^2
speed_gain: 300.0             # N s/m of the velocity actuators (time constant 0.1 s)
max_yaw_rate: 6.0             # rad/s
max_yaw_torque: 20.0          # N m
yaw_speed_gain: 10.0          # N m s/rad of the yaw velocity actuator
yaw_gain: 4.0                 # 1/s, the fixed heading controller towards the ball
ball_mass: 0.43               # kg
ball_radius: 0.11             # m
ball_friction: 0.8            # sliding friction
ball_torsional_friction: 0.005
ball_rolling_friction: 0.006  # m: the ball slows by about 0.3 m/s^2
bumper_friction: 0.5
bumper_dampratio: 0.2         # contact damping ratio of the bumper (restitution about 0.5)
bumper_timeconst: 0.03        # s, contact stiffness time constant
control_period: 0.03333333333333333   # s (30 Hz)
substeps: 10                  # physics steps per control step
sensor_noise_std: 0.03        # m, Gaussian noise on the estimated distance
outlier_probability: 0.03     # per step
outlier_magnitude: 0.5        # m, largest outlier (drawn in +-[magnitude/2, magnitude])
capture_gap: 0.03             # m, ball surface within this of the mouth's back
capture_speed: 0.2            # m/s, relative speed below which the ball is held
capture_steps: 3              # consecutive control steps both must hold
final_reward_scale: 10.0      # final reward at capture: -scale * |v_robot - v_ball|
lose_distance: 4.0            # m, ball this far from the robot is lost
max_ball_travel: 1.0          # m, ball pushed this far from where it lay is lost
divergence_speed: 50.0        # m/s, any faster counts as a diverged simulation
