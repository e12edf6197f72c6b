"""Run outcomes (`pipeline.reporting.metrics`), sweep presets and `pipeline.tools.aggregate` on synthetic sweeps.

The sweep directories are built by hand in tmp_path (the layout the train stage writes), so
every expected number follows from the hand-made rewards; the job numbering is checked
against real multiruns of a trivial Hydra app.
"""

import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir

from pipeline.tools.aggregate import aggregate, main
from pipeline.reporting.metrics import below_start, collapsed, hit_floor
from pipeline.tools.sweeps.discover import expand_sweep, expected_jobs, load, stale_reason
from pipeline.tools.sweeps.tables import final_reward_pivot, job_table, short_name, swept_keys

from conftest import PY, ROOT

CONF = ROOT / "conf"

# ----------------------------------------------------------------------------- metrics

H = 10
NAN = np.nan


@pytest.mark.parametrize("eval_reward, hit", [
    ([[-5, -4, -3]], [False]),
    ([[-5, -10, -3]], [True]),          # exactly -H at an update
    ([[-5, -3, -11]], [True]),          # below -H (a run cannot, but <= is the rule)
    ([[-10, -4, -3]], [False]),         # update 0 is the imitation, not an update
    ([[-5, NAN, -3]], [True]),          # NaN counts as hitting the floor
    ([[-5], [-10]], [False, False]),    # no update after the first
    ([[-5, -9.5], [-5, -10]], [False, True]),
])
def test_hit_floor_and_collapsed_on_hand_made_rewards(eval_reward, hit):
    assert hit_floor(eval_reward, H).tolist() == hit
    assert collapsed(eval_reward, H).tolist() == hit


@pytest.mark.parametrize("eval_reward, below", [
    ([[-5, -4, -3]], [False]),
    ([[-5, -1, -6]], [True]),           # only the final reward counts, not the best one
    ([[-5, -10, -5]], [False]),         # equal is not below
    ([[-5, -4, NAN]], [True]),
    ([[NAN, -4, -3]], [True]),
    ([[-5]], [False]),
])
def test_below_start_on_hand_made_rewards(eval_reward, below):
    assert below_start(eval_reward).tolist() == below


def test_collapsed_and_below_start_are_separate_outcomes():
    eval_reward = np.array([[-5, -10, -4],    # collapsed, recovered above the start
                            [-5, -6, -7]])    # never at the floor, ended below the start
    assert collapsed(eval_reward, H).tolist() == [True, False]
    assert below_start(eval_reward).tolist() == [False, True]


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((2, 0)), np.zeros((1, 2, 3))])
def test_metrics_reject_arrays_that_are_not_runs_by_updates(bad):
    with pytest.raises(ValueError, match="shape"):
        hit_floor(bad, H)
    with pytest.raises(ValueError, match="shape"):
        below_start(bad)


def test_hit_floor_rejects_a_non_positive_horizon():
    with pytest.raises(ValueError, match="horizon"):
        hit_floor([[-1.0, -1.0]], 0)


# ----------------------------------------------------------------------------- expansion


def test_expansion_order_first_key_slowest_and_a_repeated_key_keeps_its_place():
    jobs = expand_sweep(["a=1,2", "b=x,y", "c=0", "a=5,6,7"])
    assert jobs == [[f"a={a}", f"b={b}", "c=0"] for a in (5, 6, 7) for b in ("x", "y")]


@pytest.mark.parametrize("sweep", ["a=interval(0,1)", "a=shuffle(1,2,3)", "a=glob(*)"])
def test_expansion_refuses_sweeps_without_a_reproducible_order(sweep):
    with pytest.raises(ValueError, match="a"):
        expand_sweep([sweep])


def _env():
    return dict(os.environ, PYTHONPATH=str(ROOT), HYDRA_FULL_ERROR="1")


def _hydra_app(where: Path, config: dict) -> Path:
    """A trivial Hydra app (it does nothing) with ``config`` as its primary config."""
    (where / "conf").mkdir(parents=True)
    _dump(where / "conf" / "cfg.yaml", config)
    app = where / "app.py"
    app.write_text("import hydra\n\n\n@hydra.main(version_base='1.3', config_path='conf', config_name='cfg')\n"
                   "def main(cfg):\n    pass\n\n\nif __name__ == '__main__':\n    main()\n")
    return app


