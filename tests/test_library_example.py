"""``examples/own_plant.py`` runs and prints what the docs show; the page's copy of it is the file.

The section "Use the library on your own plant" of ``docs/library.md`` shows the example's code and its output. The
output is not an oracle of the library (the estimators are checked against lstsq and finite
differences elsewhere); these tests keep the documentation true: the script runs from a clean
interpreter, prints the lines below, and the page's code block is the script, character for character.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import ROOT

EXAMPLE = ROOT / "examples" / "own_plant.py"
PAGE = ROOT / "docs" / "library.md"
HEADING = "## Use the library on your own plant"

# What the page says the example prints (its ```text block under HEADING).
EXPECTED_OUTPUT = [
    "imitation: rank 5, rms 0.010, stable True",
    "eNAC: |gradient| = 1106, lam = 3.2e-25, rank 5",
    "updated policy: stable True",
]


def page_section() -> str | None:
    """The page's text from HEADING up to the next ``## `` heading, or None if HEADING is absent.

    A missing page is an error (FileNotFoundError), not a skip.
    """
    text = PAGE.read_text()
    lines = text.splitlines()
    if HEADING not in lines:
        return None
    start = lines.index(HEADING) + 1
    end = next((i for i in range(start, len(lines)) if lines[i].startswith("## ")), len(lines))
    return "\n".join(lines[start:end]) + "\n"


def fenced_blocks(section: str, language: str) -> list[str]:
    """The contents of the section's fenced blocks that open with ```language, each ending in a newline."""
    return re.findall(rf"^```{language}\n(.*?)^```$", section, flags=re.DOTALL | re.MULTILINE)


@pytest.mark.slow
def test_the_example_runs_and_prints_what_the_page_shows():
    res = subprocess.run([sys.executable, str(EXAMPLE)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, f"{EXAMPLE.name} exited {res.returncode}:\n{res.stderr[-3000:]}"
    assert res.stdout.splitlines() == EXPECTED_OUTPUT, res.stdout


def test_the_page_shows_the_example_as_it_is():
    section = page_section()
    assert section is not None, f"{PAGE.relative_to(ROOT)} has no heading {HEADING!r}: the example it shows is gone"
    code = fenced_blocks(section, "python")
    assert code, f"no ```python block under {HEADING!r}"
    assert code[0] == EXAMPLE.read_text(), f"the first ```python block under {HEADING!r} differs from {EXAMPLE}"
    output = fenced_blocks(section, "text")
    assert output, f"no ```text block (the example's output) under {HEADING!r}"
    assert output[0].splitlines() == EXPECTED_OUTPUT
