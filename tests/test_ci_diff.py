"""ci/verdict.py: the CI verdict on `dvc metrics diff --all --json` of the smoke run against reports/smoke/.

The synthetic diffs below have the shape DVC 3.67 writes (checked on a scratch git+dvc repository):
``{path: {dotted.key: {"old": ..., "new": ..., "diff": ...}}}``; ``diff`` only for numbers, a missing
side is ``null`` (a metric recorded as null, how the pipeline writes NaN, looks the same), NaN is the
bare ``NaN`` token, and lists are skipped. No pipeline runs here.
"""

import importlib.util
import json
import math

import pytest

from conftest import ROOT

_spec = importlib.util.spec_from_file_location("ci_verdict", ROOT / "ci" / "verdict.py")
verdict = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(verdict)

CARTPOLE = "reports/metrics/cartpole.json"
ROBOT = "reports/metrics/robot.json"


def entry(old, new):
    e = {"old": old, "new": new}
    if isinstance(old, (int, float)) and isinstance(new, (int, float)):
        e["diff"] = new - old
    return e


def smoke_diff(**changes):
    """A `dvc metrics diff --all --json` of a smoke run that reproduced the baseline, plus ``changes``."""
    cart = {
        "trials_per_update": entry(29, 29),
        "regularised.reward_final_mean": entry(-133.0, -133.0),
        "regularised.trial_reward_final_mean": entry(-186.4655172413793, -186.4655172413793),
        "unregularised.reward_final_mean": entry(-179.0, -179.0),
        "unregularised.mean_step_norm": entry(73.1125044030145, 73.1125044030145),
        "train_wall_time_s.reg": entry(2.887, 4.938),  # timings always move: ignored
    }
    robot = {
        "reward_final_mean": entry(-157.79178693037113, -157.79178693037113),
        "intercept_time_final_s": entry(5.261111111111112, 5.261111111111112),
        "capture_rate_final": entry(1.0, 1.0),
    }
    for key, e in changes.items():
        path, metric = key.split("__", 1)  # cartpole__regularised__x -> cartpole.json, regularised.x
        metric = metric.replace("__", ".")
        (cart if path == "cartpole" else robot)[metric] = e
    return {CARTPOLE: cart, ROBOT: robot}


def run(tmp_path, diff, *args, text=None):
    f = tmp_path / "metrics.json"
    f.write_text(text if text is not None else json.dumps(diff))
    return verdict.main([str(f), *args])


def failures(diff, **kw):
    return {(p, k): why for p, k, _o, _n, status, why in verdict.verdict(diff, **kw) if status == verdict.FAIL}


def test_identical_smoke_metrics_pass(tmp_path, capsys):
    assert failures(smoke_diff()) == {}
    assert run(tmp_path, smoke_diff()) == 0
    out = capsys.readouterr().out
    assert "pass" in out and "train_wall_time_s.reg" in out  # the timing is listed as ignored


def test_silently_changed_smoke_metric_fails(tmp_path, capsys):
    """A code change moved a smoke result but reports/smoke/ was not updated: CI must fail and say which."""
    diff = smoke_diff(robot__reward_final_mean=entry(-157.79178693037113, -157.79))
    assert set(failures(diff)) == {(ROBOT, "reward_final_mean")}
    assert run(tmp_path, diff) == 1
    out = capsys.readouterr().out
    assert "FAIL" in out and "reward_final_mean" in out and "make smoke" in out


def test_change_within_tolerance_passes():
    old = -186.4655172413793
    tiny = smoke_diff(cartpole__regularised__x=entry(old, old * (1 + 1e-9)))  # below rel 1e-7
    assert failures(tiny) == {}
    small = smoke_diff(cartpole__regularised__x=entry(old, old + 1e-4))  # 5.4e-7 relative
    assert set(failures(small)) == {(CARTPOLE, "regularised.x")}
    assert failures(small, abs_tol=1e-3) == {}


def test_tolerance_from_flags_and_environment(tmp_path, monkeypatch):
    diff = smoke_diff(cartpole__unregularised__mean_step_norm=entry(73.1125044030145, 73.1125544030145))
    assert run(tmp_path, diff) == 1  # moved by 5e-5, 6.8e-7 relative
    assert run(tmp_path, diff, "--rel-tol", "1e-6") == 0
    monkeypatch.setenv("ZP_SMOKE_REL_TOL", "1e-6")
    assert run(tmp_path, diff) == 0
    monkeypatch.delenv("ZP_SMOKE_REL_TOL")
    monkeypatch.setenv("ZP_SMOKE_ABS_TOL", "1e-4")
    assert run(tmp_path, diff) == 0
    assert run(tmp_path, diff, "--abs-tol", "0") == 1  # the flag wins over the environment
    monkeypatch.setenv("ZP_SMOKE_ABS_TOL", "not-a-number")
    assert run(tmp_path, diff) == 2