@pytest.mark.slow
def test_expansion_numbers_the_jobs_as_a_real_hydra_multirun(tmp_path):
    app = _hydra_app(tmp_path, {"a": 1, "b": "x", "c": 0, "d": [1],
                                "hydra": {"sweeper": {"params": {"a": "1,2", "b": "x,y,z"}}}})
    sweep = tmp_path / "sweep"
    res = subprocess.run([PY, str(app), "-m", "c=range(2)", "a=5,6", "d=[1,2],[3]", f"hydra.sweep.dir={sweep}"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300, env=_env())
    assert res.returncode == 0, res.stderr[-3000:]
    expected = expected_jobs(sweep)
    ran = {int(p.name): yaml.safe_load((p / ".hydra" / "overrides.yaml").read_text())
           for p in sweep.iterdir() if p.is_dir()}
    assert len(expected) == len(ran) == 2 * 3 * 2 * 2
    assert [expected[n] for n in sorted(ran)] == [ran[n] for n in sorted(ran)]
    jobs = load(sweep)   # the app wrote no summary.json: every job is listed as missing
    assert [(j.num, j.status) for j in jobs] == [(n, "missing") for n in range(24)]


def _root_callbacks() -> dict:
    return yaml.safe_load((CONF / "config.yaml").read_text())["hydra"]["callbacks"]


@pytest.mark.slow
def test_a_sweep_into_a_used_dir_is_refused_before_any_job(tmp_path):
    """The callbacks of conf/config.yaml, installed in a trivial app."""
    app = _hydra_app(tmp_path, {"a": 1, "hydra": {"callbacks": _root_callbacks()}})
    sweep = tmp_path / "sweep"
    args = [PY, str(app), "-m", "a=1,2", f"hydra.sweep.dir={sweep}"]
    first = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=_env())
    assert first.returncode == 0, first.stderr[-3000:]
    before = (sweep / "0" / ".hydra" / "overrides.yaml").stat().st_mtime_ns
    second = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=_env())
    assert second.returncode != 0 and str(sweep) in second.stderr, second.stderr[-3000:]
    assert (sweep / "0" / ".hydra" / "overrides.yaml").stat().st_mtime_ns == before


# ----------------------------------------------------------------------------- synthetic sweeps

PARAMS = {"cartpole.learners.reg.regulariser": "paper,trace", "cartpole.learners.reg.alpha": "0,0.01"}
TASK = ["variant=reg", "cartpole.train.runs=3"]
JOBS = [("paper", 0.0), ("paper", 0.01), ("trace", 0.0), ("trace", 0.01)]   # first key slowest
REWARDS = {   # (runs, updates + 1) noise-free evaluation returns, H = 10
    0: [[-5, -10, -4], [-5, -6, -7], [-5, -3, -2]],     # run 0 collapses, run 1 ends below the start
    1: [[-5, -4, -3], [-5, -4, -3], [-5, -2, -1]],
    2: [[-5, -10, -4], [-5, -6, -7], [-5, -3, -2]],     # = job 0 (and the same theta: same_as 0)
    3: [[-5, NAN, -4], [-5, -10, -10], [-5, -4, -6]],   # NaN and floor collapse, two end below
}
COLLAPSED = {0: 1, 1: 0, 2: 1, 3: 2}
BELOW = {0: 1, 1: 0, 2: 1, 3: 2}


def _summary(regulariser, alpha, reward):
    reward = np.asarray(reward, float)
    per_run = lambda a: [None if np.isnan(v) else float(v) for v in a]  # noqa: E731
    return {
        "experiment": "cartpole", "variant": "reg", "seed": 0, "runs": reward.shape[0],
        "learner": {"horizon": H, "updates": reward.shape[1] - 1, "trials_per_update": 29, "alpha": alpha,
                    "regulariser": regulariser},
        "policy": {"degrees": [10, 10], "sigma": 2.0, "mode": "z"},
        "simulated_steps_upper_bound": 1000,
        "eval_reward_initial": per_run(reward[:, 0]), "eval_reward_final": per_run(reward[:, -1]),
        "trial_reward_final": per_run(reward[:, -1]), "eval_reward_min": per_run(reward.min(axis=1)),
        "guard_events": 0, "estimator_methods": {"lstsq": 2}, "diverged_trials": 0,
    }


