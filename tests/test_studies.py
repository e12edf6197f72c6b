"""Studies (issue 12): the presets compose, a two-value one-run study runs end to end into its table,
figure and statistics, a failed job stays in the table, and the cluster launcher runs a sweep."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from pipeline.core.app import CONF, load
from pipeline.tools.sweeps.study import family, rank_key
from conftest import run_in_process, run_python

TINY = ["progress=false", "workers=1", "cartpole.train.runs=1", "cartpole.learners.reg.updates=2",
        "cartpole.learners.reg.horizon=100", "cartpole.generalise.horizon=100",
        "cartpole.generalise.positions.count=2", "cartpole.generalise.angles.count=2"]
STUDIES = ("trials", "sigma", "degree", "estimator", "step", "regulariser")


def run(args, timeout=600) -> subprocess.CompletedProcess:
    return run_python(args, timeout=timeout)


@pytest.mark.slow
@pytest.mark.parametrize("name", STUDIES)
def test_every_study_preset_composes_at_the_papers_length(name):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"+sweep={name}"], return_hydra_config=True)
    assert cfg.hydra.sweep.dir == f"multirun/studies/{name}"
    assert cfg.variant == "reg" and cfg.cartpole.train.runs == 10 and cfg.cartpole.learners.reg.updates == 200
    params = dict(cfg.hydra.sweeper.params)
    assert params, "the preset sweeps nothing"
    # every swept value composes into a valid config (one Hydra context: its repository caches the YAML files)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        for key, values in params.items():
            for value in str(values).strip('"').replace("],[", "];[").split(";" if "[" in str(values) else ","):
                load(compose(config_name="config", overrides=[f"+sweep={name}", f"{key}={value}"]))


@pytest.mark.slow
def test_the_estimator_arms_set_what_their_names_say():
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        tv = compose(config_name="config", overrides=["+arm=enac_tv-0.8"]).cartpole.learners.reg
        rf = compose(config_name="config", overrides=["+arm=reinforce-0.0018"]).cartpole.learners.reg
        kl = compose(config_name="config", overrides=["+arm=kl-0.07"]).cartpole.learners.reg
    assert (tv.estimator, tv.baseline, tv.learning_rate, tv.step_size) == ("enac", "time-variant", 0.8, "fixed")
    assert (rf.estimator, rf.learning_rate) == ("reinforce", 0.0018)
    assert (kl.step_size, kl.learning_rate) == ("kl", 0.07)
    assert family("arm=enac_tv-0.8") == "enac_tv" and family("policy.sigma=2") == "policy.sigma=2"


@pytest.mark.slow
def test_a_two_value_one_run_study_runs_end_to_end_and_keeps_a_crashed_job(tmp_path):
    sweep = tmp_path / "studies" / "sigma"
    done = run_in_process(["-m", "pipeline.stages.train", "-m", "+sweep=sigma", "cartpole.policy.sigma=1,2", *TINY,
                           f"hydra.sweep.dir={sweep}"])
    assert done.returncode == 0, done.stderr[-3000:]
    # a third job the sweep asked for crashed before writing anything
    multirun = (sweep / "multirun.yaml").read_text()
    (sweep / "multirun.yaml").write_text(multirun.replace("cartpole.policy.sigma=1,2", "cartpole.policy.sigma=1,2,4"))
    out = tmp_path / "reports"
    result = run_in_process(["-m", "pipeline.tools.study", str(tmp_path / "studies"), "--out", str(out)])
    assert result.returncode == 3, result.stderr  # a job not ok: everything written, exit 3
    summary = json.loads((out / "sigma" / "study.json").read_text())
    labels = [(e["label"], e["status"]) for e in summary["jobs"]]
    assert labels == [("policy.sigma=1", "ok"), ("policy.sigma=2", "ok"), ("policy.sigma=4", "missing")]
    first = summary["jobs"][0]["stats"]
    assert first["runs"] == 1 and first["final"]["ci_low"] == first["final"]["ci_high"] == first["final"]["mean"]
    assert first["generalisation"]["starts"] == 4 and first["trials_total"] == 2 * 29
    assert summary["best"] in ("policy.sigma=1", "policy.sigma=2")
    table = (out / "sigma" / "table.md").read_text()
    assert "1 of 3 jobs did not finish: job 2 (policy.sigma=4: missing)" in table
    header, *cells = (line.split("|")[1:-1] for line in table.splitlines() if line.startswith("| "))
    runs = [c.strip() for c in header].index("runs")
    assert [row[runs].strip() for row in cells] == ["1", "1", ""]  # counts stay counts beside a missing job
    assert (out / "sigma" / "figure.png").read_bytes()[:4] == b"\x89PNG"
    json.dumps(summary, allow_nan=False)


def test_ranking_prefers_solving_every_start_then_reward_then_speed():
    def entry(all_starts, mean, reach):
        return {"runs": 2, "final": {"mean": mean}, "efficiency": {"reach": {"median": reach}},
                "generalisation": {"runs_all_starts": 2 if all_starts else 1}}

    ranked = sorted([entry(False, -40, 100), entry(True, -50, 900), entry(True, -50, 300), entry(True, -55, 10)],
                    key=rank_key)
    assert [(e["final"]["mean"], e["efficiency"]["reach"]["median"]) for e in ranked] == \
        [(-50, 300), (-50, 900), (-55, 10), (-40, 100)]


@pytest.mark.slow
def test_the_slurm_launcher_config_composes():
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["+sweep=trials", "hydra/launcher=slurm"],
                      return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher.cpus_per_task == 2 and launcher.submitit_folder == "multirun/studies/trials/.submitit/%j"


@pytest.mark.slow
def test_submitit_local_runs_a_two_job_sweep(tmp_path):
    sweep = tmp_path / "sweep"
    done = run(["-m", "pipeline.stages.train", "-m", "hydra/launcher=submitit_local", "seed=0,1", "profile=smoke",
                *TINY, f"hydra.sweep.dir={sweep}"], timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    seeds = sorted(json.loads((sweep / str(n) / "summary.json").read_text())["seed"] for n in (0, 1))
    assert seeds == [0, 1]
    assert any(Path(sweep, ".submitit").iterdir())  # the jobs went through submitit
