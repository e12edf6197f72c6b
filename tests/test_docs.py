"""The documentation site: it builds strictly, and every code block its pages show is checked.

The pages are ``docs/**/*.md`` and ``README.md``. Each fenced block is of a known kind and some test
covers it; a block of any other kind fails here:

- ``python``: run as it stands, in a fresh interpreter from the repository root;
- ``bash`` / ``sh``: every command is valid (a ``make`` target of the Makefile, a ``.venv/bin``
  command that ``tests/test_readme_commands.py`` checks and partly runs, a ``dvc`` subcommand that
  exists with ``-S`` keys of ``params.yaml``; config groups and options that exist in ``conf/``; the
  overrides of a training sweep or a ``dvc exp run`` compose, ``python -m pipeline.tools.compose`` dry);
- ``console``: ``$`` lines that ``tests/test_readme_commands.py`` runs, comparing their output;
- ``yaml``: the file that the text names just before the block, character for character;
- ``text``: the output of ``examples/own_plant.py`` (``tests/test_library_example.py``) or the data
  flow diagram, whose stages must be stages of ``dvc.yaml``.

Also: the generated configuration reference names every key of ``params.yaml`` with its value, every
page is in the navigation, and ``README.md`` stays short with its headline equal to the report's.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, run_in_process

DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = [README, *sorted(DOCS.rglob("*.md"))]
KINDS = {"python", "bash", "sh", "console", "yaml", "text"}
FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```[ \t]*$", flags=re.MULTILINE | re.DOTALL)


def blocks(page: Path) -> list[dict]:
    """The fenced code blocks of a page: ``kind``, ``body``, ``line``, ``before`` (the page's text before)."""
    text = page.read_text()
    return [{"page": page, "kind": m.group(1), "body": m.group(2), "line": text[:m.start()].count("\n") + 1,
             "before": text[:m.start()]} for m in FENCE.finditer(text)]


BLOCKS = [b for page in PAGES for b in blocks(page)]


def block_id(block: dict) -> str:
    return f"{block['page'].relative_to(ROOT)}:{block['line']}"


def of_kind(*kinds: str) -> list[dict]:
    return [b for b in BLOCKS if b["kind"] in kinds]


def load_module(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


# --- every block is of a known kind -----------------------------------------------------------

def test_the_pages_have_code_blocks():
    kinds = {b["kind"] for b in BLOCKS}
    assert {"python", "bash", "console", "yaml", "text"} <= kinds, kinds


@pytest.mark.parametrize("block", BLOCKS, ids=block_id)
def test_every_block_is_of_a_kind_a_test_covers(block):
    assert block["kind"] in KINDS, (f"{block_id(block)}: a ```{block['kind'] or '(no language)'} block; no test "
                                    f"covers that kind (known: {', '.join(sorted(KINDS))})")


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_indented_code_blocks(page):
    """Code is fenced, so that its kind is known: no line indented by 4 spaces after a blank line."""
    fenced, previous = False, ""
    for number, line in enumerate(page.read_text().splitlines(), 1):
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and previous == "" and line.startswith("    "):
            pytest.fail(f"{page.relative_to(ROOT)}:{number}: an indented code block; fence it with its kind")
        previous = line


# --- python: run --------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("block", of_kind("python"), ids=block_id)
def test_python_blocks_run(block):
    res = subprocess.run([sys.executable, "-c", block["body"]], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, f"{block_id(block)} exited {res.returncode}:\n{res.stderr[-3000:]}"


# --- bash / sh: valid commands ------------------------------------------------------------------

def make_targets() -> set[str]:
    return set(re.findall(r"^([A-Za-z][\w-]*)\s*:(?!=)", (ROOT / "Makefile").read_text(), flags=re.MULTILINE))


def params_keys() -> set[str]:
    def walk(node, prefix):
        if isinstance(node, dict) and node:
            for key, value in node.items():
                yield from walk(value, f"{prefix}{key}.")
        yield prefix.rstrip(".")
    return set(walk(yaml.safe_load((ROOT / "params.yaml").read_text()), "")) - {""}


def shell_commands(body: str) -> list[str]:
    """The commands of a shell block: continuations joined, comments and blank lines dropped."""
    commands, current = [], ""
    for line in body.splitlines():
        line = current + line.strip()
        current = ""
        if line.endswith("\\"):
            current = line[:-1].rstrip() + " "
            continue
        line = re.sub(r"(^|\s)#.*$", "", line).strip()
        if line:
            commands += [part.strip() for part in line.split("&&")]
    return commands


def check_groups(argv: list[str], where: str) -> None:
    """``+sweep=<name>``, ``hydra/launcher=<name>``, ``+arm=<name>`` and ``profile=<name>`` name files of conf/."""
    for arg in argv:
        m = re.fullmatch(r"\+?(sweep|arm|profile|hydra/launcher)=([\w.-]+)", arg)
        if m and "<" not in arg:
            assert (ROOT / "conf" / m.group(1) / f"{m.group(2)}.yaml").is_file(), f"{where}: {arg} names no conf/ file"


SHELL_BLOCKS = of_kind("bash", "sh")


def test_shell_blocks_are_found():
    assert any("make repro" in b["body"] for b in SHELL_BLOCKS)
    assert any("dvc exp run" in b["body"] for b in SHELL_BLOCKS)


@pytest.mark.parametrize("block", SHELL_BLOCKS, ids=block_id)
def test_shell_blocks_are_valid(block):
    import test_readme_commands

    checked = {c["cmd"] for c in test_readme_commands.COMMANDS}
    targets, keys = make_targets(), params_keys()
    where = block_id(block)
    commands = shell_commands(block["body"])
    assert commands, f"{where}: an empty shell block"
    for cmd in commands:
        argv = shlex.split(cmd)
        if argv[0] == "make":
            wanted = [a for a in argv[1:] if "=" not in a]
            assert wanted and set(wanted) <= targets, f"{where}: `{cmd}`: no such make target (have {sorted(targets)})"
        elif argv[0].startswith(".venv/bin/"):
            assert cmd in checked, f"{where}: `{cmd}` is not among tests/test_readme_commands.py's commands"
        elif argv[0] == "dvc":
            assert (ROOT / ".venv/bin/dvc").is_file()
            for flag, value in zip(argv, argv[1:]):
                if flag == "-S":
                    key = value.split("=", 1)[0]
                    assert key in keys, f"{where}: `-S {value}`: {key} is not a key of params.yaml"
        elif argv[:2] == ["python", "-m"]:
            assert (ROOT / (argv[2].replace(".", "/") + ".py")).is_file(), f"{where}: no module {argv[2]}"
        else:
            pytest.fail(f"{where}: `{cmd}` is a command no test checks (make, .venv/bin/..., dvc, python -m)")
        check_groups(argv, where)


def hydra_overrides(argv: list[str]) -> list[str] | None:
    """The config overrides of a training or ``dvc exp run`` command (a sweep list: its first value), or None."""
    if argv[:3] == [".venv/bin/python", "-m", "pipeline.stages.train"]:
        args = [a for a in argv[3:] if a != "-m"]
    elif argv[:3] == ["dvc", "exp", "run"]:
        args = [value for flag, value in zip(argv, argv[1:]) if flag == "-S"]
    else:
        return None
    keep = [a for a in args if "=" in a and not a.split("=", 1)[0].lstrip("+").startswith("hydra")]
    return [a.split("=", 1)[0] + "=" + a.split("=", 1)[1].split(",")[0] for a in keep]


@pytest.mark.slow
def test_shell_overrides_compose(tmp_path):
    """The overrides of every training and ``dvc exp run`` command of a shell block compose (dry, no run)."""
    runs = []
    for block in SHELL_BLOCKS:
        for cmd in shell_commands(block["body"]):
            overrides = hydra_overrides(shlex.split(cmd))
            if overrides is not None:
                runs.append((block_id(block), cmd, overrides))
    assert len(runs) >= 2, runs
    for number, (where, cmd, overrides) in enumerate(runs):
        res = run_in_process(["-m", "pipeline.tools.compose", *overrides, "--output", str(tmp_path / f"{number}.yaml")])
        assert res.returncode == 0, f"{where}: `{cmd}`: the overrides {overrides} do not compose:\n{res.stderr[-2000:]}"


@pytest.mark.slow
def test_dvc_subcommands_exist():
    """Every ``dvc <subcommand>`` the pages show answers ``--help`` (the subcommand exists)."""
    subcommands = set()
    for block in SHELL_BLOCKS:
        for cmd in shell_commands(block["body"]):
            argv = shlex.split(cmd)
            if argv[0] == "dvc":
                subcommands.add(tuple(a for a in argv[1:3] if not a.startswith("-")))
    assert subcommands
    for sub in sorted(subcommands):
        res = subprocess.run([str(ROOT / ".venv/bin/dvc"), *sub, "--help"], cwd=ROOT, capture_output=True, text=True,
                             timeout=120, env=dict(os.environ, DVC_NO_ANALYTICS="1"))
        assert res.returncode == 0, f"dvc {' '.join(sub)}: {res.stderr[-1000:]}"


# --- console: run by test_readme_commands ------------------------------------------------------

@pytest.mark.parametrize("block", of_kind("console"), ids=block_id)
def test_console_blocks_are_run_by_the_command_tests(block):
    import test_readme_commands

    with_output = {c["cmd"]: c["output"] for c in test_readme_commands.COMMANDS if "output" in c}
    prompts = [line[2:].strip() for line in block["body"].splitlines() if line.startswith("$ ")]
    assert prompts, f"{block_id(block)}: a console block without a `$ ` prompt"
    for cmd in prompts:
        assert cmd in with_output, f"{block_id(block)}: `{cmd}` is not run by tests/test_readme_commands.py"


# --- yaml: the file it shows -------------------------------------------------------------------

@pytest.mark.parametrize("block", of_kind("yaml"), ids=block_id)
def test_yaml_blocks_are_the_files_they_show(block):
    named = re.findall(r"`((?:conf|\.dvc|\.github)/[^`\s]+\.ya?ml)`", block["before"])
    assert named, f"{block_id(block)}: the text before a ```yaml block must name the file it shows"
    path = ROOT / named[-1]
    assert block["body"] == path.read_text(), f"{block_id(block)} differs from {named[-1]}"


# --- text: the example's output, the data flow -------------------------------------------------

def data_flow_stages(body: str) -> list[str]:
    return [line.split("-->")[0].split()[0] for line in body.splitlines()
            if "-->" in line and not line.startswith(("conf/", "every stage"))]


@pytest.mark.parametrize("block", of_kind("text"), ids=block_id)
def test_text_blocks_are_checked(block):
    example = load_module("test_library_example_for_docs", ROOT / "tests" / "test_library_example.py")
    if block["body"].splitlines() == example.EXPECTED_OUTPUT:
        assert block["page"] == example.PAGE, "the example's output is checked on docs/library.md only"
        return
    stages = data_flow_stages(block["body"])
    assert stages, f"{block_id(block)}: a ```text block that is neither the example's output nor the data flow"
    pipeline = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    dvc = pipeline["stages"]
    variables = {k: v for entry in pipeline.get("vars", []) if isinstance(entry, dict) for k, v in entry.items()}
    for stage in stages:
        name, _, item = stage.partition("@")
        assert name in dvc, f"{block_id(block)}: the data flow names {stage}, which is no stage of dvc.yaml"
        assert bool(item) == ("foreach" in dvc[name]), f"{block_id(block)}: {stage} and dvc.yaml's {name} disagree"
        foreach = dvc[name].get("foreach")
        if isinstance(foreach, str) and foreach.strip("${}") in variables:  # foreach: ${var} of dvc.yaml's vars
            foreach = variables[foreach.strip("${}")]
        if item and isinstance(foreach, (list, dict)) and not item.startswith("<"):
            assert item in foreach, f"{block_id(block)}: {stage}: {item} is not an item of {name}'s foreach"


# --- the configuration reference ---------------------------------------------------------------

def reference_keys(markdown: str) -> dict[str, str]:
    """Full key -> value cell of the generated tables (header ``| key | type | <instances> | meaning |``)."""
    found: dict[str, str] = {}
    prefixes = None
    for line in markdown.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]] if line.startswith("|") else None
        if not cells:
            prefixes = None
            continue
        if cells[:2] == ["key", "type"]:
            prefixes = [c.strip("`") if c != "value" else "" for c in cells[2:-1]]
            continue
        if prefixes is None or set(cells[0]) <= {"-"}:
            continue
        rel = cells[0].strip("`")
        for prefix, value in zip(prefixes, cells[2:-1]):
            if value not in ("", "—"):
                found[f"{prefix}.{rel}" if prefix else rel] = value
    return found


@pytest.mark.slow
def test_the_configuration_reference_names_every_key_with_its_value():
    hook = load_module("config_reference", DOCS / "hooks" / "config_reference.py")
    found = reference_keys(hook.reference())
    params = yaml.safe_load((ROOT / "params.yaml").read_text())

    def leaves(node, prefix=""):
        if isinstance(node, dict) and node:
            for key, value in node.items():
                yield from leaves(value, f"{prefix}{key}.")
        else:
            yield prefix.rstrip("."), node

    expected = dict(leaves(params))
    assert len(expected) > 400
    missing = sorted(set(expected) - set(found))
    assert not missing, f"keys of params.yaml missing from the configuration reference: {missing}"
    extra = sorted(set(found) - set(expected))
    assert not extra, f"the configuration reference names keys params.yaml does not have: {extra}"
    for key, value in expected.items():
        assert found[key] == hook.value_text(value), f"{key}: the page shows {found[key]}, params.yaml {value!r}"


def test_the_configuration_page_has_the_marker():
    assert "<!-- generated: configuration reference -->" in (DOCS / "configuration.md").read_text()


# --- the site ------------------------------------------------------------------------------------

def nav_pages(node) -> set[str]:
    if isinstance(node, str):
        return {node}
    if isinstance(node, list):
        return set().union(*(nav_pages(n) for n in node))
    if isinstance(node, dict):
        return set().union(*(nav_pages(n) for n in node.values()))
    return set()


def test_every_page_is_in_the_navigation():
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    assert pages <= nav_pages(config["nav"]), sorted(pages - nav_pages(config["nav"]))
    assert config["theme"]["font"] is False, "no Google Fonts: the site must build and read offline"


@pytest.mark.slow
def test_mkdocs_builds_strictly(tmp_path):
    site = tmp_path / "site"
    res = subprocess.run([str(ROOT / ".venv/bin/mkdocs"), "build", "--strict", "--site-dir", str(site)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600, env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))
    assert res.returncode == 0, res.stderr[-5000:]
    assert "WARNING" not in res.stderr, res.stderr[-5000:]
    config = (site / "configuration.html").read_text()
    assert "cartpole.learners.reg" in config and "<table>" in config
    assert (site / "reports" / "figures" / "fig3.png").is_file()
    assert (site / "reports" / "media" / "cartpole_reg.gif").is_file()
    assert (site / "reports" / "media" / "cartpole_reg.mp4").is_file()  # the report links the MP4s
    assert 'src="reports/figures/fig3.png"' in (site / "index.html").read_text()
    assert "doc-heading" in (site / "api" / "learn.html").read_text(), "the API pages are empty"
    for page in site.rglob("*.html"):
        assert "fonts.googleapis" not in page.read_text(), f"{page} loads Google Fonts"


# --- README ------------------------------------------------------------------------------------

def table_rows(text: str) -> dict[str, list[str]]:
    rows = {}
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("| quantity"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            rows[cells[0]] = cells
    return rows


def test_the_readme_is_short():
    lines = README.read_text().splitlines()
    assert len(lines) <= 150, f"README.md has {len(lines)} lines; at most 150 (the rest belongs in docs/)"


def test_the_readme_headline_is_the_reports():
    readme = README.read_text()
    head = readme[readme.index("## Results"):]
    head = head[:head.index("\n## ", 1)]
    ours = table_rows(head)
    assert len(ours) >= 4, ours
    report = table_rows((ROOT / "reports" / "REPORT.md").read_text())
    for quantity, cells in ours.items():
        assert quantity in report, f"README's headline row {quantity!r} is not a row of reports/REPORT.md"
        assert cells == report[quantity][:len(cells)], \
            f"{quantity}: README {cells[1:]} != REPORT.md {report[quantity][1:len(cells)]}"


def test_the_readme_links_and_images_exist():
    for target in re.findall(r"\]\(([^)#\s]+)", README.read_text()):
        if "://" not in target:
            assert (ROOT / target).exists(), f"README.md links {target}, which does not exist"
    assert "(reports/figures/fig3.png)" in README.read_text()
    assert re.search(r"\(reports/media/[\w-]+\.gif\)", README.read_text())
