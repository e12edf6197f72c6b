"""Discrete-time linearisation of any MuJoCo model over one control period.

The state is MuJoCo's tangent-space state s = (dq, qvel) (``2 nv`` values; for hinge and slide
joints dq is the qpos difference); the input is one actuator's control, held for ``substeps``
physics steps. Two methods give the Jacobians of that control-period step:

* ``"transition"``: MuJoCo's ``mjd_transitionFD`` at every substep along the nominal
  trajectory, chained (A = A_n ... A_1, B = sum_k A_n ... A_(k+1) B_k). MuJoCo refuses it for
  the RK4 integrator.
* ``"step"``: centred finite differences of the whole control-period step, each of the 2 nv + 1
  coordinates moved by +-eps from a fresh copy of the nominal state. It works for every
  integrator (Gymnasium's MuJoCo assets use RK4).

``"auto"`` takes ``"transition"`` where MuJoCo supports it, else ``"step"``. Activations
(``na > 0``) are not handled.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import cast

import mujoco
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["METHODS", "step_jacobians", "output_jacobian", "method_for"]

METHODS = ("auto", "transition", "step")


def method_for(model: mujoco.MjModel, method: str = "auto") -> str:
    """The method ``"auto"`` resolves to for ``model`` (``"step"`` for RK4, else ``"transition"``)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    if method != "auto":
        return method
    return "step" if int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_RK4) else "transition"


def _check(model: mujoco.MjModel, actuator: int, substeps: int, eps: float) -> None:
    if model.na:
        raise ValueError(f"the model has {model.na} actuator activations; linearisation handles na = 0 only")
    if not (0 <= int(actuator) < model.nu):
        raise ValueError(f"actuator must be an index in [0, {model.nu}), got {actuator!r}")
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ValueError(f"substeps must be an int >= 1, got {substeps!r}")
    # cast: numpy's isscalar is typed a TypeGuard, which would narrow the float to numpy's scalars
    if isinstance(eps, bool) or not (np.isscalar(cast(float, eps)) and np.isfinite(eps) and eps > 0):
        raise ValueError(f"eps must be finite and > 0, got {eps!r}")
    if model.actuator_ctrllimited[actuator]:
        low, high = model.actuator_ctrlrange[actuator]
        if not eps <= 1e-3 * min(-low, high):  # MuJoCo clips ctrl: u +- eps must stay inside
            raise ValueError(f"eps must be <= 1e-3 of the distance from u = 0 to the control range "
                             f"[{low}, {high}], got {eps}")


def _set(model: mujoco.MjModel, data: mujoco.MjData, qpos: ArrayLike, qvel: ArrayLike, ctrl: ArrayLike) -> None:
    mujoco.mj_resetData(model, data)
    data.qpos[:] = qpos
    data.qvel[:] = qvel
    data.ctrl[:] = ctrl


def _tangent(model: mujoco.MjModel, qpos_ref: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    dq = np.zeros(model.nv)
    mujoco.mj_differentiatePos(model, dq, 1.0, qpos_ref, qpos)
    return np.concatenate([dq, qvel])


def step_jacobians(model: mujoco.MjModel, actuator: int, substeps: int, qpos: ArrayLike, qvel: ArrayLike,
                   u: float = 0.0, eps: float = 1e-6, method: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Jacobians (A, B) of one control period (``substeps`` physics steps, control held) at a state.

    Parameters
    ----------
    model : mujoco.MjModel
        Differentiated as compiled (integrator, timestep, contacts).
    actuator : int
        Index of the actuator the input drives; every other control is 0.
    substeps : int
        Physics steps per control period, >= 1.
    qpos, qvel : array_like, shapes (nq,), (nv,)
        The linearisation point.
    u : float
        The control there.
    eps : float
        Centred finite-difference step on every coordinate and on the control (at most 1e-3 of the
        distance from 0 to either end of the actuator's ``ctrlrange``).
    method : str
        ``"auto"``, ``"transition"`` or ``"step"`` (module docstring).

    Returns
    -------
    A : ndarray, shape (2 nv, 2 nv)
    B : ndarray, shape (2 nv, 1)

    Raises
    ------
    ValueError
        For a bad argument, or ``"transition"`` on an integrator MuJoCo cannot differentiate (RK4).
    """
    _check(model, actuator, substeps, eps)
    method = method_for(model, method)
    qpos = np.asarray(qpos, dtype=float)
    qvel = np.asarray(qvel, dtype=float)
    if qpos.shape != (model.nq,) or qvel.shape != (model.nv,):
        raise ValueError(f"qpos and qvel must have shapes ({model.nq},), ({model.nv},), got {qpos.shape}, {qvel.shape}")
    ctrl = np.zeros(model.nu)
    ctrl[actuator] = u
    data = mujoco.MjData(model)
    n = 2 * model.nv
    if method == "transition":
        if int(model.opt.integrator) == int(mujoco.mjtIntegrator.mjINT_RK4):
            raise ValueError('method "transition": MuJoCo\'s mjd_transitionFD does not support the RK4 integrator; '
                             'use "step" (or "auto")')
        _set(model, data, qpos, qvel, ctrl)
        A, B = np.eye(n), np.zeros((n, 1))
        A1, B1 = np.zeros((n, n)), np.zeros((n, model.nu))
        for _ in range(int(substeps)):
            mujoco.mj_forward(model, data)
            mujoco.mjd_transitionFD(model, data, float(eps), True, A1, B1, None, None)
            A, B = A1 @ A, A1 @ B + B1[:, [actuator]]
            mujoco.mj_step(model, data)
        return A, B

    def period(dx: np.ndarray, du: float) -> tuple[np.ndarray, np.ndarray]:
        q = qpos.copy()
        mujoco.mj_integratePos(model, q, dx[: model.nv], 1.0)
        c = ctrl.copy()
        c[actuator] += du
        _set(model, data, q, qvel + dx[model.nv :], c)
        for _ in range(int(substeps)):
            mujoco.mj_step(model, data)
        return data.qpos.copy(), data.qvel.copy()

    q0, _ = period(np.zeros(n), 0.0)  # the nominal end point the differences are taken at

    def diff(dx: np.ndarray, du: float) -> np.ndarray:
        qp, vp = period(dx, du)
        qm, vm = period(-dx, -du)
        return (_tangent(model, q0, qp, vp) - _tangent(model, q0, qm, vm)) / (2 * eps)

    A = np.column_stack([diff(eps * np.eye(n)[j], 0.0) for j in range(n)])
    B = diff(np.zeros(n), float(eps))[:, None]
    return A, B


def output_jacobian(model: mujoco.MjModel, read: Callable[[mujoco.MjData], ArrayLike], qpos: ArrayLike, qvel: ArrayLike,
                    eps: float = 1e-6) -> np.ndarray:
    """Centred finite differences of outputs ``read(data) -> (k,)`` (after ``mj_forward``) in the tangent state.

    Returns
    -------
    ndarray, shape (k, 2 nv)
    """
    qpos = np.asarray(qpos, dtype=float)
    qvel = np.asarray(qvel, dtype=float)
    data = mujoco.MjData(model)

    def at(dx: np.ndarray) -> np.ndarray:
        q = qpos.copy()
        mujoco.mj_integratePos(model, q, dx[: model.nv], 1.0)
        _set(model, data, q, qvel + dx[model.nv :], np.zeros(model.nu))
        mujoco.mj_forward(model, data)
        return np.asarray(read(data), dtype=float)

    n = 2 * model.nv
    return np.column_stack([(at(eps * np.eye(n)[j]) - at(-eps * np.eye(n)[j])) / (2 * eps) for j in range(n)])
