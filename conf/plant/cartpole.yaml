# Barto, Sutton & Anderson (1983) cart-pole; fields of zpolicy.plants.cartpole.CartPoleParams.
mass_cart: 1.0
mass_pole: 0.1
half_length: 0.5
gravity: 9.8
force_max: 10.0
control_period: 0.02
substeps: 1
cart_damping: 0.0
pole_damping: 0.0
x_limit: 2.4
angle_limit: 0.7
target_x: 0.1
target_angle: 0.1
sensor_noise_x: 0.0
sensor_noise_angle: 0.0