@pytest.mark.parametrize("new", [float("nan"), float("inf"), None])
def test_metric_becoming_non_finite_or_null_fails(new):
    diff = smoke_diff(cartpole__regularised__reward_final_mean={"old": -133.0, "new": new})
    assert set(failures(diff)) == {(CARTPOLE, "regularised.reward_final_mean")}


def test_nan_as_dvc_writes_it_fails(tmp_path):
    text = json.dumps(smoke_diff()).replace('"capture_rate_final": {"old": 1.0, "new": 1.0, "diff": 0.0}',
                                            '"capture_rate_final": {"old": 1.0, "new": NaN, "diff": NaN}')
    assert "NaN" in text
    assert run(tmp_path, None, text=text) == 1


def test_added_and_removed_metrics_fail():
    diff = smoke_diff(robot__new_metric=entry(None, 3.0), cartpole__regularised__max_rank=entry(29, None))
    got = failures(diff)
    assert set(got) == {(ROBOT, "new_metric"), (CARTPOLE, "regularised.max_rank")}
    assert "added" in got[(ROBOT, "new_metric")] and "removed" in got[(CARTPOLE, "regularised.max_rank")]
    # a whole metrics file gone: every one of its metrics is reported removed
    gone = {CARTPOLE: smoke_diff()[CARTPOLE], ROBOT: {k: entry(e["old"], None) for k, e in smoke_diff()[ROBOT].items()}}
    assert {k for p, k in failures(gone) if p == ROBOT} == set(smoke_diff()[ROBOT])


def test_non_numeric_metric_changes_fail_and_ints_compare_exactly():
    diff = smoke_diff(robot__kind=entry("mujoco", "mujoco-3"), robot__seeds_improved=entry(2, 1),
                      robot__ok=entry(True, False))
    assert set(failures(diff)) == {(ROBOT, "kind"), (ROBOT, "seeds_improved"), (ROBOT, "ok")}
    assert failures(smoke_diff(robot__kind=entry("mujoco", "mujoco"))) == {}


def test_ignore_patterns(tmp_path, monkeypatch):
    moved = smoke_diff(robot__reward_final_mean=entry(-157.8, -150.0))
    assert run(tmp_path, moved, "--ignore", "*reward_final_mean", "--ignore", "*wall_time*") == 0
    monkeypatch.setenv("ZP_SMOKE_IGNORE", f"{ROBOT}:reward_final_mean,*wall_time*")
    assert run(tmp_path, moved) == 0
    monkeypatch.setenv("ZP_SMOKE_IGNORE", "")  # nothing ignored: the timing now fails too
    assert run(tmp_path, smoke_diff()) == 1


def test_empty_or_malformed_diff(tmp_path):
    assert run(tmp_path, {}) == 1  # no metrics at all is not a pass
    assert run(tmp_path, None, text="") == 1
    assert run(tmp_path, None, text="{not json") == 2
    assert run(tmp_path, {CARTPOLE: {"x": 1.0}}) == 2


def test_lists_dvc_skips_are_compared_from_the_files(tmp_path):
    """`dvc metrics diff` ignores lists such as generalisation_per_run; the file comparison does not."""
    base, new = tmp_path / "base", tmp_path / "new"
    base.mkdir(), new.mkdir()
    metrics = {"regularised": {"generalisation_successes": 12, "generalisation_per_run": [6, 6]},
               "train_wall_time_s": {"reg": 1.0}}
    (base / "cartpole.json").write_text(json.dumps(metrics))
    metrics["regularised"]["generalisation_per_run"] = [5, 7]
    metrics["train_wall_time_s"]["reg"] = 2.0
    (new / "cartpole.json").write_text(json.dumps(metrics))
    dvc_json = {CARTPOLE: {"regularised.generalisation_successes": entry(12, 12),
                           "train_wall_time_s.reg": entry(1.0, 2.0)}}
    assert run(tmp_path, dvc_json) == 0
    assert run(tmp_path, dvc_json, "--baseline-dir", str(base), "--new-dir", str(new)) == 1
    merged = verdict.merge(dvc_json, verdict.file_diff(base, new))
    assert set(failures(merged)) == {(CARTPOLE, "regularised.generalisation_per_run.0"),
                                     (CARTPOLE, "regularised.generalisation_per_run.1")}


def test_committed_smoke_baseline_is_finite_and_judges_itself_clean():
    smoke = ROOT / "reports" / "smoke"
    assert (smoke / "params.yaml").is_file(), "no committed smoke baseline: run `make smoke`"
    files = sorted((smoke / "metrics").glob("*.json"))
    assert [f.name for f in files] == ["analysis.json", "cartpole.json", "gym.json", "model_references.json",
                                       "models.json", "references.json", "robot.json"]
    for f in files:
        for key, value in verdict.flatten(json.loads(f.read_text())).items():
            assert isinstance(value, (int, float)) and math.isfinite(value), (f.name, key, value)
    same = verdict.file_diff(smoke / "metrics", smoke / "metrics")
    assert failures(same) == {}
