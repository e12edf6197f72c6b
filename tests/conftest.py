"""Shared test helpers: the repository and its interpreter, running a command as a user types it, random stable
z-policies built from their poles, and eq. 55 by hand."""

from __future__ import annotations

import pipeline  # noqa: F401, I001  (first: pins the numerical environment before numpy loads; pipeline.core.numerics)
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

# pytest keeps the test modules it rewrote for its assertion messages (tests/__pycache__/*-pytest-*.pyc) only when
# Python may write bytecode: under PYTHONDONTWRITEBYTECODE=1 (set on some machines, this one included) every
# collection would rewrite all the test files again, 4-5 s of each worker's start (make test-fast took 14 s).
# This allows writing in this process only (the commands the tests start inherit the environment unchanged);
# what is written is Python's own cache, ignored by git and DVC (.gitignore, .dvcignore).
sys.dont_write_bytecode = False

ROOT = Path(__file__).resolve().parents[1]   # the repository
PY = sys.executable                          # the project's interpreter (.venv/bin/python)
BIN = Path(PY).parent                        # its scripts: dvc, mkdocs, ruff, mypy
SMOKE = ["profile=smoke", "progress=false", "workers=1"]   # a stage at smoke size, quietly, in one process


def command_env(extra_env: dict | None = None) -> dict:
    """The caller's environment without ``HYDRA_FULL_ERROR`` (which would add tracebacks to the one-line errors
    the tests read), ``extra_env`` on top: what :func:`run_python` and :func:`run_in_process` run a command in."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env.update(extra_env or {})
    return env


def run_python(args, *, cwd=ROOT, timeout: float = 300, extra_env: dict | None = None,
               **kw) -> subprocess.CompletedProcess:
    """``python <args>`` as a user types it, in ``cwd``, in :func:`command_env`; output captured as text."""
    return subprocess.run([PY, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env=command_env(extra_env), **kw)


def run_in_process(args, *, cwd=ROOT, extra_env: dict | None = None) -> subprocess.CompletedProcess:
    """``python -m <module> <args>`` (or ``python -c <code> <args>``) as :func:`run_python` runs it, but in this
    process: no interpreter start and no imports of numpy, MuJoCo and Hydra per call (about 1 s each).

    The module runs as ``__main__`` (runpy) with the ``sys.argv``, working directory and environment of that
    command (``extra_env`` on top, no ``HYDRA_FULL_ERROR``); its exit status, stdout and stderr come back as a
    ``CompletedProcess``, an exception that escapes it as Python's traceback and status 1. For what a process
    would do alike: one-line errors, refusals before any work, small runs and sweeps with ``workers=1`` and
    Hydra's basic launcher. The claims of run and sweep directories it took (``pipeline.core.callbacks.claim``:
    a lock held until the process ends) are released when it returns, as the kernel releases a process's.
    Signals, kills, caller numerics, DVC, parallel workers and two runs at once need :func:`run_python`;
    tests/test_in_process.py holds the two to the same answers."""
    import contextlib
    import io
    import logging
    import runpy
    import traceback
    import warnings

    from hydra.core.global_hydra import GlobalHydra

    from pipeline.core import app, callbacks

    assert args[0] in ("-m", "-c"), f"run_in_process runs `python -m <module> ...` or `python -c <code>`, not {args}"
    out, err = io.StringIO(), io.StringIO()
    env = command_env(extra_env)
    # this process has pipeline imported; a process started elsewhere finds it only through PYTHONPATH
    assert Path(cwd).resolve() == ROOT or str(ROOT) in env.get("PYTHONPATH", "").split(os.pathsep), \
        f"python started in {cwd} would not find the pipeline package: run from {ROOT}"
    saved_env, saved_argv, saved_cwd = dict(os.environ), sys.argv[:], os.getcwd()
    root = logging.getLogger()
    saved_handlers, saved_level = root.handlers[:], root.level
    claims_before = len(callbacks._held)
    status = 0
    try:
        os.environ.clear()
        os.environ.update(env)
        os.chdir(cwd)
        sys.argv = [args[1] if args[0] == "-m" else "-c", *map(str, args[2:])]
        app._TYPED_AS.clear()
        GlobalHydra.instance().clear()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
            # runpy's note that the module is imported already (by an earlier call or a test): running it as
            # __main__ is what is asked for here
            warnings.filterwarnings("ignore", message=".* found in sys.modules after import of package",
                                    category=RuntimeWarning)
            try:
                if args[0] == "-m":
                    runpy.run_module(args[1], run_name="__main__", alter_sys=True)
                else:
                    exec(compile(args[1], "<string>", "exec"), {"__name__": "__main__"})  # noqa: S102
            except SystemExit as exc:
                code = exc.code
                status = code if isinstance(code, int) else (0 if code is None else 1)
                if code is not None and not isinstance(code, int):
                    print(code, file=sys.stderr)
            except Exception:  # noqa: BLE001  (as the interpreter reports an uncaught exception)
                traceback.print_exc()
                status = 1
    finally:
        for fd in callbacks._held[claims_before:]:  # the claims this run took end with it, as with a process
            os.close(fd)
        del callbacks._held[claims_before:]
        GlobalHydra.instance().clear()
        app._TYPED_AS.clear()
        sys.argv = saved_argv
        os.chdir(saved_cwd)
        os.environ.clear()
        os.environ.update(saved_env)
        root.handlers[:] = saved_handlers
        root.setLevel(saved_level)
    return subprocess.CompletedProcess(["python", *map(str, args)], status, out.getvalue(), err.getvalue())


# Files by their wall time in the suite, longest first (pytest --durations), handed out in this order
# (pyproject.toml: --dist loadfile --no-loadscope-reorder). pytest-xdist starts each worker with one file and
# then gives each a second, so the third is a short one: the worker that runs the longest holds no long file
# back until that one ends. In tests/smoke/ (`make test-smoke`) one worker first runs the single-stage
# check (test_dvc_single_stage.py, which needs no smoke run) while the other runs the session's smoke
# `dvc repro` (test_dvc_deps.py); then the first adds a plant to a copy of that run (test_added_plant.py,
# the longest after it) while the second checks the deps. Run last, the single-stage check lengthened the
# longer worker's tail by its 6 s.
LONGEST_FIRST = ("test_dvc_single_stage.py", "test_dvc_deps.py", "test_added_plant.py", "test_faults.py",
                 "test_annotations.py", "test_studies.py", "test_pipeline.py", "test_configured.py", "test_docs.py",
                 "test_play.py", "test_policy_stages.py", "test_sweeps.py", "test_in_process.py", "test_numerics.py",
                 "test_readme_commands.py", "test_media.py")


def pytest_collection_modifyitems(items):
    """Collect the longest files first (the rest in their usual order): both workers finish near together."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


