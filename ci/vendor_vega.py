#!/usr/bin/env python3
"""Vendor the Vega builds that ``dvc plots show`` needs, so that its page renders offline.

Usage::

    python ci/vendor_vega.py [--registry URL]   # fetch the pinned tarballs, verify them, rewrite the files
    python ci/vendor_vega.py --check            # offline: do the committed files match the pins?

DVC 3 writes ``dvc plots show`` into ``<out>/index.html`` from an HTML template whose
``<head>`` normally gets ``{scripts}``: three ``<script src>`` tags that load vega, vega-lite
and vega-embed from a CDN, so without internet the page is blank. ``.dvc/config`` sets
``plots.html_template = plots/page.html`` (relative to ``.dvc/``); that page has no
``{scripts}`` placeholder (DVC's CDN tags are dropped) and carries the three minified browser
builds inline instead. Inline, not ``<script src="...">`` beside it: DVC writes the page to
``<cwd>/<out>/index.html``, where ``<out>`` is ``dvc_plots`` under whatever directory DVC was run
from or any ``--out``, and copies nothing next to it, so no relative path from the page to the
repository holds.

Written (all under ``.dvc/plots/``, next to the project's DVC plot templates):

* ``page.html`` -- the template: each build verbatim inside its own ``<script data-vendored=...>``,
  preceded by its licence as an HTML comment; ``{refresh_tag}`` and ``{plot_divs}`` for DVC.
* ``vendor/LICENSE-<package>`` -- each package's ``LICENSE`` as its tarball ships it.
* ``vendor/vendor.json`` -- name, version, integrity and the SHA-256 of the inlined build and of
  the licence, which ``--check`` (and ``tests/test_dvc_plots.py``) compare with the page.

Each tarball is checked three ways before anything is written: the pinned ``integrity`` below
equals the registry's ``dist.integrity`` for that version, and equals the SHA-512 of the bytes
downloaded. To move to another version, change it in ``PINS``, run the script: it stops and
prints the registry's integrity for the new version; review it, put it in ``PINS``, run again.

The registry is the one npm is configured with (``--registry``, else ``$npm_config_registry``,
else ``npm config get registry``); only the standard library is used.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import urllib.request
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PLOTS_DIR = ROOT / ".dvc" / "plots"
PAGE = PLOTS_DIR / "page.html"
VENDOR_DIR = PLOTS_DIR / "vendor"
MANIFEST = VENDOR_DIR / "vendor.json"


@dataclass(frozen=True)
class Pin:
    """One npm package: its version, the tarball's SRI integrity, and the browser build to inline."""

    name: str
    version: str
    integrity: str
    build: str  # path inside the tarball's package/ folder


# Vega 6 / Vega-Lite 6 / vega-embed 7: the current releases, each of whose tarballs ships its LICENSE
# (vega 5.33.1's, the last of the 5 line, has none). DVC's plot templates declare Vega-Lite v5
# ($schema); Vega-Lite 6 compiles them to the same specs (checked on this project's three plots),
# vega-embed only logs a version note to the browser console.
PINS = (
    Pin("vega", "6.4.0",
        "sha512-rHXCq2LpEWCLMjXBEj7hocY9G0/i5TGYRayGGSj06VTF4+l2IG2Z7oeZKCjWbUh/7hTE/mVhbaOPB72wCElh6g==",
        "build/vega.min.js"),
    Pin("vega-lite", "6.5.0",
        "sha512-fMXF6s0MrIg0UTWnLIfeFtgSLzVhyzSKobzGrh5rhS+mL6FOYFG3m7ouJ4U23gj65EK+gl9FIIT5w7wLNaAzkA==",
        "build/vega-lite.min.js"),
    Pin("vega-embed", "7.3.0",
        "sha512-wQ8s5GaSzqoKgmRfbRolgBrjE2CP7ZKHXqH7NijxMqPjpdWxSs4Dn8tvp9g0giQvh2cK+3p56sxjWWM0wNngGw==",
        "build/vega-embed.min.js"),
)

