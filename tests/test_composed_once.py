"""A hand-run stage composes ``conf/`` once: Hydra's run is handed the composition of the stage's check
(``pipeline.core.app._ComposedOnce``), and gets the very config it would have composed itself."""

from __future__ import annotations

import contextlib

import pytest
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from omegaconf import OmegaConf

from pipeline.core import app
from conftest import run_in_process


@pytest.fixture
def compositions(monkeypatch):
    """The config names and overrides of every composition Hydra's loader really makes, and the config each
    stage task was handed (as YAML, unresolved)."""
    made, handed = [], []
    own = ConfigLoaderImpl.load_configuration

    def counted(loader, config_name, overrides, *args, **kwargs):
        made.append((config_name, list(overrides)))
        return own(loader, config_name, overrides, *args, **kwargs)

    prepare = app._prepare

    def recorded(name, outputs, cfg):
        handed.append(OmegaConf.to_yaml(cfg))
        return prepare(name, outputs, cfg)

    monkeypatch.setattr(ConfigLoaderImpl, "load_configuration", counted)
    monkeypatch.setattr(app, "_prepare", recorded)
    return made, handed


@pytest.fixture
def left_kept(monkeypatch):
    """How many kept compositions each stage run left unused when it ended."""
    left = []
    leave = app._ComposedOnce.__exit__

    def recorded(self, *exc):
        left.append(len(self._kept))
        return leave(self, *exc)

    monkeypatch.setattr(app._ComposedOnce, "__exit__", recorded)
    return left


def _demonstrate(tmp_path, name: str):
    return run_in_process(["-m", "pipeline.stages.demonstrate", "exp=cartpole", f"out_dir={tmp_path / name}",
                           f"hydra.run.dir={tmp_path / 'run'}"])


@pytest.mark.slow
def test_a_hand_run_composes_once_and_hydra_gets_what_it_would_compose(tmp_path, compositions, left_kept,
                                                                        monkeypatch):
    made, handed = compositions
    res = _demonstrate(tmp_path / "a", "out")
    assert res.returncode == 0, res.stderr[-2000:]
    assert left_kept == [0]  # the check's composition was Hydra's
    assert made == [("config", ["exp=cartpole", f"out_dir={tmp_path / 'a' / 'out'}",
                                f"hydra.run.dir={tmp_path / 'a' / 'run'}", "hydra.job.name=demonstrate",
                                "hydra.mode=RUN"])]
    # the same run with nothing kept: Hydra composes again, and hands the task the same config
    monkeypatch.setattr(app._ComposedOnce, "keeping", lambda self: contextlib.nullcontext())
    res = _demonstrate(tmp_path / "b", "out")
    assert res.returncode == 0, res.stderr[-2000:]
    assert len(made) == 3 and made[1] == made[2]
    kept, fresh = handed
    assert kept.replace(f"{tmp_path}/a", f"{tmp_path}/b") == fresh
    assert ConfigLoaderImpl.load_configuration.__name__ == "counted"  # the loader is Hydra's again after a run


@pytest.mark.slow
def test_a_multirun_composes_as_hydra_does_and_a_refused_run_drops_what_it_kept(tmp_path, compositions, left_kept):
    made, _ = compositions
    sweep = run_in_process(["-m", "pipeline.stages.train", "-m", "seed=0,1", "profile=smoke", "progress=false",
                            "workers=1", "cartpole.learners.reg.updates=1", f"hydra.sweep.dir={tmp_path / 's'}"])
    assert sweep.returncode == 0, sweep.stderr[-2000:]
    # Hydra's own five: the sweep's, and each job's twice (its sweeper's check of the batch, its launch)
    assert len(made) == 5 and left_kept == [0]
    assert [o for _, overrides in made[1:] for o in overrides if o.startswith("seed=")] == ["seed=0", "seed=1"] * 2
    made.clear()
    refused = run_in_process(["-m", "pipeline.stages.train", "cartpole.learners.reg.alpha=abc",
                              f"hydra.run.dir={tmp_path / 'r'}"])
    assert refused.returncode == 2 and len(made) == 1
    assert left_kept == [0, 1]  # the check's composition, unused (Hydra never ran), dropped with the run
    assert ConfigLoaderImpl.load_configuration.__name__ == "counted"
