"""conftest.run_in_process answers as a real process does: the tests that use it (one-line errors, refusals, small
runs and sweeps) would pass or fail alike with conftest.run_python."""

from __future__ import annotations

import fcntl
import json
import os

import pytest
from conftest import ROOT, SMOKE, run_in_process, run_python

CASES = [
    pytest.param(["-m", "pipeline.stages.train", "learner.alpha=abc"], id="config-error"),
    pytest.param(["-m", "pipeline.stages.demonstrate", "exp=inverted_pendulum", "inverted_pendulum.demo.kind=mpc"],
                 id="configured-key"),
    pytest.param(["-m", "pipeline.tools.compose", "cartpole.nope=1"], id="compose"),
    pytest.param(["-m", "pipeline.tools.play", "policy=no/such.json"], id="play"),
    pytest.param(["-m", "pipeline.stages.train", *SMOKE, "resume=true"], id="refusal"),
    pytest.param(["-c", "raise RuntimeError('boom')"], id="uncaught"),
]


@pytest.mark.slow
@pytest.mark.parametrize("args", CASES)
def test_the_same_status_stdout_and_stderr_as_a_process(args, tmp_path):
    here, there = (run([*args, *(["hydra.run.dir=" + str(tmp_path / name)] if "stages" in args[1] else [])])
                   for name, run in (("here", run_in_process), ("there", run_python)))
    assert here.returncode == there.returncode != 0, (here.stderr, there.stderr)
    if args[0] == "-c":  # a traceback: the same last line (the frames of the runner differ)
        assert here.stderr.splitlines()[-1] == there.stderr.splitlines()[-1] == "RuntimeError: boom"
    else:
        assert here.stderr.replace("here", "there") == there.stderr
    assert here.stdout.replace("here", "there") == there.stdout


@pytest.mark.slow
def test_a_small_run_writes_the_same_bytes_as_a_process(tmp_path):
    for name, run in (("here", run_in_process), ("there", run_python)):
        res = run(["-m", "pipeline.stages.demonstrate", "exp=cartpole", f"out_dir={tmp_path / name}",
                   f"hydra.run.dir={tmp_path / (name + '-run')}"])
        assert res.returncode == 0, res.stderr
    for file in ("demo.npz", "demo.json"):
        assert (tmp_path / "here" / file).read_bytes() == (tmp_path / "there" / file).read_bytes(), file
    assert json.loads((tmp_path / "here" / "demo.json").read_text())["steps"] > 0


@pytest.mark.slow
def test_a_sweep_writes_the_same_bytes_as_a_process_and_its_claim_ends_with_the_call(tmp_path):
    args = ["-m", "pipeline.stages.train", "-m", "seed=0,1", *SMOKE, "cartpole.learners.reg.updates=1"]
    for name, run in (("here", run_in_process), ("there", run_python)):
        res = run([*args, f"hydra.sweep.dir={tmp_path / name}"])
        assert res.returncode == 0, res.stderr[-3000:]
    for job in ("0", "1"):
        for file in ("history.npz", "summary.json"):
            assert (tmp_path / "here" / job / file).read_bytes() == (tmp_path / "there" / job / file).read_bytes()
    # the sweep directory's claim (a lock held until the process ends) is free again, as after the process
    fd = os.open(tmp_path / "here" / ".claim", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # BlockingIOError while a claim is held
    finally:
        os.close(fd)


def test_the_caller_state_is_restored(tmp_path, monkeypatch):
    import os
    import sys

    monkeypatch.setenv("HYDRA_FULL_ERROR", "1")
    before = (os.getcwd(), sys.argv[:], dict(os.environ))
    res = run_in_process(["-c", "import os, sys; os.environ['ZP_X'] = '1'; os.chdir('/'); sys.exit(3)"],
                         extra_env={"ZP_Y": "2"})
    assert res.returncode == 3
    assert (os.getcwd(), sys.argv[:], dict(os.environ)) == before
    seen = run_in_process(["-c", "import os; print(os.environ.get('HYDRA_FULL_ERROR'), os.environ['ZP_Y'], "
                                 "os.getcwd())"], extra_env={"ZP_Y": "2"})
    assert seen.stdout.split() == ["None", "2", str(ROOT)]
    with pytest.raises(AssertionError, match="would not find the pipeline package"):
        run_in_process(["-c", "pass"], cwd=tmp_path)
