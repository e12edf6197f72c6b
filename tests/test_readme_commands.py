"""The ``.venv/bin/...`` commands of the docs work as written, from a shell whose PATH lacks ``.venv/bin``.

The pages are ``docs/**/*.md`` and ``README.md``; ``tests/test_docs.py`` checks that every code block of
them is of a kind some test covers, and which.

Item 7 of issue 10: ``.venv/bin/dvc repro`` failed without an activated environment (``python: not
found`` or ``ModuleNotFoundError: omegaconf``), because the stage commands in ``dvc.yaml`` ran the
``python`` of the caller's PATH. Every command here runs with ``PATH=/usr/bin:/bin`` and a minimal
environment (no VIRTUAL_ENV, no PYTHONPATH), from the repository root, as the pages write it.

Cheap commands run: the config-error examples (their output is compared with the page's), the
``--validate`` check and ``--help`` of the other stages the pages name. Expensive ones (training,
sweeps, the whole pipeline) are only checked for an executable and a module that exist; the pages'
single-stage ``dvc repro`` runs in a copy in ``tests/smoke/test_dvc_single_stage.py``, and the whole
smoke pipeline, also with ``.venv/bin`` off PATH, in ``tests/smoke/test_dvc_deps.py`` (``make test-smoke``).
"""

from __future__ import annotations

import os
import re
import shlex
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from conftest import ROOT
from conftest import run_shell as run

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
VENV_COMMAND = re.compile(r"\.venv/bin/[A-Za-z0-9_-]+")  # an executable of the environment, named
STARTS_WITH_ONE = re.compile(r"\.venv/bin/[A-Za-z0-9_-]+(\s|$)")  # a command (not prose like `.venv/bin/...`)
PLACEHOLDER = re.compile(r"\s*\[[A-Z_]+\]")  # usage notation such as `--validate [FILE]`


def readme_commands(text: str) -> list[dict]:
    """Every command of ``text`` that starts with ``.venv/bin/``, as written.

    Found in inline code (`` `...` ``), in indented code blocks and lines of fenced blocks that start
    with it (``\\`` continuations joined), and after a ``$ `` prompt in fenced blocks; ``a && b`` gives
    two commands. Each is a dict with ``cmd`` and, for a ``$ `` line, ``output``: the lines the page
    shows up to the next prompt.
    """
    found = []
    for span in re.findall(r"`([^`\n]+)`", text):
        for part in span.split("&&"):
            if STARTS_WITH_ONE.match(part.strip()):
                found.append({"cmd": part.strip()})
    lines = text.splitlines()
    fenced = False
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            fenced = not fenced
        elif fenced and line.startswith("$ .venv/bin/"):
            output = []
            while i + 1 < len(lines) and not lines[i + 1].startswith(("$ ", "```")):
                i += 1
                output.append(lines[i])
            found.append({"cmd": line[2:].strip(), "output": output})
        elif line.startswith(".venv/bin/") if fenced else line.startswith("    .venv/bin/"):
            cmd = line.strip()
            while cmd.endswith("\\") and i + 1 < len(lines):
                i += 1
                cmd = cmd[:-1].rstrip() + " " + lines[i].strip()
            found.append({"cmd": cmd})
        i += 1
    for entry in found:
        entry["cmd"] = PLACEHOLDER.sub("", entry["cmd"])
    return found


def pages_text() -> str:
    """Every page, one after the other."""
    return "\n".join(page.read_text() for page in PAGES)


COMMANDS = [c for page in PAGES for c in readme_commands(page.read_text())]


def run_all(cmds: list[str], cwd: Path = ROOT) -> dict:
    """Several independent commands, two at a time (one per core)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(cmds, pool.map(lambda c: run(c, cwd), cmds)))


def test_the_readme_commands_are_found():
    """The extraction sees the pages' commands (so the tests below check them, not an empty list)."""
    cmds = [c["cmd"] for c in COMMANDS]
    for expected in (".venv/bin/dvc repro render@cartpole", ".venv/bin/dvc repro",
                     ".venv/bin/python -m pipeline.tools.compose profile=smoke",
                     ".venv/bin/python -m pipeline.tools.compose --validate",
                     ".venv/bin/python -m pipeline.stages.train learner.alpha=abc",
                     ".venv/bin/python -m pipeline.tools.aggregate multirun/studies/regulariser --name regulariser "
                     "--out outputs/sweeps",
                     ".venv/bin/python -m pipeline.tools.study multirun/studies --out reports/studies --studies sigma"):
        assert expected in cmds, f"{expected!r} not found among the pages' commands: {cmds}"
    # every `.venv/bin/...` the pages mention is one of them
    mentioned = set(VENV_COMMAND.findall(pages_text()))
    assert mentioned <= {shlex.split(c)[0] for c in cmds}


@pytest.mark.parametrize("cmd", sorted({c["cmd"] for c in COMMANDS}))
def test_executable_and_module_exist(cmd):
    argv = shlex.split(cmd)
    exe = ROOT / argv[0]
    assert exe.is_file() and os.access(exe, os.X_OK), f"{argv[0]} is not an executable (`make setup`?)"
    if argv[1:2] == ["-m"]:
        module = argv[2]
        assert (ROOT / (module.replace(".", "/") + ".py")).is_file(), f"no module {module} in the repository"


@pytest.mark.slow
def test_config_error_examples_print_what_the_readme_shows():
    """The pages' ``$ .venv/bin/python -m pipeline.stages.train ...`` examples: exit status 2, its line on stderr."""
    examples = [c for c in COMMANDS if "output" in c]
    assert len(examples) >= 3, examples
    results = run_all([c["cmd"] for c in examples])
    for example in examples:
        res = results[example["cmd"]]
        assert res.returncode == 2, f"{example['cmd']}: exit {res.returncode}\n{res.stderr[-2000:]}"
        assert res.stderr.strip().splitlines() == example["output"], example["cmd"]


@pytest.mark.slow
def test_cheap_commands_run():
    """``compose --validate`` runs as written; the stages the pages run by hand answer ``--help``."""
    modules = sorted({shlex.split(c["cmd"])[2] for c in COMMANDS if " -m pipeline." in c["cmd"]})
    assert {"pipeline.tools.compose", "pipeline.stages.train", "pipeline.stages.render",
            "pipeline.tools.aggregate"} <= set(modules)
    # pipeline.stages.train runs in the error examples above; every other module answers --help
    cmds = [".venv/bin/python -m pipeline.tools.compose --validate"]
    cmds += [f".venv/bin/python -m {m} --help" for m in modules
             if m not in ("pipeline.tools.compose", "pipeline.stages.train")]
    for cmd, res in run_all(cmds).items():
        assert res.returncode == 0, f"{cmd}: exit {res.returncode}\n{res.stderr[-2000:]}"
        assert "Traceback" not in res.stderr, f"{cmd}:\n{res.stderr[-2000:]}"
