"""A configured experiment (conf/experiment/<name>.yaml alone) from the command line: its one-line errors,
the stages it does not configure, and play on a model without the plants' camera."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from conftest import ROOT, run_in_process


def run(args, tmp_path, timeout=300) -> subprocess.CompletedProcess:
    """A stage's Hydra run directory under ``tmp_path`` (play is no Hydra app); in this process, as a process
    would run it (conftest.run_in_process)."""
    hydra = args[1].startswith("pipeline.stages.")
    return run_in_process([*args, f"hydra.run.dir={tmp_path / 'run'}"] if hydra else args)


def one_line_error(res, words) -> str:
    """The one line on stderr of a stage refused with exit status 2; it names every one of ``words``."""
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    for word in words:
        assert word in lines[0], res.stderr
    return lines[0]


@pytest.mark.parametrize("override, words", [
    ("inverted_pendulum.plant.actuator=motor", ["inverted_pendulum.plant.actuator", "'motor'", "'slide'"]),
    ("inverted_pendulum.plant.model=no/such.xml", ["inverted_pendulum.plant.model", "no such file"]),
    ("inverted_pendulum.plant.inputs.x.quantity=qpos:cart",
     ["inverted_pendulum.plant.inputs", "no joint named 'cart'"]),
    ("inverted_pendulum.plant.failure.angle.quantity=sensor:gyro", ["plant.failure", "no sensor named 'gyro'"]),
    ("inverted_pendulum.policy.degrees=[4]", ["inverted_pendulum.policy.degrees", "x, angle"]),
    ("inverted_pendulum.train.start=[0,0.5,0,0]", ["inverted_pendulum.train.start", "failure rule angle",
                                                   "qpos:hinge = 0.5"]),
    ("inverted_pendulum.train.start=[0,0.1]", ["inverted_pendulum.train.start", "full state of 4 values"]),
    ("inverted_pendulum.demo.kind=mpc", ["inverted_pendulum.demo.kind", "pd, lqr, lqg"]),
    ("inverted_pendulum.gym.inputs=[obs:0,sin:1]", ["inverted_pendulum.gym.inputs", "atan2"]),
    ("inverted_pendulum.media.camera=track", ["inverted_pendulum.media.camera", "a camera of the model", "'track'"]),
    ("inverted_pendulum.media.view.distance=0", ["inverted_pendulum.media.view.distance", "> 0"]),
    # a params.yaml whose model_file is not the file plant.model names (dvc.yaml's deps would track another file)
    ("configured.inverted_pendulum.model_file=old.xml", ["configured.inverted_pendulum.model_file", "'old.xml'",
                                                         "inverted_pendulum.xml", "python -m pipeline.tools.compose"]),
])
@pytest.mark.slow
def test_a_bad_key_is_one_line_naming_it_before_any_work(override, words, tmp_path):
    res = run(["-m", "pipeline.stages.demonstrate", "exp=inverted_pendulum", override, f"out_dir={tmp_path / 'out'}"],
              tmp_path)
    assert one_line_error(res, words).startswith("error: ")
    assert not (tmp_path / "out").exists() and not (tmp_path / "run").exists()


@pytest.mark.parametrize("override, words", [
    ("~configured.inverted_pendulum", ["configured.inverted_pendulum is missing",
                                       "- /registry@_global_.configured.inverted_pendulum: configured"]),
    ("+configured.cartpole={kind: configured}", ["configured.cartpole", "not an experiment without a module"]),
    ("configured.inverted_pendulum.kind=other", ["configured.inverted_pendulum must be the registry entry"]),
])
@pytest.mark.slow
def test_the_registry_must_name_exactly_the_configured_experiments(override, words, tmp_path):
    res = run(["-m", "pipeline.stages.demonstrate", "exp=inverted_pendulum", override, f"out_dir={tmp_path / 'out'}"],
              tmp_path)
    one_line_error(res, words)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("stage, override", [("anchor", "inverted_pendulum.references=null"),
                                             ("generalise", "inverted_pendulum.generalise=null"),
                                             ("evaluate", None), ("references", "inverted_pendulum.references=null")])
@pytest.mark.slow
def test_a_stage_the_experiment_does_not_configure_is_one_line(stage, override, tmp_path):
    """generalise, references (and anchor, which reads references): optional sections of a configured experiment;
    set to null, the experiment has no such stage."""
    res = run(["-m", f"pipeline.stages.{stage}", "exp=inverted_pendulum", f"in_dir={tmp_path}",
               f"out_dir={tmp_path / 'out'}", *([override] if override else [])], tmp_path)
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert res.returncode == 2, res.stderr
    assert lines == [f"error: {stage}: experiment 'inverted_pendulum' does not configure this stage (it has no "
                     f"{lines[0].split('has no ')[1]}"] if lines else False, res.stderr
    assert "Traceback" not in res.stderr + res.stdout


@pytest.mark.slow
def test_score_refuses_an_experiment_without_a_gym_section(tmp_path):
    res = run(["-m", "pipeline.stages.score", "exp=cartpole", f"in_dir={tmp_path}", f"out_dir={tmp_path / 'out'}"],
              tmp_path)
    assert res.returncode == 2 and "stage score runs configured experiments" in res.stderr


@pytest.mark.slow
def test_play_falls_back_to_the_free_camera(tmp_path):
    # the deployed policy file the pipeline commits (gym_metrics), played on Gymnasium's model, which names no
    # camera "track"
    policy = ROOT / "reports/policies/inverted_pendulum.json"
    gif = tmp_path / "clip.gif"
    res = run(["-m", "pipeline.tools.play", "--policy", str(policy), "--horizon", "20", "--video", str(gif)], tmp_path)
    assert res.returncode == 0, res.stderr
    assert "inverted_pendulum" in res.stdout and "ran to the horizon" in res.stdout
    assert gif.stat().st_size > 0


def test_the_docs_show_a_whole_plant_file_as_it_is():
    # docs/adding-a-plant.md shows conf/experiment/inverted_pendulum.yaml in full: the copy is the file
    page = (ROOT / "docs" / "adding-a-plant.md").read_text()
    section = page[page.index("# Adding a plant by configuration"):]
    section = section[:section.index("\n## ", 1)]
    blocks = section.split("```yaml\n")[1:]
    assert len(blocks) == 1, "the section shows one YAML file"
    assert blocks[0].split("```")[0] == (ROOT / "conf/experiment/inverted_pendulum.yaml").read_text()


@pytest.mark.slow
def test_the_model_file_is_a_path_dvc_can_track():
    """A package's MJCF lies under .venv/ (what the stages run), a repository file relative to the repository."""
    from importlib import resources

    from pipeline.core.app import compose_config
    from pipeline.core.config import plain
    from pipeline.experiments.configured import tracked_model_file

    asset = str(resources.files("gymnasium").joinpath("envs/mujoco/assets/inverted_pendulum.xml"))
    expected = ".venv/" + os.path.relpath(asset, os.path.abspath(sys.prefix)).replace(os.sep, "/")
    assert expected.startswith(".venv/lib/python3.11/site-packages/gymnasium/"), expected
    assert tracked_model_file("gymnasium:envs/mujoco/assets/inverted_pendulum.xml") == expected
    assert plain(compose_config([]))["configured"]["inverted_pendulum"]["model_file"] == expected
    inside = ROOT / "zpolicy" / "plants" / ".." / "plants" / "cartpole" / "cartpole.xml"
    assert tracked_model_file(str(inside)) == "zpolicy/plants/cartpole/cartpole.xml"
    with pytest.raises(ValueError, match="no such file"):
        tracked_model_file("no/such.xml")


