"""``dvc plots show`` renders offline and gives every curve its own colour (issue "DVC views that read well").

The page came out blank without internet (DVC's page loads vega, vega-lite and vega-embed from a
CDN), and Fig. 3's and Fig. 4's curves, one colour each, could not be told apart. Now
``.dvc/config`` names ``.dvc/plots/page.html`` as the page template, with the three builds inlined
(``ci/vendor_vega.py``), and the plot templates ``.dvc/plots/series.json`` and
``trajectories.json`` colour by series and dash by revision.

In a copy of the working tree (git-initialised and committed, so that ``dvc plots diff HEAD``
has a revision), ``dvc plots show`` and ``dvc plots diff`` write their pages; each page is read as
a browser would parse it: what it loads (no URL at all, remote or relative: nothing is written
beside ``index.html``), the inlined builds (byte for byte those of ``vendor.json``), and each
plot's Vega-Lite spec. The expected series come from ``dvc.yaml`` (the ``y`` columns) and from
the CSV itself (the distinct values of Fig. 4's ``curve`` column), not from the page.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml
from conftest import copy_worktree

from conftest import ROOT

DVC_YAML = yaml.safe_load((ROOT / "dvc.yaml").read_text())
PLOTS = {path: props for entry in DVC_YAML["plots"] for path, props in entry.items()}


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


vendor = _load("ci_vendor_vega", ROOT / "ci" / "vendor_vega.py")


def dvc(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, DVC_NO_ANALYTICS="1")
    res = subprocess.run([sys.executable, "-m", "dvc", *args], cwd=cwd, env=env, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, (f"dvc {' '.join(args)}: exit {res.returncode}\n"
                                 f"{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    return res


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """The tracked and untracked-but-not-ignored files, committed in a new git repository."""
    dest = copy_worktree(tmp_path_factory.mktemp("plots") / "repo")
    git = ["git", "-c", "user.name=test", "-c", "user.email=test@example.invalid", "-c", "commit.gpgsign=false"]
    subprocess.run(["git", "init", "-q"], cwd=dest, check=True)
    subprocess.run(["git", "add", "-A"], cwd=dest, check=True)
    subprocess.run([*git, "commit", "-q", "--no-verify", "-m", "copy"], cwd=dest, check=True)
    return dest


class Page(HTMLParser):
    """What a browser would see in the page: every URL-valued attribute, style text and script."""

    URL_ATTRIBUTES = {"src", "href", "srcset", "data", "poster", "action", "formaction", "background"}

    def __init__(self, html: str):
        super().__init__(convert_charrefs=True)
        self.urls: list[tuple[str, str, str]] = []  # (tag, attribute, value)
        self.styles: list[str] = []
        self.scripts: list[tuple[dict, str]] = []  # (attributes, inline text)
        self._open: tuple[str, dict, list] | None = None
        self.feed(html)
        self.close()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for name, value in attrs.items():
            if name in self.URL_ATTRIBUTES or (tag == "meta" and name == "content"
                                               and attrs.get("http-equiv", "").lower() == "refresh"):
                self.urls.append((tag, name, value or ""))
        if tag in ("script", "style"):
            self._open = (tag, attrs, [])

    def handle_data(self, data):
        if self._open is not None:
            self._open[2].append(data)  # the parser may hand one script's text over in pieces

    def handle_endtag(self, tag):
        if self._open is not None and tag == self._open[0]:
            _, attrs, parts = self._open
            (self.styles.append("".join(parts)) if tag == "style" else self.scripts.append((attrs, "".join(parts))))
            self._open = None


SPEC = re.compile(r"var spec = (.+);\n\s*vegaEmbed\('#([^']+)', spec\);")


def specs_by_title(html: str) -> dict:
    """Each plot's Vega-Lite spec, as DVC writes it into the page (one ``var spec = ...;`` line each)."""
    specs = [json.loads(text) for text, _ in SPEC.findall(html)]
    return {spec["title"]["text"]: spec for spec in specs}


@pytest.fixture(scope="module")
def shown(repo) -> str:
    dvc("plots", "show", "--out", "shown", cwd=repo)
    return (repo / "shown" / "index.html").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def diffed(repo) -> str:
    dvc("plots", "diff", "HEAD", "--out", "diffed", cwd=repo)
    return (repo / "diffed" / "index.html").read_text(encoding="utf-8")


def test_the_vendored_files_match_the_pins():
    """The committed page template inlines exactly the pinned builds, and each licence is beside it."""
    assert vendor.check() == []
    assert (ROOT / ".dvc" / "config").read_text().count("html_template = plots/page.html") == 1


