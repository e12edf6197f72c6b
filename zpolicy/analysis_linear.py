"""The linearised closed loop of a z-policy controller on the cart-pole (part of :mod:`zpolicy.analysis`).

The plant is linearised by MuJoCo itself over one control period; the controller is
the discrete state-space system of its z-policies; the loop is closed as the rollouts
close it (:func:`zpolicy.rollout.rollout`): at control step t the controller sees
e_t = -y_t and its output u_t, direct feedthrough included, is held for the period.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from .controllers import SumController
from .linearise import output_jacobian, step_jacobians
from .plants.model import ModelPlant, parse_quantity
from .policy import theta_to_ba

if TYPE_CHECKING:  # the cart-pole is only named in annotations: a configured plant's stages need not import it
    import control  # slow to import: the functions that build systems import it when called

    from .plants.cartpole import CartPole

__all__ = [
    "linearise_plant", "linearise_model_plant", "policy_ss", "closed_loop", "closed_loop_matrix",
    "closed_loop_spectral_radius", "lqr_closed_loop_spectral_radius",
]


def linearise_plant(plant: CartPole | ModelPlant, eps: float = 1e-6) -> control.StateSpace:
    """Discrete-time linearisation of the MuJoCo cart-pole at upright rest over one control period.

    A :class:`~zpolicy.plants.model.ModelPlant` goes to :func:`linearise_model_plant` (any model,
    any integrator); what follows describes the cart-pole.

    Parameters
    ----------
    plant : CartPole
        Its ``model`` (integrator, timestep, damping) is differentiated as compiled.
    eps : float
        Finite-difference step of ``mujoco.mjd_transitionFD`` (centred), on the state
        and on the control, taken at u = 0; > 0 and at most 1e-3 of the distance from
        0 to either end of the actuator's ``ctrlrange``, so that MuJoCo never clips
        u = +-eps.

    Returns
    -------
    control.StateSpace
        State s = (x, angle, x_dot, angle_dot), input u (force, N), outputs
        y = (x, angle), D = 0, ``dt = plant.control_period``. The force limit is ignored.

    Raises
    ------
    ValueError
        If ``eps`` is not a small positive number, or the model is not a slide and a
        hinge joint driven by one actuator, or its timestep times ``substeps`` is not
        the control period.

    Notes
    -----
    ``mjd_transitionFD`` gives the Jacobians of one MuJoCo step (timestep h) in the
    tangent space (dq, qvel); for a slide and a hinge joint dq is the qpos difference,
    so s = (qpos, qvel) = (x, angle, x_dot, angle_dot). With A1, B1 the Jacobians at
    s = 0, u = 0 (an equilibrium, so every substep is linearised at the same point)
    and the control held for n = ``substeps`` steps::

        A = A1^n,    B = sum_{k=0}^{n-1} A1^k B1.
    """
    import control

    if isinstance(plant, ModelPlant):
        return linearise_model_plant(plant, eps)
    model = plant.model
    n_steps = int(plant.params.substeps)
    if model.nq != 2 or model.nv != 2 or model.na != 0 or model.nu != 1:
        raise ValueError(f"plant must have nq = nv = 2, na = 0, nu = 1, got nq={model.nq}, nv={model.nv}, "
                         f"na={model.na}, nu={model.nu}")
    slide, hinge = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)
    if list(model.jnt_type) != [slide, hinge] or list(model.jnt_qposadr) != [0, 1]:
        raise ValueError(f"plant must have a slide joint (qpos 0) then a hinge (qpos 1), got types "
                         f"{list(model.jnt_type)} at qpos {list(model.jnt_qposadr)}")
    # cast: numpy's isscalar is typed a TypeGuard, which would narrow the float to numpy's scalars
    if isinstance(eps, bool) or not (np.isscalar(cast(float, eps)) and np.isfinite(eps) and eps > 0):
        raise ValueError(f"eps must be finite and > 0, got {eps!r}")
    if model.actuator_ctrllimited[0]:
        low, high = model.actuator_ctrlrange[0]
        # MuJoCo clips ctrl to ctrlrange: u = +-eps must stay far from both limits.
        if not eps <= 1e-3 * min(-low, high):
            raise ValueError(f"eps must be <= 1e-3 of the distance from u = 0 to the control range "
                             f"[{low}, {high}], got {eps}")
    if not np.isclose(model.opt.timestep * n_steps, plant.control_period, rtol=1e-12, atol=0):
        raise ValueError(f"model timestep {model.opt.timestep} times substeps {n_steps} is not the control period "
                         f"{plant.control_period}")
    data = mujoco.MjData(model)
    data.qpos[:] = 0.0
    data.qvel[:] = 0.0
    data.ctrl[:] = 0.0
    mujoco.mj_forward(model, data)
    A1 = np.zeros((4, 4))
    B1 = np.zeros((4, 1))
    mujoco.mjd_transitionFD(model, data, float(eps), True, A1, B1, None, None)
    A, B = np.eye(4), np.zeros((4, 1))
    for _ in range(n_steps):
        A, B = A1 @ A, A1 @ B + B1
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    return control.ss(A, B, C, np.zeros((2, 1)), plant.control_period,
                      states=["x", "angle", "x_dot", "angle_dot"], inputs=["u"], outputs=["x", "angle"])


def linearise_model_plant(plant: ModelPlant, eps: float = 1e-6, method: str = "auto") -> control.StateSpace:
    """Discrete-time linearisation of a configured plant over one control period (:mod:`zpolicy.linearise`).

    The point is the start distribution's centre (``params.start``: qpos, qvel) with u = 0, which
    for a balancing task is the upright rest the references describe.

    Parameters
    ----------
    plant : ModelPlant
    eps : float
        Centred finite-difference step (states, control and outputs).
    method : str
        ``"auto"`` (``mjd_transitionFD`` where MuJoCo supports the integrator, finite differences of
        the control-period step for RK4), ``"transition"`` or ``"step"``.

    Returns
    -------
    control.StateSpace
        State: MuJoCo's tangent state (dq, qvel), 2 nv values; input u (the actuator's control,
        limits ignored); outputs y: the controller inputs' quantities (e_i = w_i - y_i, so in
        deviations from the point e = -y); D = 0; ``dt = plant.control_period``.
    """
    import control

    model = plant.model
    centre = plant.params.start.centre(model)
    qpos, qvel = centre[: model.nq], centre[model.nq :]
    A, B = step_jacobians(model, plant.actuator_id, plant.params.substeps, qpos, qvel, 0.0, eps, method)
    nv = model.nv
    rows = []
    for spec in plant.params.inputs.values():
        q = parse_quantity(spec.quantity)
        if q.kind in ("qpos", "qvel"):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, q.name)
            row = np.zeros(2 * nv)
            row[int(model.jnt_dofadr[j]) + (nv if q.kind == "qvel" else 0)] = 1.0
            rows.append(row)
        else:
            field, column = plant.inputs.columns[len(rows)]
            # mypy cannot infer a lambda whose defaults bind the loop's values; the call is well typed
            rows.append(output_jacobian(model, lambda d, f=field, c=column: [np.ravel(getattr(d, f))[c]],  # type: ignore[misc]
                                        qpos, qvel, eps)[0])
    names = [model.joint(model.dof_jntid[i]).name or f"dof{i}" for i in range(nv)]
    return control.ss(A, B, np.vstack(rows), np.zeros((len(rows), 1)), plant.control_period,
                      states=[f"d{n}" for n in names] + [f"{n}_dot" for n in names], inputs=["u"],
                      outputs=list(plant.params.inputs))


def _check_dt(dt: float) -> float:
    # cast: numpy's isscalar is typed a TypeGuard, which would narrow the float to numpy's scalars
    if isinstance(dt, bool) or not (np.isscalar(cast(float, dt)) and np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a sampling time > 0 (a discrete-time system), got {dt!r}")
    return float(dt)


def policy_ss(controller: SumController, theta: ArrayLike, dt: float) -> control.StateSpace:
    """The controller as one discrete state-space system from e = (e_1 .. e_k) to u = sum_i R_i(e_i).

    Parameters
    ----------
    controller : SumController
    theta : array_like, shape (n_params,)
        Concatenated thetas of the z-policies (their order in ``controller.degrees``).
    dt : float
        Sampling time, s.

    Returns
    -------
    control.StateSpace
        k inputs, 1 output, sum_i (degree_i - 1) states, zero state = zero past.

    Notes
    -----
    Each R_i = ``ZPolicy.to_tf(dt)`` is B(z^-1)/A(z^-1) with b, a of equal length m,
    i.e. the same ratio of polynomials in descending powers of z (both multiplied
    by z^(m-1)), realised with m - 1 states; ``control.append`` stacks them and a
    static row of ones sums their outputs.
    """
    import control

    dt = _check_dt(dt)
    theta = np.asarray(theta, dtype=float)
    if theta.shape != (controller.n_params,):
        raise ValueError(f"theta must have shape ({controller.n_params},), got {theta.shape}")
    parts = [control.ss(p.to_tf(dt)) for p in controller.policies(theta)]
    stacked = control.append(*parts) if len(parts) > 1 else parts[0]
    total = control.ss([], [], [], np.ones((1, controller.n_inputs)), dt)
    return control.series(stacked, total)


def _check_plant(plant_ss: control.StateSpace, n_inputs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    import control

    if not isinstance(plant_ss, control.StateSpace):
        raise TypeError(f"plant_ss must be a control.StateSpace, got {type(plant_ss).__name__}")
    dt = _check_dt(plant_ss.dt)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (plant_ss.A, plant_ss.B, plant_ss.C, plant_ss.D))
    if B.shape[1] != 1:
        raise ValueError(f"plant_ss must have one input (the force), got {B.shape[1]}")
    if C.shape[0] != n_inputs:
        raise ValueError(f"plant_ss has {C.shape[0]} outputs but the controller has {n_inputs} inputs")
    if np.any(D != 0):
        raise ValueError("plant_ss must have D = 0 (no direct feedthrough), otherwise the loop is algebraic")
    return A, B, C, dt


def closed_loop(plant_ss: control.StateSpace, controller: SumController, theta: ArrayLike) -> control.StateSpace:
    """The linear closed loop as the rollouts connect it, from a disturbance on u to y.

    Parameters
    ----------
    plant_ss : control.StateSpace
        Discrete plant, one input u, outputs y (one per controller input), D = 0.
    controller : SumController
    theta : array_like, shape (n_params,)

    Returns
    -------
    control.StateSpace
        Input d (added to u), outputs y; states: the plant's, then the controller's.

    Notes
    -----
    e_t = -y_t = -C s_t, u_t = K(e)_t + d_t, s_(t+1) = A s_t + B u_t: the controller's
    direct feedthrough acts on the current y and D = 0, so there is no algebraic loop.
    Built with ``control.feedback(P, K, sign=-1)``: y = P (d - K y).
    """
    import control

    _, _, _, dt = _check_plant(plant_ss, controller.n_inputs)
    return control.feedback(plant_ss, policy_ss(controller, theta, dt), sign=-1)


def _controller_matrices(controller: SumController,
                         thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Transposed direct form II of every filter (the state machine of ``BatchedFilter``), stacked.

    Returns Ac (N, nc, nc), Bc (N, nc, k), Cc (nc,), Dc (N, k) for thetas (N, n_params).
    """
    n = thetas.shape[0]
    k = controller.n_inputs
    nc = sum(d - 1 for d in controller.degrees)
    Ac = np.zeros((n, nc, nc))
    Bc = np.zeros((n, nc, k))
    Cc = np.zeros(nc)
    Dc = np.zeros((n, k))
    start = 0
    for i, (t, m) in enumerate(zip(controller.split(thetas), controller.degrees)):
        b, a = theta_to_ba(t, m)
        Dc[:, i] = b[:, 0]
        if m == 1:
            continue
        rows = slice(start, start + m - 1)
        # y = b0 e + s0;  s_r <- b_(r+1) e - a_(r+1) y + s_(r+1)
        Ac[:, rows, start] = -a[:, 1:]
        Ac[:, start + np.arange(m - 2), start + 1 + np.arange(m - 2)] = 1.0
        Bc[:, rows, i] = b[:, 1:] - a[:, 1:] * b[:, :1]
        Cc[start] = 1.0
        start += m - 1
    return Ac, Bc, Cc, Dc