@pytest.mark.slow
def test_generalise_runs_every_run_from_the_slice_and_applies_the_target_rules():
    """ConfiguredExperiment.generalise: the slice's starts (first fastest), a success per run and start."""
    import numpy as np

    from pipeline.core.composition import compose_config, load

    run, sections = load(compose_config(["profile=smoke", "exp=inverted_pendulum"]), only_run_experiment=True)
    assert run.generalised == {n: {"model_file": run.configured[n]["model_file"]}
                               for n in ("inverted_pendulum", "inverted_double_pendulum")}
    from pipeline.experiments import experiment_class

    exp = experiment_class("inverted_pendulum")(sections["inverted_pendulum"], run.seed)
    grid = exp.cfg.generalise
    starts = exp.slice_starts(grid)
    assert starts.shape == (grid.first.count * grid.second.count, 4)
    np.testing.assert_array_equal(starts[: grid.first.count, grid.first.coordinate], grid.first.values())
    np.testing.assert_array_equal(starts[:: grid.first.count, grid.second.coordinate], grid.second.values())
    zero = np.zeros((2, exp.controller.n_params))  # u = 0: the pole falls from a tilted start, not from upright
    res = exp.generalise(zero)
    assert res["attempts"] == 2 * starts.shape[0] and res["success"].shape == (2, starts.shape[0])
    tilted = np.abs(starts[:, 1]) > 0.1
    assert not res["success"][:, tilted].any() and res["failed"][:, tilted].all()
    assert exp.generalise_rule == "no failure within the horizon"


