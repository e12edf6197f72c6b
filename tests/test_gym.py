"""zpolicy.gym: a controller scored by Gymnasium's own environments agrees with the configured plant."""

from __future__ import annotations

import numpy as np
import pytest
from test_model_plant import CASES

from zpolicy.analysis import linearise_plant
from zpolicy.demonstrators import lqg_controllers
from zpolicy.gym import observation_inputs, parse_observation, score
from zpolicy.plants.model import ModelPlant
from zpolicy.rollout import evaluate

INPUTS = {"InvertedPendulum-v5": ["obs:0", "obs:1"],
          "InvertedDoublePendulum-v5": ["obs:0", "atan2:1:3", "atan2:2:4"]}
WEIGHTS = {"InvertedPendulum-v5": [1.0, 10.0, 0.1, 0.1], "InvertedDoublePendulum-v5": [1.0, 10.0, 10.0, 0.1, 0.1, 0.1]}


def lqg(env_id):
    plant = ModelPlant(CASES[env_id]())
    ss = linearise_plant(plant)
    ctrl, theta = lqg_controllers(ss, WEIGHTS[env_id], 1.0, [1e-4] * ss.nstates, [1e-4] * ss.noutputs)
    return plant, ctrl, theta


@pytest.mark.parametrize("env_id", list(CASES))
@pytest.mark.slow
def test_gymnasium_episodes_are_the_plants(env_id):
    plant, ctrl, theta = lqg(env_id)
    for seed in (3, 7):
        got = score(env_id, ctrl, theta, INPUTS[env_id], episodes=1, first_seed=seed)
        ep = evaluate(plant, ctrl, theta[None], plant.start_states(np.random.default_rng(seed), 1), 1000)
        steps = int(ep.alive[0].sum())
        assert got.lengths[0] == steps
        # the same trajectory; Gymnasium's tip penalty reads the site one substep stale
        assert got.returns[0] == pytest.approx(ep.returns[0], rel=1e-5)


def test_summary_counts_full_length_episodes():
    _, ctrl, theta = lqg("InvertedPendulum-v5")
    s = score("InvertedPendulum-v5", ctrl, theta, INPUTS["InvertedPendulum-v5"], episodes=3)
    assert s.summary() == {"mean": 1000.0, "std": 0.0, "min": 1000.0, "episodes": 3, "full_length": 3}


def test_bad_inputs():
    _, ctrl, theta = lqg("InvertedPendulum-v5")
    with pytest.raises(ValueError, match="2 z-policies"):
        score("InvertedPendulum-v5", ctrl, theta, ["obs:0"], episodes=1)
    with pytest.raises(ValueError, match="4 entries"):
        score("InvertedPendulum-v5", ctrl, theta, ["obs:0", "obs:4"], episodes=1)
    with pytest.raises(ValueError, match="shape"):
        score("InvertedPendulum-v5", ctrl, theta[:-1], INPUTS["InvertedPendulum-v5"], episodes=1)
    for spec in ("obs", "obs:x", "atan2:1", "sin:1:2"):
        with pytest.raises(ValueError, match="observation input"):
            parse_observation(spec)
    read = observation_inputs(["obs:1", "atan2:0:2"], 3)
    np.testing.assert_allclose(read(np.array([np.sin(0.3), 5.0, np.cos(0.3)])), [5.0, 0.3])