def closed_loop_matrix(plant_ss: control.StateSpace, controller: SumController, thetas: ArrayLike) -> np.ndarray:
    """The closed-loop state matrix of :func:`closed_loop` for every row of ``thetas``, built with numpy.

    Parameters
    ----------
    plant_ss : control.StateSpace
    controller : SumController
    thetas : array_like, shape (..., n_params)

    Returns
    -------
    ndarray, shape (..., n + nc, n + nc)
        n plant states, nc = sum_i (degree_i - 1) controller states.

    Notes
    -----
    With the controller x_c' = Ac x_c + Bc e, u = Cc x_c + Dc e and e = -C s::

        A_cl = [[A - B Dc C,  B Cc],
                [  -Bc C,     Ac  ]].
    """
    A, B, C, _ = _check_plant(plant_ss, controller.n_inputs)
    thetas = np.asarray(thetas, dtype=float)
    if thetas.ndim < 1 or thetas.shape[-1] != controller.n_params:
        raise ValueError(f"thetas must have shape (..., {controller.n_params}), got {thetas.shape}")
    if not np.all(np.isfinite(thetas)):
        raise ValueError("thetas contain NaN or inf")
    lead = thetas.shape[:-1]
    Ac, Bc, Cc, Dc = _controller_matrices(controller, thetas.reshape(-1, controller.n_params))
    n, nc = A.shape[0], Ac.shape[-1]
    out = np.empty((Ac.shape[0], n + nc, n + nc))
    out[:, :n, :n] = A - (B[None] @ Dc[:, None, :]) @ C
    out[:, :n, n:] = B @ Cc[None, :]
    out[:, n:, :n] = -Bc @ C
    out[:, n:, n:] = Ac
    return out.reshape(lead + (n + nc, n + nc))


