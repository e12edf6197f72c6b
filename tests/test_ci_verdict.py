"""The CI verdict's blind spots: tiny metrics under a relative tolerance, and the smoke run's params.

Item 8 of issue 10. ``ci/verdict.py`` judged every number with ``abs 1e-9 + rel 1e-9``, so a metric
far below 1e-9 could change by orders of magnitude and pass; now the tolerance is relative only
(1e-7 of the larger magnitude, above the measured BLAS noise; see the module docstring). And
``ci/smoke.py check`` printed a params diff but never failed on one. No pipeline runs here:
``check`` is driven with a fake smoke run (``smoke_run`` and ``dvc`` replaced), so only the
comparison and its wiring are under test.
"""

import contextlib
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import ROOT


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


verdict = _load("ci_verdict", ROOT / "ci" / "verdict.py")
sys.path.insert(0, str(ROOT / "ci"))  # ci/smoke.py imports ci/verdict.py and ci/smoke_copy.py by their names
smoke = _load("ci_smoke", ROOT / "ci" / "smoke.py")
import smoke_copy  # noqa: E402  (ci/smoke_copy.py, the module ci/smoke.py imports)

ROBOT = "reports/metrics/robot.json"


def status(old, new, **kw):
    return verdict.judge(old, new, **kw)[0]


# ------------------------------------------------------------------------------ tolerance of numbers


def test_tiny_metric_that_moved_fails():
    """robot mean_lam (committed smoke value) becoming 5e-10: hidden by the old absolute floor of 1e-9."""
    old = 8.535225633513716e-37
    assert status(old, 5e-10) == verdict.FAIL
    diff = {ROBOT: {"mean_lam": {"old": old, "new": 5e-10, "diff": 5e-10 - old}}}
    rows = verdict.verdict(diff)
    assert [(r[1], r[4]) for r in rows] == [("mean_lam", verdict.FAIL)]


@pytest.mark.parametrize("size", [8.5e-37, 1e-12, 2.1e-5, 0.0073, 1.0, 136.0, -186.5])
def test_tolerance_is_relative_to_the_size_of_the_metric(size):
    """The same relative move gives the same verdict at every size: 1e-8 passes, 1e-6 fails.

    1e-8 is above the largest relative move another BLAS kernel caused (4.4e-9), 1e-6 ten times
    the tolerance.
    """
    assert status(size, size * (1 + 1e-8)) == verdict.OK
    assert status(size, size * (1 - 1e-8)) == verdict.OK
    assert status(size, size * (1 + 1e-6)) == verdict.FAIL
    assert status(size, size * (1 - 1e-6)) == verdict.FAIL


# Committed smoke values and a rerun with OPENBLAS_CORETYPE=Haswell: the largest relative moves measured.
SENSITIVITY_NORM = (0.007347061590443071, 0.007347061622834582)      # sensitivity.unreg_final.norm.max
SENSITIVITY_RELATIVE = (2.0892687611168182e-05, 2.089268770285399e-05)  # sensitivity.unreg_final.relative.max
MEAN_LAM = (8.535225633513716e-37, 8.53522563351376e-37)              # robot mean_lam


@pytest.mark.parametrize("old, new", [SENSITIVITY_NORM, SENSITIVITY_RELATIVE, MEAN_LAM])
def test_measured_blas_noise_passes(old, new):
    assert status(old, new) == verdict.OK


@pytest.mark.parametrize("old, new", [SENSITIVITY_NORM, SENSITIVITY_RELATIVE])
def test_rel_1e9_would_fail_on_blas_noise(old, new):
    """Why the tolerance is not 1e-9: these moved by 4.4e-9 relative. The old abs 1e-9 + rel 1e-9
    passed them only through the absolute floor that also hid real changes of tiny metrics."""
    assert status(old, new, rel_tol=1e-9) == verdict.FAIL
    assert status(old, new, abs_tol=1e-9, rel_tol=1e-9) == verdict.OK


def test_counts_compare_exactly():
    """Integers are counts: no tolerance, even where 1e-7 relative would exceed one."""
    assert status(10**8, 10**8 + 1) == verdict.FAIL
    assert status(29, 29) == verdict.OK


@pytest.mark.parametrize("new", [1e-30, -1e-300, 5e-324])
def test_exact_zero_changes_only_to_zero(new):
    """0 vs 1e-30 is a change (e.g. the unregularised learner's lam, 0 by construction, becoming nonzero)."""
    assert status(0.0, new) == verdict.FAIL
    assert status(new, 0.0) == verdict.FAIL


def test_zero_stays_zero():
    assert status(0.0, 0.0) == verdict.OK
    assert status(0.0, -0.0) == verdict.OK  # the same number
    assert status(0, 0.0) == verdict.OK


