"""The robot's results held to account (issue 14): the trial budget counted from the rollouts the learner
really runs, the evaluation under every capture rule on the same noise, the keep test, and the config of
the rules."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

import zpolicy.learn as learn
from pipeline import experiments
from pipeline.core.app import CONF, load
from pipeline.core.config import ConfigError


def _robot(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg, sections = load(compose(config_name="config", overrides=["profile=smoke", *overrides]))
    return experiments.get("robot")(sections["robot"], cfg.seed)


@pytest.fixture(scope="module")
def robot():
    return _robot("robot.evaluate.trials=2")


@pytest.fixture(scope="module")
def theta0(robot):
    arrays, _ = robot.demonstrate()
    return robot.imitate(arrays)["theta"]


@pytest.mark.slow
def test_an_unknown_plant_key_in_a_rule_is_refused_naming_it():
    with pytest.raises(ConfigError, match=r"robot\.evaluate\.rules\.legacy\.capture_gapp must be a plant parameter"):
        _robot("+robot.evaluate.rules.legacy.capture_gapp=0.01")
    with pytest.raises(ConfigError, match=r"robot\.evaluate\.rules\.strict: .*capture_steps"):
        _robot("robot.evaluate.rules.strict.capture_steps=0")


@pytest.mark.parametrize("variant", ["enac", "no_line_search"])
@pytest.mark.slow
def test_trials_total_is_what_the_learner_ran(robot, theta0, variant, monkeypatch):
    """Count every episode the learner simulates (rollout rows): learning's trials plus the monitoring ones."""
    rows = []
    real = learn.rollout

    def counting(batch, controller, theta, *args, **kwargs):
        rows.append(len(theta))
        return real(batch, controller, theta, *args, **kwargs)

    monkeypatch.setattr(learn, "rollout", counting)
    _, learner = robot.learner(variant)
    learner = dataclasses.replace(learner, updates=2, horizon=60)
    seeds = [0, 1]
    h = learn.train(robot.plant, robot.controller, theta0, robot.start, learner, 0, seeds).arrays()
    ev = {"trials": 2, **{when: {"returns": np.zeros((2, 2)), "captured": np.ones((2, 2), bool),
                                 "capture_time_s": np.ones((2, 2))} for when in ("initial", "final")}}
    m = robot.learner_metrics(learner, h, ev)
    assert sum(rows) / len(seeds) == m["trials_total"] + m["monitoring_rollouts_total"]
    search = 12 if variant == "enac" else 0
    assert m["line_search_rollouts_per_update"] == search
    assert m["trials_total"] == 2 * (learner.trials_per_update + search)
    assert m["exploring_trials_total"] == 2 * learner.trials_per_update


@pytest.mark.slow
def test_every_rule_judges_the_same_trials(robot, theta0):
    """The imitation evaluated under the plant's rule and each of evaluate.rules: same noise draws, so the
    trials agree step for step until the earlier of the two captures."""
    theta = theta0[None]
    own = robot.evaluate(theta)
    assert set(own) >= {"returns", "captured", "capture_time_s", "kept"} and own["captured"].shape == (1, 2)
    assert robot.plant.params.capture_rule == "dribbler"
    for rule in robot.cfg.evaluate.rules:
        judged = robot.evaluate(theta, rule)
        assert robot.rule_plant(rule).params.capture_rule == "proximity"
        assert "kept" in judged  # the same dribbler physics: the keep test runs after a proximity capture too
        n = min(len(own["example"]["u"]), len(judged["example"]["u"]))
        assert np.array_equal(own["example"]["u"][:n - 1], judged["example"]["u"][:n - 1])
    assert np.all(~own["kept"] | own["captured"])  # kept only where captured
