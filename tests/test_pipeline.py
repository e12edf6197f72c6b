"""The pipeline: composition, strict config, bad inputs, Hydra sweeps and the smoke `dvc repro`."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from pipeline.app import CONF, ROOT, _expand_shorthand
from pipeline.compose import compose as compose_params
from pipeline.config import ConfigError, check, make_learner

PY = sys.executable
BIN = Path(PY).parent


def run(args, cwd=ROOT, timeout=600, env=None):
    full_env = dict(os.environ, PATH=f"{BIN}:{os.environ.get('PATH', '')}", HYDRA_FULL_ERROR="1",
                    DVC_NO_ANALYTICS="1", **(env or {}))
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=full_env)


def test_committed_params_are_the_composition_of_conf():
    with open(ROOT / "params.yaml") as fh:
        committed = fh.read()
    assert committed == compose_params(), "params.yaml is stale: run `python -m pipeline.compose`"


def composed(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def test_unknown_keys_are_errors():
    cfg = check(composed())
    cfg["cartpole"]["learner"]["alpah"] = 0.1
    with pytest.raises(ConfigError, match="cartpole.learner.alpah"):
        check(cfg)
    cfg = check(composed())
    cfg["cartpole"]["plant"]["mass_cartt"] = 1.0
    from pipeline.config import make_plant

    with pytest.raises(ConfigError, match="mass_cartt"):
        make_plant(cfg["cartpole"]["plant"])
    cfg = check(composed())
    cfg["cartpole"]["train"]["variants"]["reg"]["alhpa"] = 1
    with pytest.raises(ConfigError, match="alhpa"):
        make_learner(cfg["cartpole"], "reg")


def test_misspelt_override_fails_the_app():
    res = run([PY, "-m", "pipeline.anchor", "cartpole.anchor.rr=1", "hydra.run.dir=/tmp/zpolicy-never"])
    assert res.returncode != 0
    assert "rr" in res.stderr


def test_shorthand_overrides_target_the_selected_experiment():
    assert _expand_shorthand(["learner.alpha=0,0.1", "seed=1"]) == ["cartpole.learner.alpha=0,0.1", "seed=1"]
    assert _expand_shorthand(["exp=robot", "+policy.sigma=1"]) == ["exp=robot", "+robot.policy.sigma=1"]


def test_demonstration_with_nan_is_rejected(tmp_path):
    from pipeline.imitate import load_demo

    e = np.zeros((50, 2))
    e[10, 1] = np.nan
    np.savez(tmp_path / "demo.npz", e=e, u_parts=np.zeros((50, 2)), alive=np.ones(50, bool))
    with pytest.raises(ValueError, match="NaN"):
        load_demo(tmp_path / "demo.npz")
    np.savez(tmp_path / "demo2.npz", e=np.zeros((50, 2)), u_parts=np.zeros((40, 2)), alive=np.ones(50, bool))
    with pytest.raises(ValueError, match="u_parts"):
        load_demo(tmp_path / "demo2.npz")


def test_two_job_sweep_on_smoke_profile_never_collides(tmp_path):
    sweep = tmp_path / "sweep"
    args = [PY, "-m", "pipeline.train", "-m", "learner.alpha=0,0.01", "profile=smoke", "train.runs=1",
            "learner.updates=1", "workers=1", "progress=false", f"hydra.sweep.dir={sweep}"]
    res = run(args)
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert [p.name for p in jobs] == ["0", "1"]
    alphas = []
    for job in jobs:
        summary = json.loads((job / "summary.json").read_text())
        alphas.append(summary["learner"]["alpha"])
        with np.load(job / "history.npz") as h:
            assert h["eval_reward"].shape == (1, 2)
    assert alphas == [0.0, 0.01]
    # running the same sweep again would overwrite results it did not produce: refused
    again = run(args)
    assert again.returncode != 0
    assert "already exists" in again.stderr


def _copy_repo(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for rel in files:
        src = ROOT / rel
        if not src.is_file():
            continue
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, target)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    subprocess.run(["git", "add", "-A"], cwd=dest, check=True)
    subprocess.run(["git", "-c", "user.email=ci@localhost", "-c", "user.name=ci", "commit", "-qm", "copy"], cwd=dest,
                   check=True)


def test_smoke_pipeline_reproduces_from_nothing(tmp_path):
    repo = tmp_path / "repo"
    _copy_repo(repo)
    for out in ("data", "reports/figures", "reports/plots", "reports/metrics"):
        shutil.rmtree(repo / out, ignore_errors=True)
    (repo / "dvc.lock").unlink(missing_ok=True)
    res = run([PY, "-m", "pipeline.compose", "profile=smoke"], cwd=repo)
    assert res.returncode == 0, res.stderr
    res = run([str(BIN / "dvc"), "repro"], cwd=repo, env={"PYTHONPATH": str(repo)})
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    for rel in ("reports/figures/fig3.png", "reports/plots/fig3.csv", "reports/metrics/cartpole.json",
                "data/cartpole/demo.npz", "data/cartpole/initial.json", "data/cartpole/generalise.json"):
        assert (repo / rel).is_file(), rel
    metrics = json.loads((repo / "reports/metrics/cartpole.json").read_text())
    assert metrics["runs"] == 2 and metrics["updates"] == 3
    for learner in ("regularised", "unregularised"):
        m = metrics[learner]
        for key in ("reward_initial_mean", "reward_final_mean", "reward_final_std", "trial_reward_final_mean",
                    "reward_min"):
            assert m[key] is not None and np.isfinite(m[key]), (learner, key)
        assert m["generalisation_starts"] == 2 * 6
        assert 0 <= m["generalisation_successes"] <= m["generalisation_starts"]
    for rel in ("reports/figures/fig4.png", "reports/figures/fig5.png", "reports/plots/fig4.csv",
                "reports/plots/fig5.csv", "reports/metrics/robot.json", "reports/REPORT.md",
                "data/robot/demo.npz", "data/robot/initial.json", "data/robot/evaluate.json"):
        assert (repo / rel).is_file(), rel
    robot = json.loads((repo / "reports/metrics/robot.json").read_text())
    assert robot["seeds"] == 2 and robot["updates"] == 2 and robot["trials_per_update"] == 14
    for key in ("reward_initial_mean", "reward_final_mean", "intercept_time_initial_s", "intercept_time_final_s",
                "capture_rate_initial", "capture_rate_final"):
        assert robot[key] is not None and np.isfinite(robot[key]), key
    report = (repo / "reports/REPORT.md").read_text()
    assert "n/a" not in report.split("## Figures")[0]  # every row of the paper-vs-ours table is filled
    status = run([str(BIN / "dvc"), "status"], cwd=repo)
    assert "up to date" in status.stdout, status.stdout
