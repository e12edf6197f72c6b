"""Policy files in the pipeline (issue 13, item 2): `train` writes every final policy, `generalise`
and `evaluate` test a policy file the same way as the pipeline's own runs."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from zpolicy.policy_file import read
from conftest import SMOKE, run_in_process


def run(args) -> subprocess.CompletedProcess:
    """``python -m <args>`` in this process (conftest.run_in_process): workers=1 runs and refusals need no process."""
    return run_in_process(["-m", *args])


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A smoke-size hand run of the cart-pole learner and one of the robot's, in DVC mode (out_dir=); the robot's
    one run of one update (its policy file is all the tests read; the robot's contacts make each update dear)."""
    root = tmp_path_factory.mktemp("policies")
    for exp, size in (("cartpole", []), ("robot", ["robot.train.runs=1", "robot.learners.enac.updates=1"])):
        done = run(["pipeline.stages.train", f"exp={exp}", *SMOKE, *size, f"out_dir={root / exp}",
                    f"hydra.run.dir={root / ('hydra-' + exp)}"])
        assert done.returncode == 0, done.stderr[-2000:]
    return root


@pytest.mark.slow
def test_train_writes_every_final_policy_bit_for_bit(trained):
    with np.load(trained / "cartpole" / "history.npz") as h:
        theta, seeds = h["theta"], h["seed_index"]
    files = sorted((trained / "cartpole" / "policies").iterdir())
    assert [f.name for f in files] == [f"run_{int(s):02d}.json" for s in seeds]
    for i, f in enumerate(files):
        record = read(f)
        assert record.theta.tobytes() == theta[i, -1].tobytes()
        assert record.experiment == "cartpole" and record.degrees == (10, 10) and record.dt == 0.02
        # under DVC (out_dir set) the provenance depends on code and parameters only: no git revision
        assert record.provenance == {"stage": "train", "experiment": "cartpole", "learner": "reg",
                                     "run": int(seeds[i]), "update": theta.shape[1] - 1, "seed": 0}


@pytest.mark.slow
def test_generalise_tests_a_policy_file_as_it_tests_the_runs(trained, tmp_path):
    policy = trained / "cartpole" / "policies" / "run_01.json"
    done = run(["pipeline.stages.generalise", *SMOKE, f"policy_file={policy}", f"hydra.run.dir={tmp_path / 'g'}"])
    assert done.returncode == 0, done.stderr[-2000:]
    alone = json.loads((tmp_path / "g" / "generalise.json").read_text())
    from hydra import compose, initialize_config_dir

    from pipeline import experiments
    from pipeline.core.app import CONF, load

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg, sections = load(compose(config_name="config", overrides=["profile=smoke"]))
    exp = experiments.get("cartpole")(sections["cartpole"], cfg.seed)
    with np.load(trained / "cartpole" / "history.npz") as h:
        expected = exp.generalise(h["theta"][:, -1])
    assert alone["policy"] == str(policy)
    assert alone["variants"]["policy"]["success"] == expected["success"][1:2].tolist()
    assert alone["variants"]["policy"]["returns"] == expected["returns"][1:2].tolist()


@pytest.mark.slow
def test_evaluate_tests_a_robot_policy_file(trained, tmp_path):
    policy = trained / "robot" / "policies" / "run_00.json"
    done = run(["pipeline.stages.evaluate", "exp=robot", *SMOKE, f"policy_file={policy}",
                f"hydra.run.dir={tmp_path / 'e'}"])
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads((tmp_path / "e" / "evaluate.json").read_text())
    assert result["policy_file"] == str(policy) and len(result["policy"]["returns"]) == 1


@pytest.mark.slow
def test_a_policy_of_another_experiment_is_refused_in_one_line(trained, tmp_path):
    policy = trained / "robot" / "policies" / "run_00.json"
    done = run(["pipeline.stages.generalise", *SMOKE, f"policy_file={policy}", f"hydra.run.dir={tmp_path / 'g'}"])
    assert done.returncode == 1
    assert done.stderr.strip().splitlines() == [
        f"error: generalise: {policy} is a policy for experiment 'robot', this run's is 'cartpole' "
        "(HYDRA_FULL_ERROR=1 shows the traceback)"]
    assert not (tmp_path / "g" / "generalise.json").exists()