def test_explicit_absolute_tolerance_still_widens():
    """``--abs-tol`` / ZP_SMOKE_ABS_TOL are still there for a deliberate looser run (default 0)."""
    assert verdict.ABS_TOL == 0.0
    assert status(8.5e-37, 5e-10, abs_tol=1e-9) == verdict.OK
    assert status(8.5e-37, 5e-10, abs_tol=1e-10) == verdict.FAIL


# ------------------------------------------------------------------------------ params of the smoke run

BASE = {"seed": 0, "workers": 2, "profile": "smoke",
        "cartpole": {"policy": {"degrees": [10, 10], "sigma": 2.0},
                     "learners": {"reg": {"alpha": 0.01, "updates": 3}}}}


def changed(**edits):
    """A deep copy of BASE with dotted keys set (value ``...`` removes the key)."""
    out = json.loads(json.dumps(BASE))
    for dotted, value in edits.items():
        *parents, leaf = dotted.split("__")
        node = out
        for p in parents:
            node = node[int(p)] if isinstance(node, list) else node[p]
        if value is ...:
            del node[leaf]
        elif isinstance(node, list):
            node[int(leaf)] = value
        else:
            node[leaf] = value
    return out


def test_identical_params_have_no_changes():
    assert verdict.params_changes(BASE, json.loads(json.dumps(BASE))) == []


def test_changed_added_removed_and_list_params_are_listed():
    new = changed(cartpole__learners__reg__alpha=0.02, cartpole__policy__degrees__1=8, workers=...,
                  cartpole__learners__reg__ridge=1e-6)
    assert verdict.params_changes(BASE, new) == [
        ("cartpole.learners.reg.alpha", 0.01, 0.02),
        ("cartpole.learners.reg.ridge", verdict.ABSENT, 1e-6),
        ("cartpole.policy.degrees.1", 10, 8),
        ("workers", 2, verdict.ABSENT),
    ]


def test_null_is_a_value_not_an_absent_key():
    base = dict(BASE, variant=None)
    assert verdict.params_changes(base, BASE) == [("variant", None, verdict.ABSENT)]
    assert verdict.params_changes(base, dict(BASE, variant="reg")) == [("variant", None, "reg")]


def test_a_type_change_is_a_params_change():
    """``updates: 3`` -> ``updates: 3.0`` is equal in Python but another config (the schema types it)."""
    assert verdict.params_changes(BASE, changed(cartpole__learners__reg__updates=3.0)) == [
        ("cartpole.learners.reg.updates", 3, 3.0)]
    assert verdict.params_changes(BASE, changed(seed=False)) == [("seed", 0, False)]


def test_params_verdict_names_the_keys_and_make_smoke():
    text = verdict.render_params([("cartpole.learners.reg.alpha", 0.01, 0.02), ("workers", 2, verdict.ABSENT),
                                  ("variant", None, "reg")])
    assert "FAIL" in text and "make smoke" in text and "same commit" in text
    assert "| cartpole.learners.reg.alpha | 0.01 | 0.02 |" in text
    assert "| workers | 2 | (absent) |" in text and "| variant | null | 'reg' |" in text
    assert "pass" in verdict.render_params([])


# ------------------------------------------------------------------------------ ci/smoke.py check, wired


@pytest.fixture
def fake_smoke(tmp_path, monkeypatch):
    """``check`` over a fake smoke run whose metrics equal the baseline; returns a function that runs it
    with given committed and composed params.yaml texts and returns (exit status, smoke.md)."""
    def run(committed: dict | None, composed: dict):
        repo = tmp_path / "repo"
        (repo / "reports" / "smoke" / "metrics").mkdir(parents=True)
        (repo / "reports" / "metrics").mkdir(parents=True)
        metrics = {"reward_final_mean": -157.8, "mean_lam": 8.5e-37}
        for d in ("reports/smoke/metrics", "reports/metrics"):
            (repo / d / "robot.json").write_text(json.dumps(metrics))
        if committed is not None:
            (repo / "reports" / "smoke" / "params.yaml").write_text(yaml.safe_dump(committed))
        (repo / "params.yaml").write_text(yaml.safe_dump(composed))
        log = tmp_path / "repro.log"
        log.write_text("")
        all_json = json.dumps({ROBOT: {k: {"old": v, "new": v, "diff": 0} for k, v in metrics.items()}})

        @contextlib.contextmanager
        def smoke_run(keep):
            yield repo, [], 1.0, log

        def dvc(_repo, *args):  # what DVC prints when nothing moved
            return {("metrics", "diff", "--all", "--json"): all_json}.get(args, "{}" if "--json" in args else "")

        monkeypatch.setattr(smoke, "smoke_run", smoke_run)
        monkeypatch.setattr(smoke, "dvc", dvc)
        monkeypatch.setattr(smoke, "reproducibility", lambda *a: [])
        monkeypatch.setattr(smoke, "snapshot", lambda *a: {})
        out = tmp_path / "out"
        code = smoke.check(out, keep=False)
        return code, (out / "smoke.md").read_text()
    return run