def random_poles(rng: np.random.Generator, n_poles: int, max_radius: float = 0.85) -> np.ndarray:
    """``n_poles`` poles strictly inside the circle of radius ``max_radius``, closed under conjugation.

    Complex poles come in conjugate pairs so that ``np.poly`` gives a real polynomial.
    """
    poles = []
    while len(poles) < n_poles:
        radius = rng.uniform(0.05, max_radius)
        if n_poles - len(poles) >= 2 and rng.random() < 0.5:
            angle = rng.uniform(0.1, np.pi - 0.1)
            p = radius * np.exp(1j * angle)
            poles += [p, np.conj(p)]
        else:
            poles.append(radius * rng.choice([-1.0, 1.0]))
    return np.asarray(poles, dtype=complex)


def stable_ba(rng: np.random.Generator, degree: int, max_radius: float = 0.85):
    """Numerator, denominator (powers of z^-1, a[0] = 1) and poles of a random stable policy."""
    poles = random_poles(rng, degree - 1, max_radius)
    a = np.real(np.poly(poles)) if degree > 1 else np.array([1.0])
    b = rng.normal(size=degree)
    return b, a, poles


def eq55_filter(theta, degree: int, e) -> np.ndarray:
    """Eq. 55 written out as a loop, straight from theta, zeros before t = 0.

    a(t) = e(t+1-m) theta_1 + ... + e(t) theta_m + a(t+1-m) theta_(m+1) + ... + a(t-1) theta_(2m-1)
    (the paper's 1-based theta_i is ``theta[i-1]`` here). ``e`` has shape (..., horizon).
    """
    theta = np.asarray(theta, dtype=float)
    e = np.asarray(e, dtype=float)
    m = degree
    out = np.zeros_like(e)
    horizon = e.shape[-1]
    for t in range(horizon):
        acc = np.zeros(e.shape[:-1])
        for i in range(1, m + 1):  # theta_i weights e(t + i - m)
            k = t + i - m
            if k >= 0:
                acc = acc + theta[i - 1] * e[..., k]
        for i in range(1, m):  # theta_(m+i) weights a(t + i - m)
            k = t + i - m
            if k >= 0:
                acc = acc + theta[m + i - 1] * out[..., k]
        out[..., t] = acc
    return out


