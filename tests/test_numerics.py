"""The pinned numerical environment (pipeline.core.numerics): the same bits whatever the caller's shell says.

The unregularised learner is chaotic: a last-digit difference in one BLAS call or one ``exp``
grows into a different history within a few updates. So a short unregularised training is run
under several caller environments (OpenBLAS kernels, BLAS threads, numpy's CPU features) and
must give the same bytes of ``history.npz`` every time; and inside each of these stages,
threadpoolctl must report the pinned kernel and one thread.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
from pathlib import Path

import pytest

from pipeline.core import app, numerics
from pipeline.core.app import ROOT

from conftest import PY

_PIN_VARS = ("OPENBLAS_CORETYPE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "NPY_DISABLE_CPU_FEATURES",
             "NPY_ENABLE_CPU_FEATURES")


def _cpu_flags() -> set:
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as fh:
            return next((set(line.split(":", 1)[1].split()) for line in fh if line.startswith("flags")), set())
    except OSError:
        return set()


def caller_environments() -> dict:
    """Caller environments that conflict with the pin and with each other (kernels this CPU can run).

    The pin's own settings are not among them: a stage overrides the caller's before numpy loads
    (test_pin_overrides_the_callers_settings), so a caller that sets them gives the stage the very environment
    "unset" gives it."""
    flags = _cpu_flags()
    envs = {
        "unset": {},
        "SandyBridge-2threads-numpy-baseline": {"OPENBLAS_CORETYPE": "SandyBridge", "OMP_NUM_THREADS": "2",
                                                "NPY_DISABLE_CPU_FEATURES": "X86_V3 " + numerics.NUMPY_DISABLED},
        "Prescott-2threads": {"OPENBLAS_CORETYPE": "Prescott", "OPENBLAS_NUM_THREADS": "2"},
    }
    if "avx512f" in flags:  # the kernels the committed results were once made with
        envs["SkylakeX-2threads"] = {"OPENBLAS_CORETYPE": "SkylakeX", "OPENBLAS_NUM_THREADS": "2"}
    return envs


def _caller_env(extra: dict) -> dict:
    """This process's environment without the pin (conftest set it), plus the caller's own settings."""
    env = {k: v for k, v in os.environ.items() if k not in _PIN_VARS and k != "HYDRA_FULL_ERROR"}
    env.update(extra, DVC_NO_ANALYTICS="1")
    return env


def _train(out: Path, env: dict) -> subprocess.Popen:
    """The smoke-size unregularised cart-pole training (2 runs x 3 updates), as a hand run into ``out``."""
    args = [PY, "-m", "pipeline.stages.train", "exp=cartpole", "variant=unreg", "profile=smoke", "workers=1",
            "progress=false", f"out_dir={out}", f"timings={out.parent / (out.name + '-timings')}",
            f"hydra.run.dir={out.parent / (out.name + '-hydra')}"]
    return subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture(scope="module")
def trainings(tmp_path_factory):
    """{environment name: (history.npz bytes, timings record, stdout + stderr)}, two trainings at a time."""
    root = tmp_path_factory.mktemp("numerics")
    envs = list(caller_environments().items())
    results = {}
    for i in range(0, len(envs), 2):
        procs = [(name, _train(root / name, _caller_env(extra))) for name, extra in envs[i:i + 2]]
        for name, proc in procs:
            out, err = proc.communicate(timeout=300)
            assert proc.returncode == 0, f"{name}: {err[-2000:]}"
            record = json.loads((root / f"{name}-timings" / "train@cartpole-unreg.json").read_text())
            results[name] = ((root / name / "history.npz").read_bytes(), record, out + err)
    return results


@pytest.mark.slow
def test_chaotic_training_gives_the_same_bytes_under_every_caller_environment(trainings):
    first_name, (first, _, _) = next(iter(trainings.items()))
    differ = [name for name, (data, _, _) in trainings.items() if data != first]
    assert not differ, f"history.npz under {differ} differs from the one under {first_name}"
    assert len(trainings) >= 3


@pytest.mark.slow
def test_each_stage_runs_the_pinned_kernel_on_one_thread(trainings):
    """threadpoolctl, read inside the stage (its timings record): Haswell, 1 thread, no AVX-512 numpy loop."""
    for name, (_, record, log) in trainings.items():
        state = record["numerics"]
        assert len(state["blas"]) == 2, f"{name}: expected numpy's and scipy's OpenBLAS, got {state['blas']}"
        for lib in state["blas"]:
            assert (lib["api"], lib["kernel"], lib["threads"]) == ("openblas", numerics.KERNEL, 1), (name, lib)
        assert set(state["numpy_dispatch"]) <= set(numerics.NUMPY_ALLOWED), (name, state["numpy_dispatch"])
        assert "X86_V3" in state["numpy_dispatch"], (name, state["numpy_dispatch"])
        assert "numerics: OpenBLAS Haswell x1" in log and "not pinned" not in log, (name, log[-1000:])


def test_this_test_process_is_pinned_too():
    """conftest imports pipeline first, so the in-process tests run on the pinned kernels as well."""
    assert numerics.check() == []


def test_check_names_each_way_the_pin_can_fail():
    pinned = {"blas": [{"library": "libscipy_openblas.so", "api": "openblas", "kernel": "Haswell", "threads": 1}],
              "numpy_dispatch": ["X86_V3"]}
    assert numerics.check(pinned) == []
    wrong = {"blas": [{"library": "a.so", "api": "openblas", "kernel": "SkylakeX", "threads": 2},
                      {"library": "b.so", "api": "mkl", "kernel": None, "threads": 1}],
             "numpy_dispatch": ["X86_V3", "X86_V4"]}
    problems = numerics.check(wrong)
    assert problems == ["a.so runs SkylakeX kernels, not Haswell", "a.so runs 2 threads, not 1",
                        "b.so is mkl, not OpenBLAS: the kernel pin does not apply",
                        "numpy dispatches to X86_V4 (beyond x86-64-v3)"], problems
    assert numerics.check({"blas": [], "numpy_dispatch": ["X86_V3"]}) == [
        "no BLAS that threadpoolctl can read: its kernel is unknown"]


def test_a_stage_where_the_pin_does_not_hold_says_so_in_one_line(monkeypatch, caplog):
    state = {"blas": [{"library": "a.so", "api": "openblas", "kernel": "SkylakeX", "threads": 1}],
             "numpy_dispatch": ["X86_V3"]}
    monkeypatch.setattr(numerics, "state", lambda: state)
    with caplog.at_level(logging.INFO, logger="zpolicy"):
        app._report_numerics("train")
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 1 and lines[0].startswith("warning: train: numerics not pinned (a.so runs SkylakeX"), lines


@pytest.mark.slow
def test_numpy_loaded_before_the_pin_is_reported():
    code = "import numpy; import pipeline.core.numerics as n; print(n.check())"
    res = subprocess.run([PY, "-c", code], cwd=ROOT, env=_caller_env({"OPENBLAS_CORETYPE": "SandyBridge"}),
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "numpy was loaded before pipeline.core.numerics" in res.stdout, res.stdout


@pytest.mark.slow
def test_numpy_loaded_under_the_pinned_environment_is_not_reported():
    """A sweep's worker (joblib's loky) loads numpy before the stage's code, under the environment it inherited
    from the pinned parent: its kernels are the pinned ones, so there is nothing to warn about."""
    code = ("import os, pipeline.core.numerics as n; os.environ.update(n.pin()); import subprocess, sys; "
            "print(subprocess.run([sys.executable, '-c', 'import numpy; import pipeline.core.numerics as m; "
            "print(m.check())'], capture_output=True, text=True).stdout)")
    res = subprocess.run([PY, "-c", code], cwd=ROOT, env=_caller_env({"OPENBLAS_CORETYPE": "SandyBridge"}),
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert "loaded before" not in res.stdout and "SandyBridge" not in res.stdout, res.stdout


def test_pin_overrides_the_callers_settings():
    code = ("import os, pipeline; print(' '.join(os.environ.get(k, '-') for k in ('OPENBLAS_CORETYPE', "
            "'OPENBLAS_NUM_THREADS', 'NPY_DISABLE_CPU_FEATURES', 'NPY_ENABLE_CPU_FEATURES')))")
    env = _caller_env({"OPENBLAS_CORETYPE": "Prescott", "OPENBLAS_NUM_THREADS": "8",
                       "NPY_ENABLE_CPU_FEATURES": "X86_V2"})
    res = subprocess.run([PY, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
    assert res.stdout.split() == ["Haswell", "1", *numerics.NUMPY_DISABLED.split(), "-"], res.stdout