# What DVC replaces in the template (dvc_render.html.HTML.embed, plain str.replace): none of it
# may occur inside a build, and {scripts} must not occur at all (it would bring the CDN tags back).
DVC_PLACEHOLDERS = ("{plot_divs}", "{scripts}", "{refresh_tag}")

PAGE_HEAD = """<!DOCTYPE html>
<!-- The page of `dvc plots show` (.dvc/config: plots.html_template). Written by ci/vendor_vega.py:
     edit that script, not this file. It has no placeholder for DVC's scripts, so DVC's CDN script tags are left out;
     vega, vega-lite and vega-embed are inlined below, verbatim from their npm tarballs. -->
<html lang="en">
<head>
<meta charset="utf-8">
{refresh_tag}
<title>DVC plots</title>
<style>
  body { font-family: sans-serif; margin: 16px; display: flex; flex-wrap: wrap; gap: 24px; align-items: flex-start; }
  table { border-spacing: 15px; }
</style>
"""

PAGE_TAIL = """</head>
<body>
{plot_divs}
</body>
</html>
"""

SCRIPT = re.compile(r'<script data-vendored="([^"]+)">\n(.*?)\n</script>', re.DOTALL)


def sri_sha512(data: bytes) -> str:
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode("ascii")


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def registry_url(cli_value: str | None) -> str:
    """The npm registry to use: ``--registry``, ``$npm_config_registry``, or npm's own setting."""
    url = cli_value or os.environ.get("npm_config_registry") or os.environ.get("NPM_CONFIG_REGISTRY")
    if not url and shutil.which("npm"):
        url = subprocess.run(["npm", "config", "get", "registry"], capture_output=True, text=True,
                             check=True).stdout.strip()
    if not url:
        raise SystemExit("no npm registry: pass --registry URL or set npm_config_registry "
                         "(npm is not installed to ask)")
    return url.rstrip("/") + "/"


def get(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=60) as response:
        return response.read()


def fetch(pin: Pin, registry: str) -> bytes:
    """The tarball of ``pin``, after its integrity is checked against the pin and the registry."""
    meta = json.loads(get(f"{registry}{pin.name}/{pin.version}"))
    listed = meta["dist"]["integrity"]
    if listed != pin.integrity:
        raise SystemExit(f"{pin.name}@{pin.version}: the registry lists integrity {listed}, the pin says "
                         f"{pin.integrity}; if the version was changed on purpose, review and pin {listed}")
    tarball = get(meta["dist"]["tarball"])
    actual = sri_sha512(tarball)
    if actual != pin.integrity:
        raise SystemExit(f"{pin.name}@{pin.version}: the downloaded tarball has {actual}, expected {pin.integrity}")
    return tarball


def members(pin: Pin, tarball: bytes) -> tuple[str, str]:
    """(build, licence) of ``pin`` read from its tarball, as text; the build checked for inlining."""
    with tarfile.open(fileobj=io.BytesIO(tarball), mode="r:gz") as tar:
        def read(name: str) -> str:
            try:
                return tar.extractfile(f"package/{name}").read().decode("utf-8")
            except KeyError:
                raise SystemExit(f"{pin.name}@{pin.version}: no package/{name} in its tarball") from None

        build, licence = read(pin.build), read("LICENSE")
    if "</script" in build.lower():
        raise SystemExit(f"{pin.name}@{pin.version}: {pin.build} contains '</script', cannot be inlined")
    for placeholder in DVC_PLACEHOLDERS:
        if placeholder in build:
            raise SystemExit(f"{pin.name}@{pin.version}: {pin.build} contains DVC's placeholder {placeholder}")
    if "--" in licence:
        raise SystemExit(f"{pin.name}@{pin.version}: its LICENSE contains '--', cannot go in an HTML comment")
    return build, licence


