"""Faults end as recorded outcomes or clear errors: divergence, corrupt inputs, claimed directories,
resumed sweeps, and no orphaned process (issue 10, items 1-5)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import pipeline.core.io as pio
from pipeline.core.io import CorruptFileError, Folder, npz_bytes
from conftest import PY, ROOT, SMOKE, command_env, run_in_process, run_python


# the full key (the learner. shorthand's default learner would cost one more composition of conf/ per run)
UPDATES = "cartpole.learners.reg.updates"


def run(args, timeout=300, **kw) -> subprocess.CompletedProcess:
    return run_python(args, timeout=timeout, **kw)


def run_here(args, **kw) -> subprocess.CompletedProcess:
    """:func:`run` in this process (conftest.run_in_process): refusals and small runs need no process."""
    return run_in_process(args, **kw)


def error_lines(res) -> list:
    return [line for line in res.stderr.splitlines() if line.startswith("error:")]


def pids_with_parent(ppid: int) -> list:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == ppid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_for(predicate, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


# ------------------------------------------------------------------------------ 1. divergence is a result


@pytest.mark.slow
def test_a_diverging_run_is_recorded_and_the_other_runs_go_on(tmp_path):
    """Robot, fixed step of 100, guard off: one run's policy blows up in every trial (this used to end the
    stage with 'dlogpi contains NaN or inf' and no result for any run)."""
    out = tmp_path / "run"
    diverging = ["-m", "pipeline.stages.train", "exp=robot", *SMOKE, *(f"robot.learners.enac.{kv}" for kv in (
        "step_rule=fixed", "step_size=fixed", "guard=off", "learning_rate=100", "updates=4"))]
    res = run_here([*diverging, f"hydra.run.dir={out}"])
    assert res.returncode == 0, res.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    with np.load(out / "history.npz") as h:
        method, excluded, radius, ev = h["method"], h["excluded"], h["spectral_radius"], h["eval_reward"]
    assert summary["skipped_updates"] == int(np.isin(method, ["diverged", "overflow"]).sum()) > 0
    assert summary["excluded_trials"] == int(excluded.sum()) > 0
    assert summary["runs_unstable_at_end"] >= 1 and summary["final_spectral_radius_max"] > 1
    assert "update(s) skipped" in res.stdout + res.stderr
    ok = ~np.isin(method, ["diverged", "overflow"]).any(axis=1)
    assert ok.any(), "every run diverged: the test no longer shows that the other runs go on"
    assert ev.shape[1] == 5 and np.all(np.isfinite(radius)) and np.all(np.isfinite(ev))
    # the run that stayed finite went on exactly as it does alone: the diverging run did not touch it
    alone = tmp_path / "alone"
    res = run_here([*diverging, "train.runs=1", f"hydra.run.dir={alone}"])
    assert res.returncode == 0, res.stderr[-3000:]
    assert ok.tolist() == [True, False], "seed 0 no longer the finite one: pick the seeds anew"
    with np.load(out / "history.npz") as both, np.load(alone / "history.npz") as one:
        for name in ("theta", "eval_reward", "trial_reward", "method", "spectral_radius"):
            np.testing.assert_array_equal(both[name][:1], one[name], err_msg=name)


# ---------------------------------------------------------------------------------- 2. corrupt inputs


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A fake repository root with a dvc.lock naming the producers of data/cartpole files."""
    lock = {"schema": "2.0", "stages": {
        "imitate@cartpole": {"cmd": "x", "outs": [{"path": "data/cartpole/initial.json"}]},
        "demonstrate@cartpole": {"cmd": "x", "outs": [{"path": "data/cartpole/demo.npz"}]},
        "train@cartpole-reg": {"cmd": "x", "outs": [{"path": "data/cartpole/train/reg"}]},
    }}
    import yaml

    (tmp_path / "dvc.lock").write_text(yaml.safe_dump(lock))
    (tmp_path / "data/cartpole/train/reg").mkdir(parents=True)
    monkeypatch.setattr(pio, "ROOT", tmp_path)
    return tmp_path