def _dump(path: Path, data) -> None:
    path.write_text(yaml.safe_dump(data, sort_keys=False))  # key order matters: Hydra keeps it


def write_job(job_dir: Path, num: int, overrides: list, summary: dict | None, history: dict | None,
              seconds: float | None = None) -> None:
    (job_dir / ".hydra").mkdir(parents=True)
    _dump(job_dir / ".hydra" / "overrides.yaml", overrides)
    _dump(job_dir / ".hydra" / "hydra.yaml", {"hydra": {"job": {"num": num}}})
    _dump(job_dir / ".hydra" / "config.yaml", {"variant": "reg"})
    (job_dir / "train.log").write_text("")
    if summary is not None:
        (job_dir / "summary.json").write_text(json.dumps(summary))
    if history is not None:
        np.savez(job_dir / "history.npz", **history)
    if seconds is not None:
        (job_dir / "timings.json").write_text(json.dumps({"stage": "train@cartpole-reg", "seconds": seconds}))


def _history(num, reward):
    theta = np.random.default_rng(0 if num == 2 else num).normal(size=(3, 3, 4))
    return {"eval_reward": np.asarray(reward, float), "theta": theta, "lam": np.full((3, 2), 0.5)}


@pytest.fixture
def sweep(tmp_path):
    """Four jobs of a regulariser x alpha sweep; job 3 has no timings.json."""
    root = tmp_path / "sweep"
    root.mkdir()
    params = [f"{k}={v}" for k, v in PARAMS.items()]
    _dump(root / "multirun.yaml", {"hydra": {
        "sweeper": {"_target_": "hydra._internal.core_plugins.basic_sweeper.BasicSweeper", "params": PARAMS},
        "overrides": {"hydra": ["hydra.mode=MULTIRUN"], "task": TASK}, "job": {"name": "train"}}})
    for num, (regulariser, alpha) in enumerate(JOBS):
        overrides = [f"cartpole.learners.reg.regulariser={regulariser}", f"cartpole.learners.reg.alpha={alpha:g}",
                     *TASK]
        write_job(root / str(num), num, overrides, _summary(regulariser, alpha, REWARDS[num]),
                  _history(num, REWARDS[num]), seconds=None if num == 3 else 10.0 + num)
    assert expected_jobs(root) == expand_sweep(params + TASK)
    return root


