"""mkdocs hook: the figures and clips of ``reports/`` become files of the site.

The pages link them by their path from ``docs/`` (``../reports/figures/fig3.png``), which renders on
GitHub as well; at build time this hook adds every ``reports/figures/*.png``, ``reports/media/*.gif`` (and ``.mp4``)
and ``reports/studies/**/*.png`` as a site file ``reports/...``, the report ``reports/REPORT.md`` and the
studies' tables as pages, and rewrites those links to them, so the site is whole and offline without a
copy or a symlink in ``docs/``.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
PATTERNS = ("reports/figures/*.png", "reports/media/*.gif", "reports/media/*.mp4", "reports/studies/**/*.png",
            "reports/REPORT.md", "reports/studies/*/table.md")
LINK = re.compile(r"\]\((?:\.\./)+(reports/[^)\s]+)\)")


def report_files() -> list[Path]:
    """The image files of ``reports/`` the site carries."""
    return sorted({p for pattern in PATTERNS for p in ROOT.glob(pattern)})


def on_files(files, config):
    for path in report_files():
        uri = path.relative_to(ROOT).as_posix()
        files.append(File.generated(config, uri, abs_src_path=str(path)))
    return files


def on_page_markdown(markdown, page, config, files):
    depth = page.file.src_uri.count("/")
    prefix = "../" * depth
    return LINK.sub(lambda m: f"]({prefix}{m.group(1)})", markdown)
