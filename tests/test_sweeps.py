"""Sweep presets, launcher configs and `pipeline.aggregate` on a real two-job smoke sweep."""

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from pipeline.aggregate import aggregate, load
from pipeline.app import CONF, ROOT
from pipeline.compose import compose as compose_params
from pipeline.config import check

PY = sys.executable
BIN = Path(PY).parent
PRESETS = {
    "regulariser": ({"cartpole.learner.regulariser": "paper,fixed,trace,pinv",
                     "cartpole.learner.alpha": "0,1e-4,1e-3,1e-2,1e-1"}, 20),
    "trials": ({"cartpole.learner.trials_per_update": "10,20,29,39,58,77", "cartpole.learner.alpha": "0,0.01"}, 12),
    "sigma": ({"cartpole.policy.sigma": "0.5,1,2,4,8", "cartpole.learner.alpha": "0,0.01"}, 10),
    "degree": ({"cartpole.policy.degrees": "[2,2],[4,4],[6,6],[10,10],[14,14]", "cartpole.learner.alpha": "0,0.01"},
               10),
}


def hydra_composed(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=True)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_composes_with_sweeper_params_and_fixed_dir(name):
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params, n_jobs = PRESETS[name]
    cfg = hydra_composed(f"+sweep={name}")
    assert dict(cfg.hydra.sweeper.params) == params
    assert cfg.hydra.sweep.dir == f"multirun/sweeps/{name}"
    # one directory per job number: the jobs of a sweep never collide
    assert OmegaConf.to_container(cfg.hydra.sweep)["subdir"] == "${hydra.job.num}"
    assert "fresh_sweep_dir" in cfg.hydra.callbacks
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    assert len(BasicSweeper.split_arguments(parsed, None)[0]) == n_jobs
    # the preset adds no job config key: the strict schema accepts it, and it equals the main config
    job = OmegaConf.to_container(cfg)
    job.pop("hydra")
    check(OmegaConf.create(job))
    plain = OmegaConf.to_container(hydra_composed())
    plain.pop("hydra")
    assert job == plain


def test_main_composition_needs_no_sweep():
    cfg = hydra_composed()
    assert "sweep" not in cfg.hydra.runtime.choices
    assert not cfg.hydra.sweeper.params
    assert (ROOT / "params.yaml").read_text() == compose_params()


def test_local_launcher_is_joblib_with_two_jobs():
    cfg = hydra_composed("hydra/launcher=local")
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher")
    assert cfg.hydra.launcher.n_jobs == 2


def test_slurm_launcher_composes():
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher",
                        reason="hydra-submitit-launcher is the optional extra 'slurm' (uv sync --extra slurm)")
    cfg = hydra_composed("+sweep=regulariser", "hydra/launcher=slurm", "hydra.launcher.partition=cpu")
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher.partition == "cpu" and launcher.cpus_per_task == 2 and launcher.timeout_min > 0
    assert launcher.submitit_folder == "multirun/sweeps/regulariser/.submitit/%j"


def _run(args, cwd=ROOT):
    env = dict(os.environ, PATH=f"{BIN}:{os.environ.get('PATH', '')}", HYDRA_FULL_ERROR="1")
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture(scope="module")
def smoke_sweep(tmp_path_factory):
    """Two real jobs of the regulariser preset on the smoke profile (a few seconds)."""
    sweep = tmp_path_factory.mktemp("sweeps") / "reg"
    args = [PY, "-m", "pipeline.train", "-m", "+sweep=regulariser", "learner.regulariser=fixed",
            "learner.alpha=0,0.01", "profile=smoke", "train.runs=1", "learner.updates=1", "workers=1",
            "progress=false", f"hydra.sweep.dir={sweep}"]
    res = _run(args)
    assert res.returncode == 0, res.stderr[-3000:]
    return sweep, args


def _table(out):
    with open(out / "table.csv") as fh:
        return list(csv.DictReader(fh))


def test_aggregate_collects_both_jobs(smoke_sweep, tmp_path):
    sweep, _ = smoke_sweep
    out, jobs = aggregate(sweep, "reg", tmp_path)
    assert [j.status for j in jobs] == ["ok", "ok"]
    for f in ("table.csv", "table.md", "figure.png"):
        assert (out / f).stat().st_size > 0, f
    rows = _table(out)
    # the swept key is a column; a key every job shares is in the overrides column
    assert [(r["job"], r["learner.alpha"]) for r in rows] == [("0", "0"), ("1", "0.01")]
    assert all("cartpole.learner.regulariser=fixed" in r["overrides"].split() for r in rows)
    for r in rows:
        assert r["runs"] == "1" and r["updates"] == "1" and r["horizon"] == "250"
        assert float(r["final_mean"]) >= -250 and r["collapsed"] in ("0", "1")
    md = (out / "table.md").read_text()
    assert "2 jobs, 2 ok" in md and "| 0.01 |" in md
    # outputs are never overwritten silently
    with pytest.raises(FileExistsError, match="--force"):
        aggregate(sweep, "reg", tmp_path)
    aggregate(sweep, "reg", tmp_path, force=True)


def test_aggregate_reports_a_job_without_summary(smoke_sweep, tmp_path):
    sweep, _ = smoke_sweep
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(sweep, broken)
    (broken / "1" / "summary.json").unlink()
    shutil.rmtree(broken / "0")  # a job that never started: no directory at all
    res = _run([PY, "-m", "pipeline.aggregate", str(broken), "--name", "broken", "--out", str(tmp_path / "out")])
    assert res.returncode == 0, res.stderr
    assert "job 1: missing: summary.json not found" in res.stderr
    assert "job 0: missing: no job directory" in res.stderr
    rows = _table(tmp_path / "out" / "broken")
    assert [(r["job"], r["status"], r["learner.alpha"]) for r in rows] == [("0", "missing", "0"),
                                                                           ("1", "missing", "0.01")]
    md = (tmp_path / "out" / "broken" / "table.md").read_text()
    assert "2 not ok: job 0 (missing), job 1 (missing)" in md
    strict = _run([PY, "-m", "pipeline.aggregate", str(broken), "--name", "broken", "--out", str(tmp_path / "out"),
                   "--force", "--strict"])
    assert strict.returncode == 3


def test_aggregate_flags_overrides_that_disagree_with_the_result(smoke_sweep, tmp_path):
    sweep, _ = smoke_sweep
    import shutil

    stale = tmp_path / "stale"
    shutil.copytree(sweep, stale)
    ov = stale / "1" / ".hydra" / "overrides.yaml"
    ov.write_text(ov.read_text().replace("cartpole.learner.alpha=0.01", "cartpole.learner.alpha=0.1"))
    jobs = load(stale)
    assert [j.status for j in jobs] == ["ok", "stale"]


def test_second_sweep_into_the_same_dir_is_refused_before_any_job(smoke_sweep):
    sweep, args = smoke_sweep
    before = (sweep / "0" / ".hydra" / "overrides.yaml").stat().st_mtime_ns
    res = _run(args)
    assert res.returncode != 0
    assert "already exists" in res.stderr
    assert (sweep / "0" / ".hydra" / "overrides.yaml").stat().st_mtime_ns == before