@pytest.mark.slow  # each page is one `dvc` subprocess (about 1.5 s)
@pytest.mark.parametrize("page", ["shown", "diffed"])
def test_the_page_loads_nothing_and_carries_vega_inline(page, request):
    """No src/href/... that fetches anything (only in-page ``#`` links); the three builds are inline, intact."""
    html = request.getfixturevalue(page)
    parsed = Page(html)
    fetched = [(tag, name, value) for tag, name, value in parsed.urls if value and not value.startswith("#")]
    assert fetched == [], f"the page loads {fetched}"
    for style in parsed.styles:
        assert not re.search(r"url\(|@import", style), f"the page's style loads something: {style[:200]}"
    assert all("src" not in attrs for attrs, _ in parsed.scripts)
    # the builds reach the page as vendor.json records them (DVC's placeholder replacement left them alone)
    inlined = {attrs["data-vendored"]: text.removeprefix("\n").removesuffix("\n")
               for attrs, text in parsed.scripts if "data-vendored" in attrs}
    manifest = {p["name"]: p for p in json.loads((ROOT / ".dvc/plots/vendor/vendor.json").read_text())["packages"]}
    assert sorted(inlined) == sorted(f"{p.name}@{p.version} {p.build}" for p in vendor.PINS)
    for pin in vendor.PINS:
        assert vendor.sha256(inlined[f"{pin.name}@{pin.version} {pin.build}"]) == manifest[pin.name]["build_sha256"]
    # and they run before DVC's calls to vegaEmbed
    assert html.index('data-vendored="vega-embed@') < html.index("vegaEmbed('#")


@pytest.mark.slow
def test_every_plot_of_dvc_yaml_is_on_the_page(shown):
    specs = specs_by_title(shown)
    assert sorted(specs) == sorted(props["title"] for props in PLOTS.values())
    for path, props in PLOTS.items():
        spec = specs[props["title"]]
        assert spec["data"]["values"], f"{path}: no data on the page"
        assert shown.count(f'<div id = "{path.replace("/", "_").replace(".", "_")}"') == 1


def colour_fields(spec) -> list[dict]:
    """Every ``color`` encoding anywhere in a (layered) Vega-Lite spec."""
    found = []
    if isinstance(spec, dict):
        encoding = spec.get("encoding")
        if isinstance(encoding, dict) and "color" in encoding:
            found.append(encoding["color"])
        for value in spec.values():
            found += colour_fields(value)
    elif isinstance(spec, list):
        for value in spec:
            found += colour_fields(value)
    return found


def dash_fields(spec) -> set:
    text = json.dumps(spec)
    return {m for m in re.findall(r'"strokeDash": \{"field": "([^"]+)"', text)}


def expected_series(path: str, props: dict) -> set:
    """What should get one colour each: the ``y`` columns, or for a long-format file its ``curve`` values.
    ``path`` is the plot's file, or its id when ``x``/``y`` name the file (``{file: column}``)."""
    y = props["y"]
    if isinstance(y, dict):
        ((path, y),) = y.items()
    if isinstance(y, list):
        return set(y)
    with open(ROOT / path, newline="") as f:
        return {row["curve"] for row in csv.DictReader(f)}


@pytest.mark.slow
@pytest.mark.parametrize("page, revisions", [("shown", {"workspace"}), ("diffed", {"HEAD", "workspace"})])
@pytest.mark.parametrize("path", sorted(PLOTS))
def test_each_series_has_its_own_colour_and_each_revision_its_own_dash(path, page, revisions, request):
    """Fig. 3 (reg_mean, unreg_mean, lqr_anchor), Fig. 4 (demonstration, initial imitation, optimised)
    and Fig. 5 (mean, min, max): the colour encodes the series, by one field whose values on the page
    are those series; the dash encodes the revision, so ``dvc plots diff`` keeps both apart."""
    props = PLOTS[path]
    spec = specs_by_title(request.getfixturevalue(page))[props["title"]]
    series = expected_series(path, props)
    assert len(series) == 3, series  # the figures' three curves (so the check below has something to tell apart)

    colours = colour_fields(spec)
    assert colours, f"{path}: no colour encoding"
    assert all("value" not in c and "condition" not in c for c in colours), colours
    (field,) = {c.get("field") for c in colours}
    assert field not in (None, "rev"), f"{path}: the colour encodes {field!r}, not the series"
    for c in colours:
        colour_range = c.get("scale", {}).get("range")
        assert colour_range is None or len(set(map(str, colour_range))) >= len(series), c
    data = spec["data"]["values"]
    assert {row[field] for row in data} == series

    assert dash_fields(spec) == {"rev"}
    assert {row["rev"] for row in data} == revisions