@pytest.mark.parametrize("mapping, stage", [("generalised", "generalise_model"), ("referenced", "references_model")])
@pytest.mark.slow
def test_a_stale_derived_entry_is_one_line(mapping, stage, tmp_path):
    res = run(["-m", "pipeline.stages.demonstrate", "exp=inverted_pendulum", f"{mapping}={{}}",
               f"out_dir={tmp_path / 'out'}"], tmp_path)
    one_line_error(res, [f"{mapping}.inverted_pendulum is None", "python -m pipeline.tools.compose", stage])


@pytest.mark.parametrize("override, words", [
    ("inverted_pendulum.references.q=[1,1]", ["inverted_pendulum.references.q", "4 weights"]),
    ("inverted_pendulum.references.r=0", ["inverted_pendulum.references.r", "> 0"]),
    ("inverted_pendulum.references.perturbations=[]", ["inverted_pendulum.references.perturbations", "non-empty"]),
])
@pytest.mark.slow
def test_a_bad_references_key_is_one_line_naming_it(override, words, tmp_path):
    res = run(["-m", "pipeline.stages.references", "exp=inverted_pendulum", override, f"in_dir={tmp_path}",
               f"out_dir={tmp_path / 'out'}"], tmp_path)
    one_line_error(res, words)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("override, words", [
    ("~modules.cartpole", ["modules.cartpole is missing", "- /registry@_global_.modules.cartpole: cartpole"]),
    ("modules.cartpole.plant=no_such_plant", ["modules.cartpole must be the registry entry", "no_such_plant"]),
    ("+modules.inverted_pendulum={kind: module, plant: cartpole}",
     ["modules.inverted_pendulum", "not an experiment with a module"]),
    ("trained={}", ["trained is {}", "cartpole-reg", "python -m pipeline.tools.compose"]),
    ("evaluated={}", ["evaluated is {}", "robot-enac", "evaluate section"]),
])
@pytest.mark.slow
def test_the_experiments_with_a_module_name_themselves_and_their_learners(override, words, tmp_path):
    """dvc.yaml's demonstrate, imitate (modules), train (trained) and evaluate (evaluated) run over these mappings."""
    exp = "robot" if override.startswith("evaluated") else "cartpole"
    res = run(["-m", "pipeline.stages.demonstrate", f"exp={exp}", override, f"out_dir={tmp_path / 'out'}"], tmp_path)
    one_line_error(res, words)
    assert not (tmp_path / "out").exists()