def eq57_rows(e, fed_back, degree: int) -> np.ndarray:
    """Regressor rows of eq. 57 by hand: [e(t+1-m) .. e(t), a(t+1-m) .. a(t-1)], zeros before t = 0.

    ``e`` and ``fed_back`` have shape (horizon,); returns (horizon, 2*degree - 1).
    """
    e = np.asarray(e, dtype=float)
    fed_back = np.asarray(fed_back, dtype=float)
    m = degree
    horizon = e.shape[0]
    rows = np.zeros((horizon, 2 * m - 1))
    for t in range(horizon):
        for i in range(1, m + 1):
            k = t + i - m
            rows[t, i - 1] = e[k] if k >= 0 else 0.0
        for i in range(1, m):
            k = t + i - m
            rows[t, m + i - 1] = fed_back[k] if k >= 0 else 0.0
    return rows


def assert_same_roots(actual, expected, tol: float) -> None:
    """Every root of ``expected`` has its own root of ``actual`` within ``tol`` (greedy matching)."""
    actual = list(np.asarray(actual, dtype=complex))
    expected = np.asarray(expected, dtype=complex)
    assert len(actual) == len(expected), f"{len(actual)} roots, expected {len(expected)}"
    for r in expected:
        dist = [abs(r - x) for x in actual]
        j = int(np.argmin(dist))
        assert dist[j] < tol, f"no root within {tol} of {r}; closest {actual[j]}"
        actual.pop(j)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240601)


@pytest.fixture(scope="session")
def cartpole_imitation():
    """(plant, theta0): the default cart-pole and the degree-10 imitation of a PD demonstration from
    (0.5 m, 0.05 rad), the learners' usual start."""
    from zpolicy.demonstrators import pd_sample_controllers
    from zpolicy.imitation import fit_zpolicy
    from zpolicy.plants.cartpole import CartPole
    from zpolicy.rollout import rollout

    plant = CartPole()
    demo, theta_demo = pd_sample_controllers(plant.control_period, 1.0, 2.0, 30.0, 5.0)
    ep = rollout(plant.batch(1), demo, theta_demo[None], np.array([[0.5, 0.05]]), 300)
    parts = [fit_zpolicy(ep.e[0, :, i], ep.applied[0, :, i], 10).policy.theta for i in range(2)]
    return plant, np.concatenate(parts)


def bare_env() -> dict:
    """A login shell's environment without the project's: PATH=/usr/bin:/bin, nothing of the venv."""
    env = {k: os.environ[k] for k in ("HOME", "LANG", "LC_ALL", "TMPDIR", "USER") if k in os.environ}
    return dict(env, PATH="/usr/bin:/bin", DVC_NO_ANALYTICS="1")


def run_shell(cmd: str, cwd: Path = ROOT, timeout: float = 300) -> subprocess.CompletedProcess:
    """``cmd`` as a shell runs it (``/bin/sh -c``) in ``cwd``, with :func:`bare_env`: a page's command as written."""
    return subprocess.run(["/bin/sh", "-c", cmd], cwd=cwd, env=bare_env(), capture_output=True, text=True,
                          timeout=timeout)


def copy_worktree(dest):
    """Copy the repository's tracked and untracked-but-not-ignored files into ``dest`` (no .git), as the smoke
    check copies its own (ci/smoke_copy.py; ``deps/``'s links stay links); returns it."""
    if str(ROOT / "ci") not in sys.path:
        sys.path.insert(0, str(ROOT / "ci"))
    import smoke_copy  # ci/smoke_copy.py, as tests/smoke/smoke_run.py imports it

    dest = Path(dest)
    smoke_copy.copy_worktree(dest)
    return dest