def _history_arrays(**change) -> dict:
    from zpolicy.learn import History

    S, U, d = 2, 3, 5
    h = {n: np.zeros((S, U + 1, d)) if n == "theta" else np.zeros((S,), int) if n == "seed_index"
         else np.zeros((S, U + 1)) if n in ("trial_reward", "eval_reward", "trial_failures", "eval_failed",
                                             "diverged", "spectral_radius", "trial_steps", "eval_steps")
         else np.full((S, U), "listing") if n == "method" else np.zeros((S, U))
         for n in History.__dataclass_fields__}
    h.update(change)
    return h


@pytest.mark.parametrize("content, says", [
    (b'{"theta": [1.0, 2', "is not valid JSON"),                 # truncated
    (b'\xff\xfe{"theta"', "is not UTF-8 text"),                  # garbled bytes
    (b'{"degrees": [10, 10]}', "has no field 'theta'"),          # a field missing
    (b'{"theta": [1, null], "degrees": [10], "policies": [], "imitated_return": -1}', "'theta' is not a list of"),
    (b'[1, 2]', "not an object"),
])
def test_a_corrupt_json_input_names_the_file_the_fault_and_the_target(repo, content, says):
    path = repo / "data/cartpole/initial.json"
    path.write_bytes(content)
    with pytest.raises(CorruptFileError) as err:
        Folder(repo / "data/cartpole").json("initial.json")
    text = str(err.value)
    assert str(path) in text and says in text and "`dvc repro imitate@cartpole` regenerates it" in text


