<!--
  Cart-pole of Barto, Sutton & Anderson (1983): cart 1.0 kg, pole 0.1 kg, uniform
  rod of length 1 m (half-length 0.5 m), g = 9.8, force limited to +-10 N.
  The Python plant (cartpole.py) writes masses, lengths, gravity, timestep and the
  force limit from its parameters, so the numbers here are only the defaults.
  No contacts, no constraints: failure (|x| > 2.4 m, |angle| > 0.7 rad) is checked
  in Python. The hinge angle is positive when the pole leans towards +x.
-->
<mujoco model="cartpole">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.02" gravity="0 0 -9.8" integrator="Euler">
    <flag contact="disable" constraint="disable" frictionloss="disable" limit="disable"
          equality="disable" warmstart="disable" filterparent="disable"/>
  </option>
  <worldbody>
    <body name="cart">
      <joint name="slider" type="slide" axis="1 0 0" damping="0"/>
      <inertial pos="0 0 0" mass="1.0" diaginertia="0.01 0.01 0.01"/>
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
