"""Sample controllers that produce the single demonstration of an experiment."""

from __future__ import annotations

import numpy as np

from .controllers import SumController

__all__ = ["pd_sample_controllers"]


def pd_sample_controllers(dt: float, kx: float, kx_dot: float, kangle: float, kangle_dot: float):
    """The cart-pole demonstrator: two discrete PD laws on finite differences of positions.

    u1 = kx * x + kx_dot * (x(t) - x(t-1)) / dt on the cart position (R1) and
    u2 = kangle * angle + kangle_dot * (angle(t) - angle(t-1)) / dt on the pole angle (R2).
    With the controller inputs e = -y each law is a degree-2 FIR z-policy, so the
    demonstration runs on the same lockstep engine and its two outputs are recorded
    separately (the decomposition step of section V-A).

    Returns
    -------
    controller : SumController
        Degrees (2, 2), noise-free.
    theta : ndarray, shape (6,)
    """
    if not dt > 0:
        raise ValueError(f"dt must be > 0, got {dt}")

    def law(k, kd):
        # u = -(k + kd/dt) e(t) + (kd/dt) e(t-1): theta = [w_e(t-1), w_e(t), w_u(t-1)]
        return [kd / dt, -(k + kd / dt), 0.0]

    theta = np.array(law(kx, kx_dot) + law(kangle, kangle_dot), dtype=float)
    return SumController((2, 2), 0.0), theta