def test_smoke_check_passes_when_params_and_metrics_match(fake_smoke, capsys):
    code, md = fake_smoke(BASE, BASE)
    assert code == 0, md
    assert "Params verdict: pass" in md


def test_smoke_check_fails_on_a_params_change_alone(fake_smoke, capsys):
    """Metrics unchanged, one param changed and reports/smoke/params.yaml not updated: CI fails."""
    code, md = fake_smoke(BASE, changed(cartpole__learners__reg__alpha=0.02))
    assert code == 1
    assert "Params verdict: FAIL" in md and "cartpole.learners.reg.alpha" in md and "make smoke" in md
    assert "cartpole.learners.reg.alpha" in capsys.readouterr().err


def test_smoke_check_fails_without_a_committed_params_baseline(fake_smoke, capsys):
    code, md = fake_smoke(None, BASE)
    assert code == 1
    assert "make smoke" in md


# ------------------------------------------------------------------------------ the committed smoke run's bytes


def _fake_run(root: Path, files: dict) -> Path:
    for rel, text in {"dvc.lock": "schema", **files}.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    return root


def test_the_manifest_holds_what_the_run_wrote_but_no_lock_and_no_clip(tmp_path):
    """Files the copy's commit holds unchanged (the baseline, the studies' summaries) are not the run's."""
    repo = _fake_run(tmp_path, {"reports/smoke/metrics/robot.json": "{}", "reports/studies/a.md": "a",
                                "reports/REPORT.md": "full", "reports/metrics/robot.json": "{}"})
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    subprocess.run(["git", "add", "-A"], cwd=repo, check=True)
    _fake_run(repo, {"data/cartpole/demo.json": "{}", "reports/figures/fig3.png": "png",
                     "reports/media/cartpole.gif": "gif", "reports/REPORT.md": "smoke", "dvc.lock": "new"})
    # the metrics: the run's, also when equal to the baseline that prepare() committed in their place
    assert sorted(smoke.manifest(repo)) == ["data/cartpole/demo.json", "reports/REPORT.md",
                                            "reports/figures/fig3.png", "reports/metrics/robot.json"]


def test_an_output_that_moved_or_is_new_or_missing_is_named(tmp_path):
    """The check compares every output's sha256 with the committed smoke run's, and names what differs."""
    committed = _fake_run(tmp_path / "a", {"data/x.json": "1", "data/y.json": "2", "reports/z.md": "3"})
    smoke.write_manifest(committed, committed / smoke.MANIFEST)
    assert smoke.manifest_problems(committed) == []
    run = _fake_run(tmp_path / "b", {"data/x.json": "1", "data/y.json": "changed", "reports/new.md": "4"})
    (run / smoke.MANIFEST).parent.mkdir(parents=True)
    (run / smoke.MANIFEST).write_text((committed / smoke.MANIFEST).read_text())
    problems = smoke.manifest_problems(run)
    assert len(problems) == 3, problems
    assert problems[0].startswith("data/y.json differs from the committed smoke run (reports/smoke/outputs.json)")
    assert "reports/new.md" in problems[1] and "new: not in the committed run" in problems[1]
    assert "reports/z.md" in problems[2] and "not written by this run" in problems[2]
    assert all("make smoke" in p for p in problems)


def test_without_a_committed_manifest_the_check_fails(tmp_path):
    assert smoke.manifest_problems(_fake_run(tmp_path, {"data/x.json": "1"})) == [
        "no committed reports/smoke/outputs.json: run `make smoke` and commit reports/smoke/"]


def test_check_takes_the_tests_kept_run_and_falls_back_to_its_own(tmp_path, monkeypatch, capsys):
    """``check --run DIR`` diffs the tests' smoke copy (kept by keep_run) without running the pipeline; a
    missing DIR runs it, with a note."""
    seen = []

    @contextlib.contextmanager
    def own_run(keep):
        seen.append("own")
        yield tmp_path / "own", [], 1.0, tmp_path / "own.log"

    source = _fake_run(tmp_path / "src", {"data/x.json": "1"})
    smoke_copy.keep_run(source, tmp_path / "kept" / "smoke-run", 12.34)
    assert json.loads((tmp_path / "kept" / "smoke-run.json").read_text()) == {"seconds": 12.3}

    def fake_check_body(repo):
        seen.append(repo.name)
        raise RuntimeError("stop here")  # check() reports a RuntimeError as a failed smoke run

    monkeypatch.setattr(smoke, "smoke_run", own_run)
    monkeypatch.setattr(smoke, "dvc", lambda repo, *a: fake_check_body(repo))
    assert smoke.check(tmp_path / "out1", keep=False, run_dir=tmp_path / "kept" / "smoke-run") == 1
    assert seen == ["smoke-run"] and not (tmp_path / "kept" / "smoke-run").exists()  # used, then removed
    seen.clear()
    assert smoke.check(tmp_path / "out2", keep=False, run_dir=tmp_path / "missing") == 1
    assert seen == ["own", "own"]
