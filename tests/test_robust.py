"""Robust trials (issue 22): trials from the cart-pole's start box and on plants with perturbed physical
parameters, each from its own named stream; the evaluation stays the paper's."""

import dataclasses

import numpy as np
import pytest

from zpolicy.controllers import SumController
from zpolicy.learn import LearnerConfig, seed_streams, train
from zpolicy.plants.base import UniformStarts
from zpolicy.plants.cartpole import CartPole
from zpolicy.rollout import rollout

CONTROLLER = SumController((10, 10), 2.0)
BASE = dict(trials_per_update=6, updates=2, horizon=60, learning_rate=0.005)


def _episode(plant, batch, theta0, n):
    noise = 2.0 * np.random.default_rng(1).standard_normal((n, 120, CONTROLLER.n_noise))
    return rollout(batch, CONTROLLER, np.repeat(theta0[None], n, 0), np.tile([0.5, 0.05], (n, 1)), 120, noise)


def test_perturbed_batch_is_the_plant_with_those_parameters(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    factors = np.array([[1.0, 1.0, 1.0], [1.2, 0.9, 1.1]])
    batch = plant.batch(2)
    batch.perturb(factors)
    got = _episode(plant, batch, theta0, 2)
    nominal = _episode(plant, plant.batch(2), theta0, 2)
    np.testing.assert_array_equal(got.u[0], nominal.u[0])  # a row of ones is the nominal plant, bit for bit
    p = plant.params
    other = CartPole(dataclasses.replace(p, half_length=p.half_length * 1.2, mass_cart=p.mass_cart * 0.9,
                                         mass_pole=p.mass_pole * 1.1))
    rebuilt = _episode(other, other.batch(2), theta0, 2)
    np.testing.assert_allclose(got.u[1], rebuilt.u[1], rtol=0, atol=1e-9)
    assert not np.allclose(got.u[1], nominal.u[1])
    with pytest.raises(ValueError, match="factors must be"):
        batch.perturb(np.array([[1.0, 1.0, 1.0], [1.0, -0.1, 1.0]]))


def test_perturbed_trials_move_the_trials_not_the_evaluation(cartpole_imitation):
    plant, theta0 = cartpole_imitation
    start = [0.5, 0.05]
    plain = train(plant, CONTROLLER, theta0, start, LearnerConfig(**BASE), 5, [0, 1])
    robust = train(plant, CONTROLLER, theta0, start, LearnerConfig(perturb=0.3, **BASE), 5, [0, 1])
    np.testing.assert_array_equal(robust.eval_reward[:, 0], plain.eval_reward[:, 0])  # nominal evaluation
    assert not np.array_equal(robust.theta[:, 1], plain.theta[:, 1])
    again = train(plant, CONTROLLER, theta0, start, LearnerConfig(perturb=0.3, **BASE), 5, [0, 1])
    np.testing.assert_array_equal(again.theta, robust.theta)
    one = train(plant, CONTROLLER, theta0, start, LearnerConfig(perturb=0.3, **BASE), 5, [1])
    np.testing.assert_array_equal(one.theta[0], robust.theta[1])  # each run's own stream


def test_the_perturbation_stream_is_apart_from_the_others():
    a, b = seed_streams(3, 2), seed_streams(3, 2)
    assert sorted(a) == ["certify", "explore", "perturb", "search", "sensor", "starts"]
    first = {k: g.standard_normal(3) for k, g in a.items()}
    assert len({tuple(v) for v in first.values()}) == 6
    b["perturb"].standard_normal(100)  # drawing from one stream leaves the others as they were
    for k in ("explore", "sensor", "search", "starts"):
        np.testing.assert_array_equal(b[k].standard_normal(3), first[k])


def test_perturb_needs_a_perturbable_plant(cartpole_imitation):
    plant, theta0 = cartpole_imitation

    class Fixed:  # the cart-pole without its perturbable parameters
        control_period, n_inputs, perturbable = plant.control_period, plant.n_inputs, ()

        def batch(self, n, nthread=1):
            return plant.batch(n, nthread)

        def sample_sensor_noise(self, rng, n, h):
            return None

    with pytest.raises(ValueError, match="perturb > 0 needs a plant with perturbable"):
        train(Fixed(), CONTROLLER, theta0, [0.5, 0.05], LearnerConfig(perturb=0.1, **BASE), 5, [0])
    for bad in (1.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match=r"^perturb must be finite and in \[0, 1\)"):
            LearnerConfig(perturb=bad)


def test_uniform_starts_cover_the_box():
    box = UniformStarts((-1.0, -0.1), (1.0, 0.1))
    rows = box(np.random.default_rng(0), 2000)
    assert rows.shape == (2000, 2)
    assert rows[:, 0].min() >= -1 and rows[:, 0].max() <= 1 and abs(rows[:, 1]).max() <= 0.1
    assert rows[:, 0].min() < -0.95 and rows[:, 0].max() > 0.95  # the whole box, not its centre
    with pytest.raises(ValueError, match="low <= high"):
        UniformStarts((1.0,), (0.0,))


@pytest.mark.slow
def test_cartpole_trials_from_the_generalisation_box(tmp_path):
    from conftest import run_in_process
    from pipeline.core.app import ROOT

    for override, message in [("robot.learners.enac.trial_starts=distribution", "robot.learners.enac.trial_starts"),
                              ("robot.learners.enac.perturb=0.1", "robot.learners.enac.perturb"),
                              ("cartpole.learners.reg.perturb=1.0", "cartpole.learners.reg.perturb must be")]:
        res = run_in_process(["-m", "pipeline.stages.train", "exp=cartpole", f"in_dir={tmp_path}",
                              f"out_dir={tmp_path / 'out'}", override, f"hydra.run.dir={tmp_path / 'run'}"])
        assert res.returncode == 2 and message in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    import yaml

    from pipeline.experiments.cartpole import CartPoleExperiment

    section = yaml.safe_load((ROOT / "params.yaml").read_text())["cartpole"]
    exp = CartPoleExperiment(CartPoleExperiment.parse(section, "cartpole"), 0)
    box, g = exp.start_distribution(), section["generalise"]
    assert box.low == (g["positions"]["low"], g["angles"]["low"])
    assert box.high == (g["positions"]["high"], g["angles"]["high"])
    starts = exp.plant.check_starts(box(np.random.default_rng(0), 500))  # every drawn start is a valid start
    assert starts.shape == (500, 2)
