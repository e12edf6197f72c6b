"""The temporary copy of the repository that a smoke run works in (``ci/smoke.py``; the tests' copies too).

The copy has no dvc.lock (it is deleted, so every stage runs from nothing and a stale committed
dvc.lock neither helps nor fails the check) and a ``.venv`` linked to the checkout's, which the
stage commands name (``"$DVC_ROOT"/.venv/bin/python``). Every command runs with ``.venv/bin`` (any
virtualenv's ``bin``) removed from PATH, as the README's ``.venv/bin/dvc repro`` runs from a plain
shell: a stage that looked ``python`` up on PATH would fail the run.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SMOKE = Path("reports/smoke")          # committed smoke baseline, relative to the repository root
METRICS = Path("reports/metrics")      # where the pipeline writes its metrics
GENERATED = ("data", "reports/figures", "reports/plots", "reports/metrics")
MANIFEST = SMOKE / "outputs.json"      # sha256 of the committed smoke run's outputs (make smoke)
RENDERED = ("reports/media/",)         # drawn by the system's OpenGL (Mesa's EGL): not in the manifest


def path_without_venv(path: str) -> str:
    """``path`` (a PATH value) without any virtualenv's ``bin`` (a folder beside a ``pyvenv.cfg``)."""
    return os.pathsep.join(p for p in path.split(os.pathsep) if p and not (Path(p).parent / "pyvenv.cfg").is_file())


def _env(repo: Path) -> dict:
    """The environment of every command in the copy: PATH without .venv/bin, as the README's commands run.

    The stage commands name their interpreter themselves (``"$DVC_ROOT"/.venv/bin/python`` in
    dvc.yaml), so a smoke run that passes proves that ``.venv/bin/dvc repro`` needs no activated
    environment. DVC_ROOT is left for DVC to set (an inherited one would point the stages elsewhere).
    """
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "DVC_ROOT")}
    return dict(env, PATH=path_without_venv(os.environ.get("PATH", "")) or os.defpath, PYTHONPATH=str(repo),
                DVC_NO_ANALYTICS="1", HYDRA_FULL_ERROR="1", GIT_TERMINAL_PROMPT="0")


def _git(repo: Path, *args: str, capture: bool = True) -> str:
    res = subprocess.run(["git", "-c", "user.email=ci@localhost", "-c", "user.name=ci", *args], cwd=repo,
                         check=True, capture_output=capture, text=True)
    return res.stdout if capture else ""


def copy_worktree(dest: Path) -> None:
    """The tracked and untracked-but-not-ignored files of the checkout, the links of ``deps/`` as links (the tests'
    copies too: tests/conftest.py)."""
    files = _git(ROOT, "ls-files", "-z", "--cached", "--others", "--exclude-standard").split("\0")
    for rel in filter(None, files):
        src = ROOT / rel
        target = dest / rel
        if src.is_symlink():  # deps/'s links stay links (to the copy's own modules)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.symlink(os.readlink(src), target)
        elif src.is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)


def link_venv(repo: Path) -> None:
    """``repo/.venv`` -> the checkout's ``.venv`` (what the stage commands run), kept out of git there."""
    venv = ROOT / ".venv"
    if not (venv / "bin" / "python").exists():
        raise RuntimeError(f"no {venv}/bin/python, which the stage commands in dvc.yaml run: `make setup` first")
    (repo / ".venv").symlink_to(venv.resolve(), target_is_directory=True)
    with open(repo / ".git" / "info" / "exclude", "a") as fh:
        fh.write("/.venv\n")  # .gitignore's `.venv/` matches a directory, not a symlink to one


def prepare(repo: Path) -> list[str]:
    """Commit the committed smoke results as the baseline of ``repo``; returns notes for the report."""
    notes = []
    for rel in GENERATED:
        shutil.rmtree(repo / rel, ignore_errors=True)
    (repo / "dvc.lock").unlink(missing_ok=True)
    smoke = repo / SMOKE
    if (smoke / "params.yaml").is_file():
        shutil.copy2(smoke / "params.yaml", repo / "params.yaml")
    else:
        notes.append(f"no committed `{SMOKE}/params.yaml`: params are diffed against the default `params.yaml`")
    committed = sorted((smoke / "metrics").glob("*.json")) if (smoke / "metrics").is_dir() else []
    if committed:
        (repo / METRICS).mkdir(parents=True)
        for p in committed:
            shutil.copy2(p, repo / METRICS / p.name)
    else:
        notes.append(f"no committed smoke metrics in `{SMOKE}/metrics/`: run `make smoke` and commit them")
    _git(repo, "init", "-q")
    link_venv(repo)
    _git(repo, "add", "-A")
    _git(repo, "commit", "-q", "--no-verify", "-m", "committed smoke baseline")
    return notes


def run_smoke(repo: Path, log: Path) -> float:
    """compose profile=smoke + dvc repro in ``repo``; returns wall seconds. Raises on failure."""
    start = time.perf_counter()
    with open(log, "w") as fh:
        for cmd in ([sys.executable, "-m", "pipeline.tools.compose", "profile=smoke"], [str(BIN / "dvc"), "repro"]):
            fh.write(f"$ {' '.join(cmd)}\n")
            fh.flush()
            res = subprocess.run(cmd, cwd=repo, env=_env(repo), stdout=fh, stderr=subprocess.STDOUT, text=True)
            if res.returncode != 0:
                fh.flush()
                tail = log.read_text()[-4000:]
                raise RuntimeError(f"`{' '.join(cmd[-2:])}` failed with exit code {res.returncode} "
                                   f"(log {log}):\n{tail}")
    return time.perf_counter() - start


def keep_run(repo: Path, dest: Path, seconds: float) -> None:
    """Copy a prepared and reproduced smoke copy to ``dest`` for ``check --run`` (the tests' run, for CI).

    ``<dest>.json`` is written last: once it exists the copy is complete (``.ci/run`` starts the check then).
    """
    shutil.rmtree(dest, ignore_errors=True)
    shutil.copytree(repo, dest, symlinks=True)
    (dest.parent / f"{dest.name}.json").write_text(json.dumps({"seconds": round(seconds, 1)}) + "\n")


def dvc(repo: Path, *args: str) -> str:
    res = subprocess.run([str(BIN / "dvc"), *args], cwd=repo, env=_env(repo), capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"`dvc {' '.join(args)}` failed ({res.returncode}):\n{res.stderr}")
    return res.stdout