def _csv(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_aggregate_writes_the_table_the_markdown_and_the_figure(sweep, tmp_path):
    out, jobs = aggregate(sweep, "reg", tmp_path / "out")
    assert [j.status for j in jobs] == ["ok"] * 4
    for f in ("table.csv", "table.md", "figure.png"):
        assert (out / f).stat().st_size > 0, f
    rows = _csv(out / "table.csv")
    # the columns the report stage reads; shared overrides are only in the overrides column
    assert [(r["job"], r["learner.regulariser"], r["learner.alpha"]) for r in rows] == [
        ("0", "paper", "0"), ("1", "paper", "0.01"), ("2", "trace", "0"), ("3", "trace", "0.01")]
    assert "variant" not in rows[0] and "train.runs" not in rows[0]
    assert all({"variant=reg", "cartpole.train.runs=3"} <= set(r["overrides"].split()) for r in rows)
    assert [int(r["collapsed"]) for r in rows] == [COLLAPSED[n] for n in range(4)]
    assert [int(r["below_imitation"]) for r in rows] == [BELOW[n] for n in range(4)]
    assert [r["same_as"] for r in rows] == ["", "", "0", ""]
    assert [r["wall_time_s"] for r in rows] == ["10", "11", "12", ""]
    for num, r in enumerate(rows):
        final = np.asarray(REWARDS[num], float)[:, -1]
        assert float(r["final_mean"]) == pytest.approx(np.mean(final), abs=1e-5)  # %.6g in the csv
        assert (r["runs"], r["updates"], r["horizon"]) == ("3", "2", str(H))
    md = (out / "table.md").read_text()
    assert md.startswith("# Sweep `reg`") and "4 jobs, 4 ok." in md and "\n## Jobs" in md
    assert "Launched as `python -m pipeline.stages.train -m variant=reg cartpole.train.runs=3`." in md
    # outputs are never overwritten silently
    with pytest.raises(FileExistsError, match="--force"):
        aggregate(sweep, "reg", tmp_path / "out")
    aggregate(sweep, "reg", tmp_path / "out", force=True)


def test_pivot_of_the_final_reward(sweep):
    jobs = load(sweep)
    swept, fixed = swept_keys(jobs)
    assert swept == list(PARAMS) and fixed == {"variant": "reg", "cartpole.train.runs": "3"}
    pivot = final_reward_pivot(job_table(jobs, swept), "learner.alpha", "learner.regulariser")
    assert list(pivot.index) == ["0", "0.01"] and list(pivot.columns) == ["paper", "trace"]
    for num, (regulariser, alpha) in enumerate(JOBS):
        final = np.asarray(REWARDS[num], float)[:, -1]
        mean, std = np.nanmean(final), np.nanstd(final)
        assert pivot.loc[f"{alpha:g}", regulariser] == f"{mean:.1f} +- {std:.1f} ({COLLAPSED[num]}/3)"


def test_collapsed_from_the_summary_alone_equals_collapsed_from_the_history(sweep):
    with_history = job_table(load(sweep), list(PARAMS))
    for num in range(4):
        (sweep / str(num) / "history.npz").unlink()
    jobs = load(sweep)
    assert all(j.history is None and "history.npz not found" in j.note for j in jobs)
    without = job_table(jobs, list(PARAMS))
    assert without["collapsed"].tolist() == with_history["collapsed"].tolist() == [COLLAPSED[n] for n in range(4)]
    assert without["below_imitation"].tolist() == [BELOW[n] for n in range(4)]


@pytest.mark.slow
def test_missing_and_extra_jobs_are_listed_never_dropped(sweep, tmp_path):
    import shutil

    shutil.rmtree(sweep / "0")                    # never started
    (sweep / "1" / "summary.json").unlink()       # failed
    write_job(sweep / "7", 7, ["cartpole.learners.reg.alpha=1"], _summary("paper", 1.0, REWARDS[1]), None)
    shutil.copytree(sweep / "2", sweep / "2-again")  # a second directory claiming job 2
    out = tmp_path / "out"
    res = subprocess.run([PY, "-m", "pipeline.tools.aggregate", str(sweep), "--name", "broken", "--out", str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, env=_env())
    assert res.returncode == 0, res.stderr
    assert "job 0: missing: no job directory" in res.stderr
    assert "job 1: missing: summary.json not found" in res.stderr
    assert "job 7: extra: job directory not in the sweep's multirun.yaml" in res.stderr
    assert "job 2: extra: a second directory for job 2" in res.stderr
    rows = _csv(out / "broken" / "table.csv")
    assert [(r["job"], r["status"], r["learner.alpha"]) for r in rows] == [
        ("0", "missing", "0"), ("1", "missing", "0.01"), ("2", "ok", "0"), ("3", "ok", "0.01"),
        ("2", "extra", "0"), ("7", "extra", "1")]
    assert rows[0]["final_mean"] == "" and rows[0]["overrides"].startswith("cartpole.learners.reg.regulariser=paper")
    md = (out / "broken" / "table.md").read_text()
    assert "4 not ok: job 0 (missing), job 1 (missing), job 2 (extra), job 7 (extra)" in md
    assert "missing (job 0)" in md
    assert main([str(sweep), "--name", "broken", "--out", str(out), "--force", "--strict"]) == 3
    assert main([str(sweep), "--name", "broken", "--out", str(out)]) == 1      # exists, no --force


def test_a_job_whose_overrides_or_summary_disagree_is_stale(sweep):
    recorded = sweep / "1" / ".hydra" / "overrides.yaml"
    recorded.write_text(recorded.read_text().replace("alpha=0.01", "alpha=0.1"))
    summary = json.loads((sweep / "3" / "summary.json").read_text())
    summary["learner"]["alpha"] = 0.5
    (sweep / "3" / "summary.json").write_text(json.dumps(summary))
    jobs = load(sweep)
    assert [j.status for j in jobs] == ["ok", "stale", "ok", "stale"]
    assert "differ from the sweep's" in jobs[1].note
    assert "cartpole.learners.reg.alpha=0.01 in .hydra/overrides.yaml but 0.5 in summary.json" in jobs[3].note


@pytest.mark.parametrize("overrides, stale", [
    (["cartpole.learners.reg.alpha=0.01", "cartpole.learners.reg.regulariser=paper"], False),
    (["cartpole.learners.reg.alpha=1e-2"], False),          # Hydra's number, not its spelling
    (["cartpole.learners.reg.alpha=0.1"], True),
    (["cartpole.learners.unreg.alpha=5"], False),           # another variant's learner
    (["variant=unreg"], True),
    (["cartpole.policy.sigma=4"], True),
    (["cartpole.policy.degrees=[10,10]"], False),
    (["cartpole.policy.degrees=[4,4]"], True),
    (["cartpole.train.runs=3"], False),
    (["cartpole.train.runs=5"], True),
    (["seed=1"], True),
    (["exp=robot"], True),
    (["workers=1", "+sweep=regulariser"], False),
])
def test_stale_reason_compares_overrides_with_the_summary(overrides, stale):
    summary = _summary("paper", 0.01, REWARDS[1])
    assert bool(stale_reason(overrides, summary)) == stale


def test_same_as_names_the_first_identical_job_only(sweep):
    np.savez(sweep / "2" / "history.npz", **{**_history(2, REWARDS[2]), "theta": np.zeros((3, 3, 4))})
    assert [j.same_as for j in load(sweep)] == [None, None, None, None]


@pytest.mark.slow
def test_without_multirun_yaml_the_job_dirs_are_listed(sweep, tmp_path):
    (sweep / "multirun.yaml").unlink()
    out, jobs = aggregate(sweep, "dirs", tmp_path)
    assert [(j.num, j.status) for j in jobs] == [(n, "ok") for n in range(4)]
    assert "expected jobs are unknown" in (out / "table.md").read_text()


def test_another_sweeper_gives_no_expected_jobs(sweep):
    config = yaml.safe_load((sweep / "multirun.yaml").read_text())
    config["hydra"]["sweeper"]["_target_"] = "hydra_plugins.hydra_optuna_sweeper.optuna_sweeper.OptunaSweeper"
    _dump(sweep / "multirun.yaml", config)
    assert expected_jobs(sweep) is None


@pytest.mark.slow
def test_an_unknown_axis_is_an_error(sweep, tmp_path, capsys):
    assert main([str(sweep), "--name", "x", "--out", str(tmp_path), "--x", "policy.sigma"]) == 1
    assert "not a swept key; swept: learner.regulariser, learner.alpha" in capsys.readouterr().err
    assert main([str(sweep), "--name", "x", "--out", str(tmp_path), "--x", "cartpole.learners.reg.regulariser"]) == 0


@pytest.mark.parametrize("key, short", [
    ("cartpole.learners.reg.alpha", "learner.alpha"), ("cartpole.learners.reg.regulariser", "learner.regulariser"),
    ("robot.learners.unreg.trials_per_update", "learner.trials_per_update"),
    ("cartpole.policy.sigma", "policy.sigma"), ("cartpole.train.runs", "train.runs"),
    ("variant", "variant"), ("+sweep", "sweep"), ("seed", "seed"),
])
def test_short_names_strip_the_experiment_and_the_variant(key, short):
    assert short_name(key) == short


# ----------------------------------------------------------------------------- presets and launchers

PRESETS = {
    "regulariser": ({"cartpole.learners.reg.regulariser": "paper,fixed,trace,pinv",
                     "cartpole.learners.reg.alpha": "0,1e-4,1e-3,1e-2,1e-1"}, 20),
    "trials": ({"cartpole.learners.reg.trials_per_update": "19,29,38,58"}, 4),
    "sigma": ({"cartpole.policy.sigma": "0.5,1,2,4"}, 4),
    "degree": ({"cartpole.policy.degrees": "[2,2],[4,4],[6,6],[10,10],[14,14]"}, 5),
    "estimator": ({"+arm": "enac-0.0025,enac-0.005,enac-0.01,enac_tv-0.4,enac_tv-0.8,enac_tv-1.6,"
                           "reinforce-0.0009,reinforce-0.0018,reinforce-0.0036"}, 9),
    "step": ({"+arm": "enac-0.0025,enac-0.005,enac-0.01,kl-0.018,kl-0.07,kl-0.28"}, 6),
}


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_file_sweeps_the_reg_learner_and_inherits_the_callback(name):
    params, n_jobs = PRESETS[name]
    text = (CONF / "sweep" / f"{name}.yaml").read_text()
    preset = yaml.safe_load(text)
    assert text.startswith("# @package _global_\n")
    assert preset["variant"] == "reg" and set(preset) == {"variant", "cartpole", "hydra"}
    assert preset["cartpole"] == {"train": {"runs": 10}}  # the studies' size; updates are the paper's 200
    assert "callbacks" not in preset["hydra"]   # conf/config.yaml installs it once
    assert {k: str(v) for k, v in preset["hydra"]["sweeper"]["params"].items()} == params
    assert preset["hydra"]["sweep"]["dir"] == f"multirun/studies/{name}"
    assert len(expand_sweep([f"{k}={v}" for k, v in params.items()])) == n_jobs
    assert f"{n_jobs} jobs" in text


def hydra_composed(*overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=True)


@pytest.mark.parametrize("name", sorted(PRESETS))
@pytest.mark.slow
def test_preset_composes_with_the_root_sweep_settings(name):
    from omegaconf import OmegaConf

    params, _ = PRESETS[name]
    cfg = hydra_composed(f"+sweep={name}")
    assert dict(cfg.hydra.sweeper.params) == params
    assert cfg.hydra.sweep.dir == f"multirun/studies/{name}"
    # one directory per job number: the jobs of a sweep never collide
    assert OmegaConf.to_container(cfg.hydra.sweep)["subdir"] == "${hydra.job.num}"
    # the presets set no callback: they inherit the root config's
    assert cfg.hydra.callbacks and OmegaConf.to_container(cfg.hydra.callbacks) == _root_callbacks()
    # the preset changes no job config key but the variant and the number of runs
    job, plain = OmegaConf.to_container(cfg), OmegaConf.to_container(hydra_composed())
    job.pop("hydra"), plain.pop("hydra")
    assert job["variant"] == "reg" and job["cartpole"]["train"]["runs"] == 10
    job["cartpole"]["train"]["runs"] = plain["cartpole"]["train"]["runs"]
    assert {**job, "variant": plain["variant"]} == plain


@pytest.mark.slow
def test_main_composition_needs_no_sweep():
    cfg = hydra_composed()
    assert "sweep" not in cfg.hydra.runtime.choices
    assert not cfg.hydra.sweeper.params


@pytest.mark.slow
def test_local_launcher_is_joblib_with_two_jobs():
    cfg = hydra_composed("hydra/launcher=local")
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher")
    assert cfg.hydra.launcher.n_jobs == 2


@pytest.mark.slow
def test_slurm_launcher_composes():
    # the extra slurm, which make setup installs (uv sync --all-extras): missing is a failure, not a skip
    import hydra_plugins.hydra_submitit_launcher  # noqa: F401
    cfg = hydra_composed("+sweep=regulariser", "hydra/launcher=slurm", "hydra.launcher.partition=cpu")
    launcher = cfg.hydra.launcher
    assert launcher._target_ == "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"
    assert launcher.partition == "cpu" and launcher.cpus_per_task == 2 and launcher.timeout_min > 0
    assert launcher.submitit_folder == "multirun/studies/regulariser/.submitit/%j"
