<!--
  RoboCup middle-size-league ball interception (paper section V-B).

  Robot: a holonomic (omni-wheel) base, 30 kg, 0.8 m tall, 0.40 m x 0.50 m
  footprint. Its wheels are not modelled: two world-frame slides and a yaw hinge
  carry it, declared in that order so that the slides stay in the world frame
  whatever the heading. Velocity actuators stand for the wheel speed loops; their
  force limits bound the acceleration (90 N / 30 kg = 3 m/s^2, 20 N m / 1.0 kg m^2
  = 20 rad/s^2). The base never touches the floor (contype 2 / conaffinity 2 do
  not meet the floor's 1 / 1), so the slides alone hold it.

  Dribbling device: a bumper whose face is 0.22 m ahead of the base centre and
  two short arms, 0.07 m long (about a third of the ball diameter, as the MSL
  rules allow), with inner faces at y = +-0.13 m: a mouth 0.26 m wide for a
  0.22 m ball. A ball resting on the bumper face is held laterally to about
  +-0.03 m by the arm tips.

  Dribbler (removed by the plant when its parameter dribbler is False; numbers here are the defaults
  of ball_interception_model.BallInterceptionParams, which the plant writes in):
  two driven rollers above the ball's rear upper half, as the active ball handlers of MSL robots
  (Tech United, CAMBADA, Carpe Noctem; Kimura, Chikushi and Ishii, "Evaluation of the roller
  arrangements for the ball-dribbling mechanisms adopted by RoboCup teams", J. Robotics, Networking
  and Artificial Life 6(3), 2019: two rollers on the ball's upper half, set by each team). Each
  touches a ball resting on the bumper at 45 deg above its equator and 40 deg either side of the
  robot's axis: high enough to press the ball onto the floor, wide enough that the two contact
  normals centre it. A roller is a rubber-tyred wheel, a capsule of radius 0.03 m and 0.03 m
  long (0.1 kg), on a hinge whose axle makes its surface at the contact move back towards the
  robot and down (pure backspin), driven by a velocity actuator (target roller_speed / 0.03 rad/s,
  kv 0.01 N m s/rad: a 10 ms loop on the 1e-4 kg m^2 of rotor and gearbox, torque limit 0.15 N m,
  5 N at the tyre: more than the 2.2 N a ball needs to follow 3 m/s^2 of braking, rolling). The
  backspin makes the floor's friction, and the rollers', pull the ball against the bumper. Each
  roller rides on a sprung arm (a slide along the contact normal; stiffness roller_press /
  roller_preload = 30 N / 4 mm, critically damped; the dampers of real dribbler arms) whose rest
  position lies 4 mm inside a ball resting on the bumper: the rollers touch the ball for
  d < ~7 mm and press a held ball with ~15 N each. Roller-ball contacts are explicit pairs
  (contype/conaffinity 0: the rollers meet nothing else), condim 3, friction 1.0 (rubber on a
  ball's PU cover), solref (0.02 s, 1): a lossy tyre, critically damped, at MuJoCo's default time
  constant (6 substeps). Two contact sensors count the ball-roller contacts (the capture rule
  "dribbler" and keep_test read them).

  Ball: FIFA size 5 (radius 0.11 m, 0.43 kg, a thin shell: I = 2/3 m r^2) on a
  free joint. condim 6 with rolling friction 0.006 m gives a rolling deceleration
  of about mu_roll g / (r (1 + 2/3)) = 0.32 m/s^2. The ball has priority 1 over
  the floor (its friction and condim are used for ball-floor contacts); the
  robot's geoms have priority 2, so robot-ball contacts use the bumper's
  friction and its underdamped solref, which makes the ball bounce off.

  The Python plant (ball_interception.py) writes masses, the ball's size and
  friction, the actuator gains and limits, the bumper restitution and the
  timestep from its parameters, so the numbers here are only the defaults.

  Scenery, for zpolicy.render only: two lights and the camera "track", which follows the
  robot from behind on its left with a fixed orientation in the world (mode "trackcom":
  the robot body's subtree is the robot alone). Lights and cameras have no physics, so
  the simulation is bit for bit that of the model without them (tests/test_play.py).
-->
<mujoco model="ball_interception">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0033333333333333" gravity="0 0 -9.81" integrator="implicitfast"/>
  <visual>
    <!-- frames up to 1920 x 1080; the spot light's shadow map 1024 (MuJoCo's 4096 costs 0.1 s a frame in
         software OpenGL; the directional light's shadow over the infinite floor would speckle it) -->
    <global offwidth="1920" offheight="1080"/>
    <quality shadowsize="1024"/>
  </visual>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="0.2 0.3 -1" diffuse="0.6 0.6 0.6"
           castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" condim="3"
          friction="0.8 0.005 0.006" rgba="0.25 0.5 0.25 1"/>
    <body name="robot" pos="0 0 0">
      <joint name="robot_x" type="slide" axis="1 0 0"/>
      <joint name="robot_y" type="slide" axis="0 1 0"/>
      <joint name="robot_yaw" type="hinge" axis="0 0 1"/>
      <!-- uniform box 0.40 x 0.50 x 0.80 m of 30 kg -->
      <inertial pos="0 0 0.4" mass="30" diaginertia="2.225 2.0 1.025"/>
      <!-- the clips' view: the front (bumper, arms, rollers) from the right, far enough to hold the ball's start
           2.33 m ahead; a light chassis, blue rollers and the orange ball stand out on the green floor -->
      <camera name="track" mode="trackcom" pos="1.9 -3.3 1.9" xyaxes="0.972 0.236 0 -0.103 0.425 0.899"/>
      <light name="spot" mode="trackcom" pos="-1 -1.5 3" dir="0.5 0.5 -1" cutoff="60" diffuse="0.4 0.4 0.4"/>
      <geom name="chassis" type="box" size="0.2 0.25 0.38" pos="0 0 0.42" contype="2" conaffinity="2"
            priority="2" condim="3" friction="0.5 0.005 0.0001" solref="0.02 0.2" rgba="0.82 0.84 0.88 1"/>
      <geom name="bumper" type="box" size="0.01 0.13 0.06" pos="0.21 0 0.11" contype="2" conaffinity="2"
            priority="2" condim="3" friction="0.5 0.005 0.0001" solref="0.02 0.2" rgba="0.8 0.1 0.1 1"/>
      <geom name="arm_left" type="box" size="0.035 0.02 0.06" pos="0.255 0.15 0.11" contype="2"
            conaffinity="2" priority="2" condim="3" friction="0.5 0.005 0.0001" solref="0.02 0.2"
            rgba="0.8 0.1 0.1 1"/>
      <geom name="arm_right" type="box" size="0.035 0.02 0.06" pos="0.255 -0.15 0.11" contype="2"
            conaffinity="2" priority="2" condim="3" friction="0.5 0.005 0.0001" solref="0.02 0.2"
            rgba="0.8 0.1 0.1 1"/>
      <!-- dribbler rollers (removed by the plant for dribbler=False): pos and quat are those of a
           0.11 m ball; the plant recomputes them from ball_radius (roller_frames) -->
      <body name="roller_left" pos="0.25579 0.06227 0.20687" quat="0.54334 -0.68965 0.45253 0.15613">
        <joint name="arm_left_press" type="slide" axis="1 0 0" stiffness="7500" springref="0.004" damping="55"/>
        <joint name="roller_left" type="hinge" axis="0 0 1" armature="0.0001"/>
        <geom name="roller_left" type="capsule" size="0.03 0.015" contype="0" conaffinity="0" mass="0.1"
              rgba="0.1 0.45 1 1"/>
      </body>
      <body name="roller_right" pos="0.25579 -0.06227 0.20687" quat="0.68965 -0.54334 0.15613 0.45253">
        <joint name="arm_right_press" type="slide" axis="1 0 0" stiffness="7500" springref="0.004" damping="55"/>
        <joint name="roller_right" type="hinge" axis="0 0 1" armature="0.0001"/>
        <geom name="roller_right" type="capsule" size="0.03 0.015" contype="0" conaffinity="0" mass="0.1"
              rgba="0.1 0.45 1 1"/>
      </body>
    </body>
    <body name="ball" pos="2.33 0 0.11">
      <freejoint name="ball"/>
      <inertial pos="0 0 0" mass="0.43" diaginertia="0.0034687 0.0034687 0.0034687"/>
      <geom name="ball" type="sphere" size="0.11" contype="3" conaffinity="3" priority="1" condim="6"
            friction="0.8 0.005 0.006" rgba="1 0.5 0 1"/>
    </body>
  </worldbody>
  <actuator>
    <velocity name="vx" joint="robot_x" kv="300" ctrlrange="-3 3" forcerange="-90 90"/>
    <velocity name="vy" joint="robot_y" kv="300" ctrlrange="-3 3" forcerange="-90 90"/>
    <velocity name="yaw_rate" joint="robot_yaw" kv="10" ctrlrange="-6 6" forcerange="-20 20"/>
    <velocity name="roller_left" joint="roller_left" kv="0.01" ctrlrange="-100 100" forcerange="-0.15 0.15"/>
    <velocity name="roller_right" joint="roller_right" kv="0.01" ctrlrange="-100 100" forcerange="-0.15 0.15"/>
  </actuator>
  <contact>
    <pair name="roller_left" geom1="roller_left" geom2="ball" condim="3" friction="1 1 0.005 0.0001 0.0001"
          solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2"/>
    <pair name="roller_right" geom1="roller_right" geom2="ball" condim="3" friction="1 1 0.005 0.0001 0.0001"
          solref="0.02 1" solimp="0.9 0.95 0.001 0.5 2"/>
  </contact>
  <sensor>
    <contact name="roller_left" geom1="roller_left" geom2="ball" num="1" data="found" reduce="none"/>
    <contact name="roller_right" geom1="roller_right" geom2="ball" num="1" data="found" reduce="none"/>
  </sensor>
</mujoco>
