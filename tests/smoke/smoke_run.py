"""The one probed smoke ``dvc repro`` that the tests of ``tests/smoke/`` share, and their DVC helpers.

:func:`probed` runs the smoke profile of the whole pipeline (``python -m pipeline.tools.compose
profile=smoke && dvc repro``) in a copy of this commit prepared as the smoke check prepares its own
(``ci/smoke_copy.py``), with ``tests/smoke/probe`` on PYTHONPATH: its ``sitecustomize`` records, for every stage
process, the modules of ``zpolicy/`` and ``pipeline/`` it imported (transitively, at run time, lazy imports
included), the files it opened for reading (the MJCF files among them) and the config keys the typed config
handed out.

The run is made once per pytest session, by whichever pytest-xdist worker asks first: the others wait for
it on a file lock in the session's shared temporary folder and read the same copy. A failed run is recorded
there, so that every test that needs it fails with its message instead of running the pipeline again. No
test changes the shared copy: one that edits files works in a copy of its own (:func:`own_copy`).

With ``ZP_SMOKE_RUN=<dir>`` (``.ci/run``), the reproduced copy is also kept there, and the smoke check
(``ci/smoke.py check --run <dir>``) diffs this run against the committed smoke results instead of running
the pipeline once more.
"""

from __future__ import annotations

import fcntl
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import BIN, PY, ROOT, copy_worktree

sys.path.insert(0, str(ROOT / "ci"))
import smoke_copy  # noqa: E402  (ci/smoke_copy.py: the smoke check's copy)

PROBE = Path(__file__).resolve().parent / "probe"


def _env(repo: Path, probe_dir: Path | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "DVC_ROOT", "HYDRA_FULL_ERROR")}
    env.update(DVC_NO_ANALYTICS="1", GIT_TERMINAL_PROMPT="0", PYTHONPATH=str(repo))
    if probe_dir is not None:
        env.update(PYTHONPATH=f"{PROBE}{os.pathsep}{repo}", ZPOLICY_PROBE_DIR=str(probe_dir))
    return env


def run_ok(args, repo: Path, probe_dir: Path | None = None, timeout=900) -> subprocess.CompletedProcess:
    res = subprocess.run(args, cwd=repo, env=_env(repo, probe_dir), capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(map(str, args))}:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res


def dvc_status(repo: Path) -> set:
    """The stages ``dvc status`` finds stale: DVC's ``Repo.status``, which ``dvc status --json`` prints, called in
    this process instead of starting the command twelve times in tests/smoke/ (three calls in one process took
    0.74 of the CPU time of three commands, interleaved: the command's start is about 40% of a call).

    DVC parses the params file anew for every stage that lists params (ruamel, 39 times the same params.yaml
    in a call): here each content of a file is parsed once per call and every stage gets its own copy of the
    result (``dvc.dependency.param.load_path``), so DVC compares the same values and decides the same."""
    import contextlib
    import copy
    from unittest import mock

    from dvc.dependency import param
    from dvc.repo import Repo

    parsed: dict = {}
    load_path = param.load_path

    def load_once(path, fs, **kwargs):
        key = (path, repr(sorted(kwargs.items())), fs.cat_file(path))
        if key not in parsed:
            parsed[key] = load_path(path, fs, **kwargs)
        return copy.deepcopy(parsed[key])

    # in the repository, as the command runs: DVC names a stage relative to the working directory
    with mock.patch.object(param, "load_path", load_once), contextlib.chdir(repo), Repo(str(repo)) as dvc_repo:
        return set(dvc_repo.status())


def _reproduce(root: Path) -> None:
    """The probed smoke run in ``root/repo``; its probe records, by stage, in ``root/records.json``."""
    from dvc.repo import Repo

    repo = copy_worktree(root / "repo")
    smoke_copy.prepare(repo)  # as the smoke check prepares its copy: no dvc.lock, no generated outputs, one commit
    run_ok([PY, "-m", "pipeline.tools.compose", "profile=smoke"], repo)
    probe_dir = root / "probe"
    probe_dir.mkdir()
    start = time.perf_counter()
    res = run_ok([str(BIN / "dvc"), "repro"], repo, probe_dir)
    if os.environ.get("ZP_SMOKE_RUN"):  # .ci/run: the smoke check diffs this run instead of running its own
        kept = Path(os.environ["ZP_SMOKE_RUN"])
        kept.parent.mkdir(parents=True, exist_ok=True)
        (kept.parent / f"{kept.name}.log").write_text(f"$ dvc repro (tests/smoke/smoke_run.py, probed)\n"
                                                        f"{res.stdout}{res.stderr}")
        smoke_copy.keep_run(repo, kept, time.perf_counter() - start)  # last: its <run>.json says the copy is complete
    stages = {s.name: s for s in Repo(str(repo)).index.stages}
    by_argv = {tuple(shlex.split(s.cmd)[1:]): name for name, s in stages.items()}
    records = {}
    for path in sorted(probe_dir.glob("*.json")):
        record = json.loads(path.read_text())
        name = by_argv.get(tuple(record["argv"][1:]))
        if name is not None:
            assert name not in records, f"{name} ran twice"
            records[name] = record
    assert set(records) == set(stages), f"stages without a probe record: {sorted(set(stages) - set(records))}"
    (root / "records.json").write_text(json.dumps(records))


@pytest.fixture(scope="session")
def probed(tmp_path_factory):
    """(repo copy, {stage: probe record}, {stage: DVC stage}) after the session's probed smoke ``dvc repro``.

    The copy is shared: read it, never change it (:func:`own_copy`).
    """
    from dvc.repo import Repo

    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # every worker's session folder
    root = shared / "smoke"
    failed = shared / "smoke-failed.txt"
    with open(shared / "smoke.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes: the first worker runs, the others wait
        if failed.exists():
            pytest.fail(f"the session's smoke run failed (in another test's setup):\n{failed.read_text()}")
        if not (root / "records.json").exists():
            shutil.rmtree(root, ignore_errors=True)
            try:
                _reproduce(root)
            except BaseException as err:
                failed.write_text(f"{type(err).__name__}: {err}"[-6000:])
                raise
    repo = root / "repo"
    stages = {s.name: s for s in Repo(str(repo)).index.stages}
    return repo, json.loads((root / "records.json").read_text()), stages


def own_copy(repo: Path, dest: Path) -> Path:
    """A copy of the reproduced ``repo`` (its outputs, DVC cache, dvc.lock and git history) to change."""
    shutil.copytree(repo, dest, symlinks=True)
    return dest
