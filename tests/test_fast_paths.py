"""The fast paths of the training loop give bit for bit what the plain ones give (issue 11):
summed scores without the score tensor, k z-policies stepped as one stacked machine."""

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
