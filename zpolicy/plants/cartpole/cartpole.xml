<!--
  Cart-pole of Barto, Sutton & Anderson (1983): cart 1.0 kg, pole 0.1 kg, uniform
  rod of length 1 m (half-length 0.5 m), g = 9.8, force limited to +-10 N.
  The Python plant (cartpole.py) writes masses, lengths, gravity, timestep and the
  force limit from its parameters, so the numbers here are only the defaults.
  No contacts, no constraints: failure (|x| > 2.4 m, |angle| > 0.7 rad) is checked
  in Python. The hinge angle is positive when the pole leans towards +x.

  Scenery, for zpolicy.render only: a floor, a backdrop, the failure limits and the
  target region as markers (cartpole.py moves them to the parameters' x_limit and
  target_x), two lights and the camera "track", which follows the cart. None of it has
  mass or collides (contype = conaffinity = 0, and contacts are disabled anyway), so
  the simulation is bit for bit that of the model without it (tests/test_play.py).
-->
<mujoco model="cartpole">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.02" gravity="0 0 -9.8" integrator="Euler">
    <flag contact="disable" constraint="disable" frictionloss="disable" limit="disable"
          equality="disable" warmstart="disable" filterparent="disable"/>
  </option>
  <visual>
    <!-- frames up to 1920 x 1080; no light casts a shadow (none would show from this camera, and a
         shadow map costs 0.02-0.1 s a frame in software OpenGL) -->
    <global offwidth="1920" offheight="1080"/>
  </visual>
  <worldbody>
    <light name="sun" directional="true" pos="0 -1 4" dir="0 0.3 -1" diffuse="0.6 0.6 0.6"
           castshadow="false"/>
    <geom name="floor" type="plane" pos="0 0 -0.06" size="0 0 0.05" contype="0" conaffinity="0"
          rgba="0.55 0.55 0.5 1"/>
    <geom name="backdrop" type="plane" pos="0 3 0" zaxis="0 -1 0" size="0 0 0.05" contype="0" conaffinity="0"
          rgba="0.7 0.78 0.88 1"/>
    <geom name="limit_low" type="box" pos="-2.4 0 0.2" size="0.015 0.15 0.26" contype="0" conaffinity="0"
          rgba="0.8 0.15 0.15 1"/>
    <geom name="limit_high" type="box" pos="2.4 0 0.2" size="0.015 0.15 0.26" contype="0" conaffinity="0"
          rgba="0.8 0.15 0.15 1"/>
    <geom name="target" type="box" pos="0 0 -0.055" size="0.1 0.3 0.005" contype="0" conaffinity="0"
          rgba="0.2 0.65 0.25 1"/>
    <body name="cart">
      <joint name="slider" type="slide" axis="1 0 0" damping="0"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.01"/>
      <!-- mode "track": a fixed offset from the cart and a fixed orientation in the world, so the
           picture follows the cart without shaking when the pole swings (trackcom would follow
           the centre of mass of cart and pole) -->
      <camera name="track" mode="track" pos="0 -3.6 1.0" xyaxes="1 0 0 0 0.151 0.989"/>
      <light name="spot" mode="track" pos="0 -1.5 2.5" dir="0 0.5 -1" cutoff="60" diffuse="0.4 0.4 0.4"
             castshadow="false"/>
      <geom type="box" size="0.2 0.1 0.05" contype="0" conaffinity="0" rgba="0.3 0.3 0.8 1"/>
      <body name="pole">
        <joint name="hinge" type="hinge" axis="0 1 0" damping="0"/>
        <!-- uniform rod: I = m L^2 / 12 about its centre, com at the half-length -->
        <inertial pos="0 0 0.5" mass="0.1" diaginertia="0.0083333333333333 0.0083333333333333 1e-6"/>
        <geom type="capsule" fromto="0 0 0 0 0 1" size="0.02" contype="0" conaffinity="0" rgba="0.8 0.5 0.2 1"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="force" joint="slider" gear="1" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
