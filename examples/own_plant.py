"""Use the library on your own plant: imitate a recorded demonstration, then one eNAC update."""

import numpy as np

from zpolicy import SumController, fit_zpolicy
from zpolicy.estimators import enac

rng = np.random.default_rng(0)

# 1. A recorded demonstration: controller input e and demonstrated output u, shape (horizon,).
#    Stand-ins here (a noisy PD law); use your own arrays.
e = np.cumsum(rng.normal(scale=0.1, size=400))
u = -2.0 * e - 5.0 * np.diff(e, prepend=0.0) + rng.normal(scale=0.01, size=400)

# 2. Imitation by teacher forcing (eq. 55-58): a z-policy of degree 3 (5 parameters).
fit = fit_zpolicy(e, u, degree=3)
print(f"imitation: rank {fit.rank}, rms {fit.rms_teacher_forced:.3f}, stable {fit.stable}")

# 3. A one-input controller u = R(e) with output noise; its parameter vector is the fit's theta.
controller = SumController(degrees=(3,), sigma=0.1)
theta = fit.policy.theta

# 4. Trials recorded on your plant: inputs (n_trials, horizon, n_inputs), the exploration noise
#    as applied (n_trials, horizon, n_noise) and the rewards (n_trials, horizon). Stand-ins again.
n_trials, horizon = 20, 100
e_trials = rng.normal(size=(n_trials, horizon, controller.n_inputs))
noise = controller.sigma * rng.standard_normal((n_trials, horizon, controller.n_noise))
u_trials = fit.policy.filter(e_trials[..., 0], axis=-1) + noise[..., 0]
rewards = -(e_trials[..., 0] ** 2) - 0.1 * u_trials**2

# 5. Scores grad log pi from the recorded e and noise, then one regularised eNAC step (eq. 64-65).
dlogpi = controller.scores(theta, e_trials, noise)  # (n_trials, horizon, n_params)
res = enac(dlogpi, rewards, baseline="constant", alpha=0.01, regulariser="paper")
step = 0.01 * res.gradient / np.linalg.norm(res.gradient)  # a step of length 0.01 along w
new_policy = controller.policies(theta + step)[0]
print(f"eNAC: |gradient| = {np.linalg.norm(res.gradient):.4g}, lam = {res.lam:.3g}, rank {res.rank}")
print(f"updated policy: stable {new_policy.is_stable()}")
