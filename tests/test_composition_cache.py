"""Each composition of ``conf/`` is made once per process for the same inputs (``pipeline.core.composition_cache``):
a hand-run stage composes once (its check's composition is Hydra's run's), a sweep each job once, and what a caller
is handed is what Hydra composes, a new copy each time; what composes differently (another environment, working
directory or config folder, a failed composition, an edited file of ``conf/``: its signature) composes again."""

from __future__ import annotations

import shutil

import pytest
from hydra import compose, initialize_config_dir
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from omegaconf import OmegaConf

from pipeline.core import app, composition, composition_cache
from pipeline.core.config import ConfigError
from conftest import run_in_process


@pytest.fixture
def made(monkeypatch):
    """The overrides of every composition Hydra really makes (its loader's work, under the cache), from now on."""
    made = []
    own = ConfigLoaderImpl._load_configuration_impl

    def counted(loader, config_name, overrides, *args, **kwargs):
        made.append(list(overrides))
        return own(loader, config_name, overrides, *args, **kwargs)

    monkeypatch.setattr(ConfigLoaderImpl, "_load_configuration_impl", counted)
    composition_cache.clear()
    yield made
    composition_cache.clear()


@pytest.fixture
def handed(monkeypatch):
    """The config each stage task is handed (as YAML, unresolved)."""
    handed = []
    prepare = app._prepare

    def recorded(name, outputs, cfg):
        handed.append(OmegaConf.to_yaml(cfg))
        return prepare(name, outputs, cfg)

    monkeypatch.setattr(app, "_prepare", recorded)
    return handed


def _demonstrate(tmp_path):
    return run_in_process(["-m", "pipeline.stages.demonstrate", "exp=cartpole", f"out_dir={tmp_path / 'out'}",
                           f"hydra.run.dir={tmp_path / 'run'}"])


@pytest.mark.slow
def test_a_hand_run_composes_once_and_its_task_gets_what_hydra_composes(tmp_path, made, handed, monkeypatch):
    res = _demonstrate(tmp_path / "a")
    assert res.returncode == 0, res.stderr[-2000:]
    assert made == [["exp=cartpole", f"out_dir={tmp_path / 'a' / 'out'}", f"hydra.run.dir={tmp_path / 'a' / 'run'}",
                     "hydra.job.name=demonstrate", "hydra.mode=RUN"]]
    # the same run with nothing kept: Hydra composes twice (the check, the run) and hands the task the same config
    monkeypatch.setattr(composition_cache, "_key", lambda *args: None)
    res = _demonstrate(tmp_path / "b")
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(made) == 3 and made[1] == made[2]
    kept, fresh = handed
    assert kept.replace(f"{tmp_path}/a", f"{tmp_path}/b") == fresh


@pytest.mark.slow
def test_a_sweep_composes_each_job_once(tmp_path, made):
    """Hydra's basic sweeper composes each job twice (its check of the batch, the launch): the launch is handed
    the check's. (tests/test_in_process.py holds a sweep's outputs to a process's, byte for byte.)"""
    sweep = run_in_process(["-m", "pipeline.stages.train", "-m", "seed=0,1", "profile=smoke", "progress=false",
                            "workers=1", "cartpole.learners.reg.updates=1", f"hydra.sweep.dir={tmp_path / 's'}"])
    assert sweep.returncode == 0, sweep.stderr[-2000:]
    assert len(made) == 3, made  # the sweep's, then each job's
    assert [o for overrides in made[1:] for o in overrides if o.startswith("seed=")] == ["seed=0", "seed=1"]


@pytest.mark.slow
def test_a_kept_composition_is_hydras_and_each_caller_gets_its_own_copy(made):
    first = composition.compose_config(["exp=robot"])
    first.seed = 7  # a caller's change
    again = composition.compose_config(["exp=robot"])
    assert len(made) == 1 and again is not first and again.seed == 0
    composition_cache.clear()
    fresh = composition.compose_config(["exp=robot"])
    assert len(made) == 2
    assert OmegaConf.to_yaml(again) == OmegaConf.to_yaml(fresh)
    assert (OmegaConf.is_struct(again), OmegaConf.is_readonly(again)) == (OmegaConf.is_struct(fresh),
                                                                          OmegaConf.is_readonly(fresh))
    with initialize_config_dir(config_dir=str(composition.CONF), version_base="1.3"):  # Hydra's own compose API
        with_hydra = compose(config_name="config", overrides=["exp=robot"], return_hydra_config=True)
        assert compose(config_name="config", overrides=["exp=robot"], return_hydra_config=True) == with_hydra
    assert len(made) == 2  # the hydra node is removed from the caller's copy, not from the kept one


@pytest.mark.slow
def test_what_composes_differently_composes_again(made, monkeypatch, tmp_path):
    composition.compose_config(["profile=smoke"])
    monkeypatch.setenv("ZPOLICY_TEST_VARIABLE", "1")  # hydra.job.env_copy may copy any variable
    composition.compose_config(["profile=smoke"])
    monkeypatch.chdir(tmp_path)  # hydra.runtime.cwd
    composition.compose_config(["profile=smoke"])
    assert len(made) == 3
    for _ in range(2):  # a refused composition is not kept: its error is Hydra's every time
        with pytest.raises(ConfigError, match="cartpole.nope is not a config key"):
            composition.compose_config(["cartpole.nope=1"])
    assert len(made) == 5
    copy = tmp_path / "conf"  # another config folder (a --config-dir of the user's) composes as Hydra does
    shutil.copytree(composition.CONF, copy)
    with initialize_config_dir(config_dir=str(copy), version_base="1.3"):
        compose(config_name="config")
        compose(config_name="config")
    assert len(made) == 7


def test_the_signature_is_of_every_file_and_its_bytes(tmp_path):
    (tmp_path / "group").mkdir()
    (tmp_path / "config.yaml").write_text("a: 1\n")
    (tmp_path / "group" / "x.yaml").write_text("b: 2\n")
    first = composition_cache._signature(tmp_path)
    (tmp_path / "group" / "x.yaml").write_text("b: 3\n")  # same size, same name
    edited = composition_cache._signature(tmp_path)
    (tmp_path / "group" / "y.yaml").write_text("")
    added = composition_cache._signature(tmp_path)
    (tmp_path / "group" / "y.yaml").unlink()
    assert len({first, edited, added}) == 3 and composition_cache._signature(tmp_path) == edited


@pytest.mark.slow
def test_at_most_keep_compositions_are_kept(made, monkeypatch):
    monkeypatch.setattr(composition_cache, "KEEP", 2)
    for seed in (1, 2, 3, 3, 2, 1):
        composition.compose_config([f"seed={seed}"])
    assert [o[0] for o in made] == ["seed=1", "seed=2", "seed=3", "seed=1"]
