"""A stage skips Hydra's probe of the run mode only where the probe could find nothing (pipeline.core.app).

``Hydra.get_mode`` composes the whole config to read ``hydra.mode``; :func:`pipeline.core.app.mode_is_unset` says
when no ``hydra.mode`` can be set, and the stage then answers "none" without composing. These tests hold that
answer to Hydra's own probe on the configs a stage runs with, and the rule to the arguments that could set a mode.
"""

from __future__ import annotations

import inspect
import re

import pytest
from hydra import initialize_config_dir
from hydra._internal.hydra import Hydra
from hydra.core.global_hydra import GlobalHydra

from conftest import ROOT
from pipeline.core import app

DVC = ["--config-dir", ".", "--config-name", "params"]  # how dvc.yaml runs a stage (in the repository)


@pytest.mark.parametrize("argv", [
    [], ["exp=robot", "seed=3"], ["-m", "seed=0,1"], ["--multirun", "+sweep=sigma"], ["hydra/launcher=local"],
    ["hydra.run.dir=x", "hydra.job.name=train"], DVC + ["hydra.run.dir=.", "hydra.output_subdir=null"],
    DVC + ["-m", "seed=0,1"],
])
def test_where_no_mode_can_be_set_the_probe_is_skipped(argv, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert app.mode_is_unset(argv)


@pytest.mark.parametrize("argv", [
    ["hydra.mode=MULTIRUN"], ["+hydra.mode=RUN"], ["++hydra.mode=MULTIRUN", "seed=1"], ["~hydra.mode"],
    ["hydra={mode: MULTIRUN}"], ["--config-name", "other"], ["-cn", "params"], ["--config-path", "elsewhere"],
    ["--config-dir", "mine"], ["--config-dir=.", "--config-name=params"], DVC[:2] + ["--config-name", "other"],
    ["--info"], ["--cfg", "job"], ["--help"], DVC + ["hydra.mode=MULTIRUN"],
])
def test_where_a_mode_could_be_set_hydra_probes(argv, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert not app.mode_is_unset(argv)


@pytest.mark.parametrize("params", [None, "hydra:\n  mode: MULTIRUN\n", "defaults:\n  - _self_\n", "- a list\n",
                                    "a: [1\n"])
def test_dvcs_form_probes_unless_its_params_file_plainly_sets_no_mode(params, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if params is not None:
        (tmp_path / "params.yaml").write_text(params)
    assert not app.mode_is_unset(DVC)
    (tmp_path / "params.yaml").write_text("seed: 0\nmodules: {}\n")
    assert app.mode_is_unset(DVC)


def test_the_probe_replaced_is_hydras_and_is_put_back():
    assert list(inspect.signature(Hydra.get_mode).parameters) == ["self", "config_name", "overrides"]
    probe = Hydra.get_mode
    with app._no_mode_probe(app.mode_is_unset(["seed=1"])):
        assert Hydra.get_mode is app._mode_unset
    with pytest.raises(RuntimeError), app._no_mode_probe(app.mode_is_unset([])):
        raise RuntimeError
    assert Hydra.get_mode is probe
    with app._no_mode_probe(app.mode_is_unset(["hydra.mode=RUN"])):
        assert Hydra.get_mode is probe


@pytest.mark.slow
@pytest.mark.parametrize("config_dir, config_name, overrides", [
    ("conf", "config", []),
    ("conf", "config", ["+sweep=sigma", "hydra/launcher=local"]),
    ("conf", "config", ["+sweep=robust", "hydra/launcher=slurm"]),
    ("conf", "config", ["hydra/launcher=submitit_local"]),
    ("conf", "config", ["exp=robot", "hydra/launcher=joblib", "+arm=robust-certify"]),
    (".", "params", ["hydra.run.dir=.", "hydra.output_subdir=null", "hydra/job_logging=stdout",
                     "hydra/hydra_logging=disabled", "exp=robot", "variant=enac"]),  # as dvc.yaml runs a stage
])
def test_hydras_own_probe_finds_no_mode_where_it_is_skipped(config_dir, config_name, overrides):
    argv = (["--config-dir", config_dir, "--config-name", config_name] if config_name == "params" else []) + overrides
    assert app.mode_is_unset(argv)
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(ROOT / config_dir), version_base="1.3"):
        assert GlobalHydra.instance().hydra.get_mode(config_name=config_name, overrides=overrides) is None
    GlobalHydra.instance().clear()


def test_the_only_mode_keys_of_conf_are_the_policies_of_the_default_composition():
    """A new file of conf/ with a ``mode:`` key needs its case in the test above (it could set ``hydra.mode``)."""
    files = sorted(str(p.relative_to(ROOT / "conf")) for p in (ROOT / "conf").rglob("*.yaml")
                   if re.search(r"^\s*mode\s*:", p.read_text(encoding="utf-8"), re.MULTILINE))
    assert files == ["experiment/inverted_double_pendulum.yaml", "experiment/inverted_pendulum.yaml",
                     "policy/cartpole.yaml", "policy/robot.yaml"]
