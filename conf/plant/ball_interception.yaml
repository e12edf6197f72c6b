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
dribbler: true                # two driven rollers on sprung arms at the mouth (false: the bumper alone, the old model)
roller_speed: 1.0             # m/s, roller surface speed (back and down at the contact: backspin)
roller_friction: 1.0          # rubber tyre on the ball's cover
roller_timeconst: 0.02        # s, roller-ball contact solref time constant (MuJoCo's default)
roller_dampratio: 1.0         # critically damped: a lossy rubber tyre
roller_preload: 0.004         # m, the arm spring's rest lies this far inside a ball resting on the bumper
roller_press: 30.0            # N, spring force of each arm at that ball (stiffness 7500 N/m)
capture_rule: dribbler        # dribbler: ball touching both rollers; proximity: within capture_gap of the bumper
capture_gap: 0.03             # m, ball surface within this of the mouth's back (proximity rule only)
capture_speed: 0.2            # m/s, relative speed below which the ball is held
capture_steps: 3              # consecutive control steps both must hold (0.1 s at 30 Hz)
keep_time: 1.5                # s, keep test after a capture: drive on this long ...
keep_speed: 1.0               # m/s, ... forward ...
keep_yaw_rate: 1.0            # rad/s, ... while turning (1 m/s^2 of centripetal acceleration)
final_reward_scale: 10.0      # final reward at capture: -scale * |v_robot - v_ball|
lose_distance: 4.0            # m, ball this far from the robot is lost
max_ball_travel: 1.0          # m, ball pushed this far from where it lay is lost
divergence_speed: 50.0        # m/s, any faster counts as a diverged simulation
