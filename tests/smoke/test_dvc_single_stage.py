"""The pages' single-stage ``.venv/bin/dvc repro <stage>`` runs from a shell whose PATH lacks ``.venv/bin``.

Item 7 of issue 10: ``.venv/bin/dvc repro`` failed without an activated environment, because the stage
commands ran the ``python`` of the caller's PATH. In a temporary copy of the repository: the pages' smoke
composition, every stage command as DVC expands it (each must start with an interpreter that exists), then a
real ``dvc repro`` of one cheap stage. The whole smoke pipeline runs the same way in
``tests/smoke/test_dvc_deps.py``; the pages' other commands are checked in ``tests/test_readme_commands.py``.
"""

from __future__ import annotations

import os
import shlex
import subprocess
from pathlib import Path

from smoke_run import smoke_copy

from conftest import copy_worktree
from conftest import run_shell as run


def copy_of_the_repository(dest: Path) -> Path:
    """The tracked and untracked-but-not-ignored files, a git repository, and ``.venv`` linked in (as the smoke
    check's copy: ci/smoke_copy.py's link_venv)."""
    copy_worktree(dest)
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    smoke_copy.link_venv(dest)
    return dest


def test_dvc_runs_the_stage_commands_without_the_venv_on_path(tmp_path):
    """In a copy: the pages' smoke composition, then the stage commands as DVC expands them, then one stage.

    Every stage command must start with an interpreter that exists (none is looked up on PATH), and
    ``.venv/bin/dvc repro anchor`` -- the pages' single-stage form, on a stage that needs no
    upstream data and takes seconds -- must run and write its output. (``dvc repro --dry render@cartpole``
    cannot stand in for the pages' ``dvc repro render@cartpole``: from nothing, DVC's dry run stops at the
    first stage whose inputs do not exist yet.)
    """
    repo = copy_of_the_repository(tmp_path / "repo")
    compose = run(".venv/bin/python -m pipeline.tools.compose profile=smoke", cwd=repo)
    assert compose.returncode == 0, compose.stderr[-2000:]

    listing = run(".venv/bin/python -c 'from dvc.repo import Repo\n"
                  "for s in Repo(\".\").index.stages: print(s.addressing, s.cmd, sep=\"\\t\")'", cwd=repo)
    assert listing.returncode == 0, listing.stderr[-2000:]
    commands = dict(line.split("\t", 1) for line in listing.stdout.splitlines() if "\t" in line)
    assert {"anchor", "render@cartpole", "train@cartpole-reg", "report"} <= set(commands), commands
    for name, command in commands.items():
        exe = shlex.split(command)[0].replace("$DVC_ROOT", str(repo))
        assert "/" in exe, f"{name} runs {exe!r} from PATH: {command}"
        assert os.access(repo / exe, os.X_OK), f"{name} runs {exe!r}, which does not exist: {command}"

    stage = run(".venv/bin/dvc repro anchor", cwd=repo)
    assert stage.returncode == 0, f"`dvc repro anchor` failed:\n{stage.stdout[-3000:]}\n{stage.stderr[-3000:]}"
    assert (repo / "data" / "cartpole" / "anchor.json").is_file()
