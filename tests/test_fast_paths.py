"""The fast paths of the training loop give bit for bit what the plain ones give (issue 11):
summed scores without the score tensor, k z-policies stepped as one stacked machine."""

import mujoco
import numpy as np
import pytest

from zpolicy import SumController
from zpolicy.controllers import ControllerRun, FusedRun
from zpolicy.policy import BatchedFilter
from zpolicy.rollout import rollout


@pytest.mark.parametrize("mode", ["output", "state"])
def test_score_sums_equal_the_summed_score_tensor_bit_for_bit(cartpole_imitation, mode):
    plant, theta0 = cartpole_imitation
    ctrl = SumController((10, 10), 2.0, mode)
    rng = np.random.default_rng(3)
    G, T, H = 3, 12, 400
    thetas = theta0 + 0.02 * rng.standard_normal((G, theta0.size))
    thetas[2, 18] += 3.0  # an unstable policy in group 2: its episodes fail early, derivatives grow
    n = G * T
    starts = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-0.3, 0.3, n)])  # some fail at once
    ep = rollout(plant.batch(n), ctrl, np.repeat(thetas, T, axis=0), starts, H,
                 2.0 * rng.standard_normal((n, H, ctrl.n_noise)))
    assert ep.failed.any() and not ep.failed.all()
    fast = ctrl.score_sums(thetas, ep.e.reshape(G, T, H, -1), ep.noise.reshape(G, T, H, -1),
                           ep.applied.reshape(G, T, H, -1), ep.alive.reshape(G, T, H))
    for g in range(G):
        rows = slice(g * T, (g + 1) * T)
        with np.errstate(over="ignore", invalid="ignore"):
            full = ctrl.scores(thetas[g], ep.e[rows], ep.noise[rows], ep.applied[rows], ep.alive[rows]).sum(axis=1)
        np.testing.assert_array_equal(fast[g], full)


@pytest.mark.parametrize("mode", ["output", "state"])
def test_the_stacked_machine_equals_the_separate_ones_bit_for_bit(mode):
    ctrl = SumController((6, 6, 6), 1.5, mode)
    rng = np.random.default_rng(0)
    theta = 0.3 * rng.standard_normal((50, ctrl.n_params))
    fused = ctrl.start(theta)
    assert isinstance(fused, FusedRun)
    plain = ControllerRun(ctrl, [BatchedFilter(t, d) for t, d in zip(ctrl.split(theta), ctrl.degrees)])
    for _ in range(80):
        e = rng.standard_normal((50, 3))
        noise = rng.standard_normal((50, ctrl.n_noise))
        (u1, a1), (u2, a2) = fused.step(e, noise), plain.step(e, noise)
        np.testing.assert_array_equal(u1, u2)
        np.testing.assert_array_equal(a1, a2)


def test_mixed_degrees_run_as_separate_machines():
    ctrl = SumController((3, 5), 1.0)
    assert type(ctrl.start(np.zeros((2, ctrl.n_params)))) is ControllerRun


def test_rank_and_cond_from_one_svd_equal_numpys():
    from zpolicy.estimators import _rank_and_cond

    rng = np.random.default_rng(5)
    psi = rng.standard_normal((29, 38))
    full = rng.standard_normal((38, 38))
    for F in (psi.T @ psi, full.T @ full, np.zeros((4, 4)), np.diag([1.0, 1e-20, 3.0]), np.eye(3)):
        rank, cond = _rank_and_cond(F)
        assert rank == int(np.linalg.matrix_rank(F))
        with np.errstate(divide="ignore"):
            expected = float(np.linalg.cond(F)) if rank == F.shape[0] else float("inf")
        assert cond == expected


def _outcome_reference(batch):
    """The cart-pole outcome written out plainly: the definitions the fast form must reproduce."""
    p, q, v = batch.params, np.array(batch.qpos), np.array(batch.qvel)
    w = batch.sim.warning
    codes = [int(c) for c in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                              mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL)]
    diverged = (w[:, codes, 0] > 0).any(axis=1) | (np.asarray(batch.sim.status) != 0)
    diverged |= ~(np.isfinite(q).all(axis=1) & np.isfinite(v).all(axis=1))
    failed = diverged | (np.abs(q[:, 0]) > p.x_limit) | (np.abs(q[:, 1]) > p.angle_limit)
    target = (np.abs(q[:, 0]) <= p.target_x) & (np.abs(q[:, 1]) <= p.target_angle)
    return np.where(target & ~failed, 0.0, -1.0), failed, diverged


def test_cartpole_outcome_equals_its_plain_definition():
    from zpolicy.plants.cartpole import CartPole

    plant = CartPole()
    rng = np.random.default_rng(2)
    batch = plant.batch(40)
    assert batch.physics is not None and np.shares_memory(batch.physics, batch.qpos)
    starts = np.column_stack([rng.uniform(-2.6, 2.6, 40), rng.uniform(-0.8, 0.8, 40)])
    starts[:4] = [[0.1, 0.1], [-0.1, -0.1], [2.4, 0.0], [0.0, 0.7]]  # on the region's and the limits' edges
    batch.reset(starts)
    seen = np.zeros(40, dtype=bool)
    for step in range(30):
        if step == 10:
            batch.qvel[5, 1] = np.nan  # MuJoCo resets it and warns: a diverged failure
        if step == 20:
            batch.qpos[6, 0] = np.inf
        out = batch.outcome()
        reward, failed, diverged = _outcome_reference(batch)
        np.testing.assert_array_equal(out.reward, reward)
        np.testing.assert_array_equal(out.failed, failed)
        np.testing.assert_array_equal(out.done, failed)
        np.testing.assert_array_equal(out.diverged, diverged)
        seen |= diverged
        batch.apply(rng.uniform(-10, 10, 40))
    assert seen[5] and seen[6] and not seen[7:].any()