def test_a_corrupt_npz_input_names_the_file_and_the_target(repo):
    good = npz_bytes({"e": np.arange(4000.0), "u_parts": np.zeros(3), "u": np.zeros(3), "alive": np.ones(3, bool)})
    demo = repo / "data/cartpole/demo.npz"
    cases = {
        "truncated": good[: len(good) // 2],  # BadZipFile
        "garbled deflate stream": _garble_member(good, "e.npy"),  # zlib error inside one entry
    }
    for what, data in cases.items():
        demo.write_bytes(data)
        with pytest.raises(CorruptFileError, match=r"is not a readable \.npz file") as err:
            Folder(repo / "data/cartpole").npz("demo.npz")
        assert str(demo) in str(err.value) and "`dvc repro demonstrate@cartpole`" in str(err.value), what
    demo.write_bytes(npz_bytes({"e": np.zeros(3)}))
    with pytest.raises(CorruptFileError, match="has no array 'u_parts'"):
        Folder(repo / "data/cartpole").npz("demo.npz")


def _garble_member(data: bytes, member: str) -> bytes:
    """The zip with the compressed bytes of ``member`` overwritten in its middle."""
    import io

    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        info = zf.getinfo(member)
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    mid = start + info.compress_size // 2
    out = bytearray(data)
    out[mid : mid + 16] = b"\x00\xff" * 8
    return bytes(out)


def test_a_history_is_checked_field_by_field(repo):
    folder = Folder(repo / "data/cartpole")
    path = repo / "data/cartpole/train/reg/history.npz"
    path.write_bytes(npz_bytes(_history_arrays()))
    folder.npz("train/reg/history.npz")  # a well-formed history reads
    bad = _history_arrays()
    del bad["lam"]
    path.write_bytes(npz_bytes(bad))
    with pytest.raises(CorruptFileError, match=r"is not a learning history .*lam.*`dvc repro train@cartpole-reg`"):
        folder.npz("train/reg/history.npz")
    path.write_bytes(npz_bytes(_history_arrays(eval_reward=np.full((2, 4), np.nan))))
    with pytest.raises(CorruptFileError, match="field 'eval_reward' holds NaN or inf"):
        folder.npz("train/reg/history.npz")


def test_a_file_outside_the_pipeline_gets_a_generic_hint(tmp_path):
    (tmp_path / "initial.json").write_text("{")
    with pytest.raises(CorruptFileError, match="rerun the stage that wrote it"):
        Folder(tmp_path).json("initial.json")


def test_a_non_finite_metric_is_an_error_when_written_and_when_read(tmp_path):
    out = Folder(tmp_path, declared=["metrics/cartpole.json"])
    with pytest.raises(ValueError, match=r"cartpole\.reg\.reward_final_mean.*not finite"):
        out.write_metrics("cartpole", {"reg": {"reward_final_mean": math.nan, "runs": 2}})
    assert not (tmp_path / "metrics/cartpole.json").exists()
    (tmp_path / "metrics").mkdir(exist_ok=True)
    (tmp_path / "metrics/robot.json").write_text('{"robot": {"a": 1, "b": [1, null]}}')
    with pytest.raises(CorruptFileError, match=r"non-finite metric\(s\) robot\.b\.1"):
        Folder(tmp_path).metrics("robot")


def test_metrics_are_namespaced_by_file_name_when_written_and_when_read(tmp_path):
    """dvc metrics show / exp show name a column by its key path: robot.json's keys start with robot."""
    out = Folder(tmp_path, declared=["metrics/robot.json", "metrics/cartpole.json"])
    with pytest.raises(ValueError, match=r"one object under the key 'cartpole'"):
        out.write_json("metrics/cartpole.json", {"reward_final_mean": -50.0})
    out.write_metrics("robot", {"reward_final_mean": -112.0, "statistics": {"n": 3}})
    assert json.loads((tmp_path / "metrics/robot.json").read_text()) == {
        "robot": {"reward_final_mean": -112.0, "statistics": {"n": 3}}}
    assert Folder(tmp_path).metrics("robot") == {"reward_final_mean": -112.0, "statistics": {"n": 3}}
    (tmp_path / "metrics/cartpole.json").write_text('{"reward_final_mean": -50.0}')  # written before namespacing
    with pytest.raises(CorruptFileError, match=r"cartpole\.json is not one object under the key 'cartpole'"):
        Folder(tmp_path).metrics("cartpole")


@pytest.mark.slow
def test_a_stage_given_a_corrupt_input_fails_in_one_line_naming_it(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    (data / "initial.json").write_text('{"theta": [1.0, 2')
    res = run_here(["-m", "pipeline.stages.train", *SMOKE, f"in_dir={data}", f"out_dir={tmp_path / 'out'}"])
    assert res.returncode == 1
    lines = error_lines(res)
    assert len(lines) == 1 and str(data / "initial.json") in lines[0] and "not valid JSON" in lines[0], res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


# --------------------------------------------------------------------------- 3. claimed directories


def _start(args) -> subprocess.Popen:
    env = command_env()
    return subprocess.Popen([PY, *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)


@pytest.mark.slow
def test_two_hand_runs_into_one_directory_cannot_both_run(tmp_path):
    out = tmp_path / "run"
    first = _start(["-m", "pipeline.stages.train", *SMOKE, f"{UPDATES}=40", "seed=0", f"hydra.run.dir={out}"])
    try:
        wait_for(lambda: (out / ".hydra").exists(), 60, "the first run to start")
        second = run_here(["-m", "pipeline.stages.train", *SMOKE, f"{UPDATES}=1", "seed=1", f"hydra.run.dir={out}"])
        assert second.returncode != 0
        assert "in use by pid" in second.stderr or "already holds a run" in second.stderr, second.stderr
    finally:
        first.wait(timeout=300)
    assert first.returncode == 0, first.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    overrides = (out / ".hydra/overrides.yaml").read_text()
    assert summary["seed"] == 0 and "seed=0" in overrides and "seed=1" not in overrides


@pytest.mark.slow
def test_two_sweeps_started_together_cannot_share_a_directory(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "pipeline.stages.train", "-m", "seed=0,1", *SMOKE, f"{UPDATES}=1", f"hydra.sweep.dir={sweep}"]
    procs = [_start(args) for _ in range(2)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes[0] == 0 and codes[1] != 0, results
    refused = next(err for code, err in results if code != 0)
    assert "in use by pid" in refused or "already holds a sweep" in refused, refused
    records = [json.loads((sweep / str(n) / "job.json").read_text()) for n in (0, 1)]
    assert [r["complete"] for r in records] == [True, True]
    assert [json.loads((sweep / str(n) / "summary.json").read_text())["seed"] for n in (0, 1)] == [0, 1]


# ----------------------------------------------------------------------------------- 4. resuming sweeps


@pytest.mark.slow
def test_a_killed_sweep_resumes_rerunning_exactly_the_unfinished_jobs(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "pipeline.stages.train", "-m", "seed=0,1,2", *SMOKE, f"{UPDATES}=3", f"hydra.sweep.dir={sweep}"]
    proc = _start(args)

    def first_job_done():
        record = sweep / "0/job.json"
        return record.exists() and json.loads(record.read_text())["complete"]

    try:
        wait_for(first_job_done, 120, "job 0 to finish")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    kept = (sweep / "0/history.npz").read_bytes()
    again = run_here(args)
    assert again.returncode != 0 and "resume=true" in again.stderr
    changed = run_here(["-m", "pipeline.stages.train", "-m", "seed=0,1,3", *SMOKE, f"{UPDATES}=3",
                        f"hydra.sweep.dir={sweep}", "resume=true"])
    assert changed.returncode != 0 and "was started with the overrides" in changed.stderr, changed.stderr
    resumed = run_here([*args, "resume=true"])
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "job 0 (" in resumed.stdout and "complete, kept" in resumed.stdout
    assert (sweep / "0/history.npz").read_bytes() == kept
    for n in range(3):
        assert json.loads((sweep / str(n) / "job.json").read_text())["complete"]
        assert json.loads((sweep / str(n) / "summary.json").read_text())["seed"] == n
    # resuming a complete sweep runs nothing
    before = {p: p.read_bytes() for p in sweep.glob("*/*.npz")}
    assert run_here([*args, "resume=true"]).returncode == 0
    assert {p: p.read_bytes() for p in sweep.glob("*/*.npz")} == before


@pytest.mark.slow
def test_resume_refuses_a_job_directory_it_did_not_write(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "pipeline.stages.train", "-m", "seed=0,1", *SMOKE, f"{UPDATES}=1", f"hydra.sweep.dir={sweep}"]
    assert run_here(args).returncode == 0
    (sweep / "1/job.json").unlink()  # job 1's outputs now have no record of who wrote them
    (sweep / "1/summary.json").unlink()
    res = run_here([*args, "resume=true"])
    assert res.returncode != 0 and "not written by this sweep's job" in res.stderr, res.stderr
    assert (sweep / "1/history.npz").exists()


@pytest.mark.slow
def test_resume_is_for_sweeps_only(tmp_path):
    res = run_here(["-m", "pipeline.stages.train", *SMOKE, "resume=true", f"hydra.run.dir={tmp_path / 'r'}"])
    assert res.returncode != 0 and "resume=true resumes a sweep" in res.stderr


# ------------------------------------------------------------------------------------------ 5. orphans


PARENT = """
import subprocess, sys, time
child = subprocess.Popen(sys.argv[1:], cwd={root!r})
print(child.pid, flush=True)
time.sleep(600)
"""


@pytest.mark.slow
@pytest.mark.parametrize("via_shell", [False, True], ids=["direct", "bash -c, as dvc runs it"])
def test_a_stage_and_its_training_workers_end_when_their_parent_is_killed(tmp_path, via_shell):
    out = tmp_path / "run"
    cmd = [PY, "-m", "pipeline.stages.train", "profile=smoke", "progress=false", "workers=2", "train.runs=4",
           f"{UPDATES}=300", f"hydra.run.dir={out}"]
    if via_shell:
        cmd = ["bash", "--noprofile", "--norc", "-c", " ".join(cmd)]
    parent = subprocess.Popen([PY, "-c", PARENT.format(root=str(ROOT)), *cmd], stdout=subprocess.PIPE, text=True)
    stage = int(parent.stdout.readline())
    try:
        wait_for(lambda: len([p for p in pids_with_parent(stage) if "spawn_main" in _cmdline(p)]) == 2, 60,
                 "two training workers")
        workers = [p for p in pids_with_parent(stage) if "spawn_main" in _cmdline(p)]
        parent.kill()
        parent.wait()
        wait_for(lambda: not alive(stage), 10, f"the stage process {stage} to end")
        wait_for(lambda: not any(alive(w) for w in workers), 10, f"the workers {workers} to end")
    finally:
        for pid in [stage, *pids_with_parent(stage)]:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    assert not (out / "summary.json").exists()


def _default_sigint() -> None:
    """SIGINT at its default in a child, as a terminal starts it (a caller that ignores it, as a background job of
    a non-interactive shell does, passes SIG_IGN on, and a Python started so never raises KeyboardInterrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.slow
def test_killing_the_joblib_launchers_leader_ends_its_workers(tmp_path):
    sweep = tmp_path / "sweep"
    leader = _start(["-m", "pipeline.stages.train", "-m", "seed=0,1,2,3", *SMOKE, f"{UPDATES}=300",
                     "hydra/launcher=local", f"hydra.sweep.dir={sweep}"])
    try:
        wait_for(lambda: len([p for p in pids_with_parent(leader.pid) if "popen_loky" in _cmdline(p)]) == 2
                 and (sweep / "1/job.json").exists(), 120, "two loky workers running jobs")
        workers = [p for p in pids_with_parent(leader.pid) if "popen_loky" in _cmdline(p)]
        leader.kill()
        leader.wait()
        wait_for(lambda: not any(alive(w) for w in workers), 10, f"the loky workers {workers} to end")
    finally:
        for pid in pids_with_parent(leader.pid):
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass


# ------------------------------------------------------------ 6. one-line errors for every way a run ends


@pytest.mark.parametrize("override, says", [
    ("profile=doesnotexist", "profile: no option 'doesnotexist'; options: full, smoke"),
    ("cartpole.nope=1", "cartpole.nope is not a config key"),
])
@pytest.mark.parametrize("program", ["tools.compose", "stages.train"])
@pytest.mark.slow
def test_an_unknown_group_option_or_key_is_one_line_from_compose_and_from_a_stage(tmp_path, program, override, says):
    """compose printed Hydra's 57-line traceback; a stage named the option but not on its own line of options."""
    extra = [f"--output={tmp_path / 'params.yaml'}"] if program == "tools.compose" \
        else [f"hydra.run.dir={tmp_path / 'r'}"]
    res = run_here(["-m", f"pipeline.{program}", override, *extra])
    assert res.returncode == 2, res.stderr[-2000:]
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0], res.stderr[-2000:]
    assert "Config search path" not in lines[0]
    assert not (tmp_path / "params.yaml").exists() and not (tmp_path / "r").exists()


@pytest.mark.slow
def test_an_unknown_hydra_key_of_a_stage_is_one_line_before_any_run_directory(tmp_path):
    """The check before Hydra starts composes Hydra's own overrides too (it used to pass them to Hydra, whose
    error took six lines, a hint about HYDRA_FULL_ERROR among them, and exit status 1)."""
    res = run_here(["-m", "pipeline.stages.train", "hydra.nope=1", f"hydra.run.dir={tmp_path / 'r'}"])
    assert res.returncode == 2, res.stderr[-2000:]
    assert res.stderr.splitlines() == ["error: hydra.nope is not a config key (`python -m pipeline.stages.<stage> "
                                       "--help`; docs/configuration.md)"]
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_compose_names_the_group_as_typed_with_its_options():
    from pipeline.tools.compose import compose
    from pipeline.core.config import ConfigError

    with pytest.raises(ConfigError, match=(r"^experiment@cartpole: no option 'nope'; options: cartpole, "
                                           r"inverted_double_pendulum, inverted_pendulum, robot$")):
        compose(["experiment@cartpole=nope"])
    with pytest.raises(ConfigError, match=r"^sweep: a config group with no default here; add one with \+sweep="):
        compose(["sweep=sigma"])
    with pytest.raises(ConfigError, match=r"^override 'profile=\[' is malformed"):
        compose(["profile=["])


def _file_in_the_way(tmp_path: Path) -> Path:
    (tmp_path / "a_file").write_text("")
    return tmp_path / "a_file" / "out"  # no one, not even root, can create a folder inside a regular file


@pytest.mark.slow
@pytest.mark.parametrize("where", ["under a regular file", "under /proc"])
def test_an_unwritable_out_dir_fails_before_any_work_in_one_line(tmp_path, where):
    """It trained to the end and then died with a 20-line PermissionError traceback. Root may write into a
    chmod 0o555 folder, and os.access says yes to root for /proc, so both cases are ones that really fail."""
    out = _file_in_the_way(tmp_path) if where == "under a regular file" else Path(f"/proc/zpolicy-test-{os.getpid()}")
    res = run_here(["-m", "pipeline.stages.train", *SMOKE, f"{UPDATES}=100", f"out_dir={out}",
               f"hydra.run.dir={tmp_path / 'run'}"])
    assert res.returncode == 1, res.stderr[-2000:]
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: train: {out} is not writable"), res.stderr[-2000:]
    assert "eval reward" not in res.stdout  # refused before training
    assert not (tmp_path / "run" / "timings.json").exists()


@pytest.mark.slow
def test_an_unwritable_hand_run_directory_is_one_line(tmp_path):
    run_dir = _file_in_the_way(tmp_path)
    res = run_here(["-m", "pipeline.stages.train", *SMOKE, f"hydra.run.dir={run_dir}"])
    assert res.returncode == 1, res.stderr[-2000:]
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert lines == [f"error: run directory {run_dir} is not writable (Not a directory); choose another one with "
                     "hydra.run.dir=..."], res.stderr[-2000:]


_FAILING_STAGE = """
import sys
from pipeline.core import app

@app.stage("probe", ("x.json",))
def main(run):
    raise {error}

main()
"""


@pytest.mark.slow
@pytest.mark.parametrize("error, says", [
    ("KeyError('theta')", "error: probe: KeyError: 'theta'"),
    ("PermissionError(13, 'Permission denied', '/data/x.json')", "error: probe: [Errno 13] Permission denied: "
                                                                   "'/data/x.json'"),
    ("OSError(28, 'No space left on device')", "error: probe: [Errno 28] No space left on device"),
])
def test_a_stage_raising_oserror_or_keyerror_fails_in_one_line(tmp_path, error, says):
    args = ["-c", _FAILING_STAGE.format(error=error), "profile=smoke", f"hydra.run.dir={tmp_path / 'r'}"]
    res = run_here(args)
    assert res.returncode == 1, res.stderr[-2000:]
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(says), res.stderr[-2000:]
    full = run_here([*args[:2], "profile=smoke", f"hydra.run.dir={tmp_path / 'full'}"],
                    extra_env={"HYDRA_FULL_ERROR": "1"})
    assert full.returncode == 1 and "Traceback" in full.stderr, full.stderr[-2000:]


def test_an_interrupted_folder_discards_what_it_wrote(tmp_path):
    (tmp_path / "theirs.txt").write_text("not ours")
    out = Folder(tmp_path, declared=["history.npz", "summary.json", "policies/"])
    out.write_json("summary.json", {"a": 1})
    out.write_text("policies/run_00.json", "{}")
    assert sorted(p.name for p in out.discard()) == ["run_00.json", "summary.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["theirs.txt"]


def _read_until(stream, text: str, timeout: float) -> list:
    """Lines of ``stream`` up to the first holding ``text``."""
    import select

    lines, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        ready, _, _ = select.select([stream], [], [], 0.2)
        if ready:
            line = stream.readline()
            if not line:
                break
            lines.append(line)
            if text in line:
                return lines
    raise AssertionError(f"no line with {text!r} within {timeout} s: {''.join(lines)[-2000:]}")


@pytest.mark.slow
def test_ctrl_c_during_training_is_one_line_exit_130_and_leaves_no_output(tmp_path):
    """It printed ~170 lines of KeyboardInterrupt tracebacks from the stage and its two workers."""
    out = tmp_path / "out"
    env = command_env()
    proc = subprocess.Popen([PY, "-m", "pipeline.stages.train", "exp=cartpole", "variant=unreg", "profile=smoke",
                             "workers=2", "progress=false", "cartpole.learners.unreg.updates=5000", f"out_dir={out}",
                             f"hydra.run.dir={tmp_path / 'run'}"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True,
                            # as from a terminal: SIGINT at its default. A caller that ignores it (a background job
                            # of a non-interactive shell, as `make test &` in a script) would pass SIG_IGN on, and
                            # a Python started with SIGINT ignored never installs its KeyboardInterrupt handler
                            preexec_fn=_default_sigint)
    try:
        _read_until(proc.stdout, "numerics", 60)  # the stage's first line (numerics: ... or its warning)
        wait_for(lambda: len([p for p in pids_with_parent(proc.pid) if "spawn_main" in _cmdline(p)]) == 2, 60,
                 "two training workers")
        # a worker's `import mujoco` without MUJOCO_GL ran GLFW's probe child, which, when the worker was ended
        # during that import, printed a BrokenPipeError traceback (1 run in 5 on a loaded machine)
        workers = [p for p in pids_with_parent(proc.pid) if "spawn_main" in _cmdline(p)]
        assert all(b"MUJOCO_GL=disable" in Path(f"/proc/{p}/environ").read_bytes().split(b"\0") for p in workers)
        # at once, maybe while the stage still starts its workers (SIGINT blocked then: delivered afterwards)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole foreground group
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    after = [line for line in (stdout + stderr).splitlines() if line.strip()]
    assert proc.returncode == 130, (proc.returncode, stderr[-3000:])
    assert len(after) <= 2 and not any("Traceback" in line for line in after), stdout + stderr
    assert f"interrupted: train@cartpole-unreg; nothing written to {out}" in stderr
    assert not out.exists() or list(out.iterdir()) == []
    wait_for(lambda: not _group_alive(proc.pid), 10, "the workers to end")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


_CTRL_C_WHILE_SPAWNING = """
import contextlib, os, signal, sys, time
import numpy as np
from zpolicy import SumController, parallel
from zpolicy.learn import LearnerConfig
from zpolicy.plants.cartpole import CartPole

spawning = parallel._environment

def workers():
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if int(open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[1]) == os.getpid() \
                    and "spawn_main" in open(f"/proc/{pid}/cmdline").read():
                found.append(pid)
        except (OSError, IndexError):
            pass
    return found

def sigint_set_up(pid):  # Python's handler installed (caught) or ignored: a Python that has started
    lines = [line.split() for line in open(f"/proc/{pid}/status") if line.startswith(("SigCgt:", "SigIgn:"))]
    return any(int(mask, 16) & (1 << (signal.SIGINT - 1)) for _, mask in lines)

@contextlib.contextmanager
def ctrl_c_while_spawning(values):
    with spawning(values):  # inside the window in which the pool starts its workers
        yield
        deadline = time.monotonic() + 60
        while not (len(found := workers()) == 2 and all(sigint_set_up(p) for p in found)):
            assert time.monotonic() < deadline, "no two starting workers"
            time.sleep(0.002)
        os.killpg(0, signal.SIGINT)  # a terminal's Ctrl-C: to this process and its starting workers

parallel._environment = ctrl_c_while_spawning
try:
    parallel.train_parallel(CartPole(), SumController((2, 2), 2.0), np.zeros(6), [0.5, 0.05],
                            LearnerConfig(trials_per_update=4, updates=200, horizon=100), 0, [0, 1], workers=2)
except KeyboardInterrupt:
    print("interrupted")
    sys.exit(130)
print("trained to the end")
"""


@pytest.mark.slow
def test_a_ctrl_c_while_the_workers_start_is_not_lost():
    """The pool started its workers with SIGINT ignored (so that they inherit SIG_IGN): a Ctrl-C in that window
    was lost and the stage trained to the end. Blocked as well, it is delivered once the workers are up; it
    reaches the starting workers too (sent once their Python has set up its signals), without a traceback."""
    res = run_python(["-c", _CTRL_C_WHILE_SPAWNING], timeout=120, preexec_fn=_default_sigint,
                     start_new_session=True)
    assert (res.returncode, res.stdout.strip()) == (130, "interrupted"), (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr, res.stderr


def test_a_run_without_a_single_step_is_counted():
    from pipeline.reporting.metrics import learning_faults, runs_without_step

    step_norm = np.array([[0.0, 0.0, 0.0], [0.0, 1e-300, 0.0], [0.2, 0.0, 0.1]])
    np.testing.assert_array_equal(runs_without_step(step_norm), [True, False, False])
    np.testing.assert_array_equal(runs_without_step(np.zeros((2, 0))), [False, False])  # no update, no fault
    h = _history_arrays(step_norm=np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]]))
    assert learning_faults(h)["runs_without_step"] == 1


@pytest.mark.slow
def test_a_training_that_takes_no_step_warns_once_and_records_it(tmp_path):
    """policy.sigma=1e-12: every return is the same, so every gradient and step is 0; it said nothing."""
    res = run_here(["-m", "pipeline.stages.train", *SMOKE, "policy.sigma=1e-12", f"hydra.run.dir={tmp_path}"])
    assert res.returncode == 0, res.stderr[-2000:]
    warnings = [line for line in res.stdout.splitlines() if "took no step" in line]
    assert len(warnings) == 1 and "run(s) 0, 1 took no step in 3 updates" in warnings[0], res.stdout
    assert "cartpole.policy.sigma=1e-12" in warnings[0]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runs_without_step"] == 2
    with np.load(tmp_path / "history.npz") as h:
        assert np.all(h["step_norm"] == 0)


def test_a_cart_pole_start_outside_the_failure_limits_is_refused_by_the_plant():
    from zpolicy.plants.cartpole import CartPole

    plant = CartPole()  # limits |x| < 2.4 m, |angle| < 0.7 rad
    inside = [[0.5, 0.05, 3.0, -1.0], [-2.39, 0.69, 0.0, 0.0]]  # velocities have no limit
    np.testing.assert_array_equal(plant.check_starts(inside), inside)
    for _row, start in enumerate([[1e9, 0.0], [2.4, 0.0], [0.0, -0.7], [0.0, 3.0]]):
        with pytest.raises(ValueError, match=r"^starts: row 1, \(x, angle\) = .*outside the failure limits "
                                             r"\|x\| < 2.4 m, \|angle\| < 0.7 rad"):
            plant.check_starts([[0.5, 0.05], start])
    with pytest.raises(ValueError, match=r"starts must be \(1, 2\) rows"):
        plant.check_starts([[0.5, 0.05, 1.0]])
    # the batch itself may be put anywhere (tests of the failure rule do so): an episode may not start there
    plant.batch(1).reset([[3.0, 1.0]])


@pytest.mark.slow
@pytest.mark.parametrize("start, shown", [("[1e9,0]", "1e+09"), ("[0.5,-0.7]", "-0.7")])
def test_play_refuses_a_cart_pole_start_outside_the_failure_limits_in_one_line(tmp_path, start, shown):
    """``play start=[1e9,0]`` was accepted and 'failed' in one step."""
    from pipeline import experiments
    from pipeline.core.app import compose_config, load

    config, sections = load(compose_config([]))
    controller = experiments.get("cartpole")(sections["cartpole"], config.seed).controller
    policy = tmp_path / "initial.json"  # what play checks of an imitation: its degrees and theta's size
    policy.write_text(json.dumps({"theta": [0.0] * controller.n_params, "degrees": list(controller.degrees)}))
    res = run_here(["-m", "pipeline.tools.play", f"policy={policy}", f"start={start}"])
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"error: --start {start.strip('[]')}: starts: row 0"), res.stderr
    assert shown in lines[0] and "outside the failure limits" in lines[0]
    assert res.stdout == ""  # no episode ran