def _radius(matrices: np.ndarray) -> np.ndarray:
    if matrices.shape[-1] == 0:
        return np.zeros(matrices.shape[:-2])
    return np.abs(np.linalg.eigvals(matrices)).max(axis=-1)


def closed_loop_spectral_radius(plant_ss: control.StateSpace, controller: SumController,
                                thetas: ArrayLike) -> np.ndarray:
    """Largest closed-loop pole magnitude for every row of ``thetas``.

    Parameters
    ----------
    plant_ss : control.StateSpace
        Discrete plant, one input, one output per controller input, D = 0.
    controller : SumController
    thetas : array_like, shape (..., n_params)

    Returns
    -------
    ndarray, shape (...)
        max |eig(A_cl)|; the linear loop is stable (plant and filter states decay from
        any start) iff it is < 1.

    Notes
    -----
    One batched ``numpy.linalg.eigvals`` on :func:`closed_loop_matrix`, whose realisation
    of each filter is the rollouts' own state machine (m - 1 states, hidden modes
    included); it agrees with the poles of :func:`closed_loop`.
    """
    return _radius(closed_loop_matrix(plant_ss, controller, thetas))


def lqr_closed_loop_spectral_radius(plant_ss: control.StateSpace, K: ArrayLike) -> float:
    """Largest pole magnitude of A - B K: full-state feedback u = -K s on the plant's state.

    Parameters
    ----------
    plant_ss : control.StateSpace
    K : array_like, shape (n_inputs, n_states)
        E.g. ``discrete_lqr``'s gain, shape (1, 4).

    Returns
    -------
    float
    """
    A = np.asarray(plant_ss.A, dtype=float)
    B = np.asarray(plant_ss.B, dtype=float)
    K = np.asarray(K, dtype=float)
    if K.shape != (B.shape[1], A.shape[0]):
        raise ValueError(f"K must have shape ({B.shape[1]}, {A.shape[0]}), got {K.shape}")
    return float(_radius(A - B @ K))