def page(parts: list[tuple[Pin, str, str]]) -> str:
    """The HTML template: head, each licence and build, body with DVC's ``{plot_divs}``."""
    html = PAGE_HEAD
    for pin, build, licence in parts:
        html += (f"<!-- {pin.name} {pin.version} ({pin.build}), vendor/LICENSE-{pin.name}:\n{licence.rstrip()}\n-->\n"
                 f'<script data-vendored="{pin.name}@{pin.version} {pin.build}">\n{build}\n</script>\n')
    return html + PAGE_TAIL


def write(registry: str) -> None:
    parts = []
    for pin in PINS:
        build, licence = members(pin, fetch(pin, registry))
        parts.append((pin, build, licence))
        print(f"{pin.name}@{pin.version}: {pin.build} {len(build.encode()):,} bytes, integrity ok")
    VENDOR_DIR.mkdir(parents=True, exist_ok=True)
    PAGE.write_text(page(parts), encoding="utf-8")
    manifest = []
    for pin, build, licence in parts:
        (VENDOR_DIR / f"LICENSE-{pin.name}").write_text(licence, encoding="utf-8")
        manifest.append({"name": pin.name, "version": pin.version, "integrity": pin.integrity,
                         "build": pin.build, "build_sha256": sha256(build),
                         "license_file": f"LICENSE-{pin.name}", "license_sha256": sha256(licence)})
    MANIFEST.write_text(json.dumps({"written_by": "ci/vendor_vega.py", "packages": manifest}, indent=2) + "\n",
                        encoding="utf-8")
    print(f"wrote {PAGE.relative_to(ROOT)} ({PAGE.stat().st_size:,} bytes) and {VENDOR_DIR.relative_to(ROOT)}/")


def check(plots_dir: Path = PLOTS_DIR) -> list[str]:
    """What is wrong with the vendored files under ``plots_dir`` (empty when they match ``PINS``)."""
    page_path, vendor_dir = plots_dir / "page.html", plots_dir / "vendor"
    try:
        html = page_path.read_text(encoding="utf-8")
        manifest = {p["name"]: p for p in json.loads((vendor_dir / "vendor.json").read_text())["packages"]}
    except FileNotFoundError as error:
        return [f"missing {error.filename}: run ci/vendor_vega.py"]
    problems = []
    if html.count("{plot_divs}") != 1:
        problems.append(f"{page_path.name} must hold {{plot_divs}} exactly once")
    if "{scripts}" in html:
        problems.append(f"{page_path.name} holds {{scripts}}: DVC would add its CDN script tags")
    inlined = {label: body for label, body in SCRIPT.findall(html)}
    expected = {f"{pin.name}@{pin.version} {pin.build}": pin for pin in PINS}
    if set(inlined) != set(expected):
        problems.append(f"{page_path.name} inlines {sorted(inlined)}, the pins are {sorted(expected)}")
    for label, pin in expected.items():
        entry = manifest.get(pin.name, {})
        if (entry.get("version"), entry.get("integrity")) != (pin.version, pin.integrity):
            problems.append(f"vendor.json has {pin.name} {entry.get('version')}, the pin is {pin.version}")
        if label in inlined and sha256(inlined[label]) != entry.get("build_sha256"):
            problems.append(f"the inlined {label} is not the build vendor.json records")
        licence = vendor_dir / f"LICENSE-{pin.name}"
        if not licence.is_file() or sha256(licence.read_text(encoding="utf-8")) != entry.get("license_sha256"):
            problems.append(f"{licence.name} is missing or not the licence vendor.json records")
    return problems


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check the committed files (offline)")
    parser.add_argument("--registry", help="npm registry URL (default: npm's configured registry)")
    args = parser.parse_args(argv)
    if args.check:
        problems = check()
        for problem in problems:
            print(problem, file=sys.stderr)
        return 1 if problems else 0
    write(registry_url(args.registry))
    return 0


if __name__ == "__main__":
    sys.exit(main())
