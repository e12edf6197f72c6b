#!/usr/bin/env python3
"""Params, metrics and figures of two revisions, side by side (``make diff BASE=<rev> [HEAD=<rev>]``).

``python ci/diff.py --base REV [--head REV] [--out DIR] [--all]`` prints markdown --
``dvc params diff --md``, ``dvc metrics diff --md`` and which of ``reports/figures/*.png`` changed --
and writes it to ``DIR/diff.md`` (default ``reports/diff/``, git-ignored) with a self-contained
``DIR/index.html``: the same tables and every figure of both revisions side by side, embedded as
base64 data URIs (no network, no external files). ``--head`` defaults to the working tree; old
files are read with ``git show <rev>:<path>``. ``--all`` also lists unchanged params and metrics.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import html
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
FIGURES = "reports/figures"
WORKSPACE = "workspace"


def git(*args: str, binary: bool = False):
    res = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, check=False, text=not binary)
    if res.returncode != 0:
        err = res.stderr.decode() if binary else res.stderr
        raise RuntimeError(f"git {' '.join(args)}: {err.strip()}")
    return res.stdout


def dvc(*args: str) -> str:
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", DVC_NO_ANALYTICS="1")
    res = subprocess.run([str(BIN / "dvc"), *args], cwd=ROOT, capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise RuntimeError(f"dvc {' '.join(args)} failed ({res.returncode}): {res.stderr.strip()}")
    return res.stdout


def label(rev: str | None) -> str:
    if rev is None:
        return WORKSPACE
    sha = git("rev-parse", "--short", "--verify", f"{rev}^{{commit}}").strip()
    return rev if rev == sha else f"{rev} ({sha})"


def figures(rev: str | None) -> dict[str, bytes]:
    """``{name: png bytes}`` of ``reports/figures/*.png`` at ``rev`` (``None``: the working tree)."""
    if rev is None:
        return {p.name: p.read_bytes() for p in sorted((ROOT / FIGURES).glob("*.png"))}
    names = git("ls-tree", "--name-only", f"{rev}:{FIGURES}") if _has_tree(rev) else ""
    return {n: git("show", f"{rev}:{FIGURES}/{n}", binary=True) for n in names.split() if n.endswith(".png")}


def _has_tree(rev: str) -> bool:
    return subprocess.run(["git", "cat-file", "-e", f"{rev}:{FIGURES}"], cwd=ROOT, capture_output=True).returncode == 0


def figure_status(old: bytes | None, new: bytes | None) -> str:
    if old is None:
        return "added"
    if new is None:
        return "removed"
    return "unchanged" if hashlib.sha256(old).digest() == hashlib.sha256(new).digest() else "changed"


def _short(data: bytes | None) -> str:
    return "-" if data is None else f"{hashlib.sha256(data).hexdigest()[:10]} ({len(data) // 1024} KiB)"


def _value(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return json.dumps(v) if isinstance(v, (list, dict)) else str(v)


def html_table(diff: dict, kind: str, a: str, b: str) -> str:
    rows = [(path, key, e.get("old"), e.get("new"), e.get("diff"))
            for path in sorted(diff) for key, e in sorted(diff[path].items())]
    if not rows:
        return f"<p>No {kind} changed.</p>"
    head = (f"<tr><th>Path</th><th>{kind[:-1].capitalize()}</th><th>{html.escape(a)}</th><th>{html.escape(b)}</th>"
            "<th>Change</th></tr>")
    same = ' class="same"'
    body = "".join(
        f"<tr{same if d == 0 else ''}><td>{html.escape(p)}</td><td>{html.escape(k)}</td>"
        f"<td>{html.escape(_value(o))}</td><td>{html.escape(_value(n))}</td><td>{html.escape(_value(d))}</td></tr>"
        for p, k, o, n, d in rows)
    return f"<table>{head}{body}</table>"


def img(data: bytes | None) -> str:
    if data is None:
        return "<div class=\"missing\">(not in this revision)</div>"
    return f"<img alt=\"\" src=\"data:image/png;base64,{base64.b64encode(data).decode()}\">"


def page(a: str, b: str, params: dict, metrics: dict, figs) -> str:
    fig_html = "".join(
        f"<h3>{html.escape(name)} <span class=\"tag {status}\">{status}</span></h3>"
        f"<div class=\"pair\"><figure><figcaption>{html.escape(a)}</figcaption>{img(old)}</figure>"
        f"<figure><figcaption>{html.escape(b)}</figcaption>{img(new)}</figure></div>"
        for name, old, new, status in figs) or "<p>No figures in either revision.</p>"
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>zpolicy diff: {html.escape(a)} .. {html.escape(b)}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; }}
table {{ border-collapse: collapse; margin-bottom: 1.5em; }}
td, th {{ border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; font-size: 90%; }}
tr.same {{ color: #888; }}
.pair {{ display: flex; gap: 1em; }}
figure {{ flex: 1; margin: 0; }}
figure img {{ width: 100%; border: 1px solid #ddd; }}
.missing {{ padding: 3em; text-align: center; color: #888; border: 1px dashed #ccc; }}
.tag {{ font-size: 70%; padding: 0.1em 0.5em; border-radius: 0.3em; background: #eee; }}
.tag.changed, .tag.added, .tag.removed {{ background: #fdd; }}
</style></head><body>
<h1>{html.escape(a)} &rarr; {html.escape(b)}</h1>
<h2>Params (<code>dvc params diff</code>)</h2>
{html_table(params, "params", a, b)}
<h2>Metrics (<code>dvc metrics diff</code>)</h2>
{html_table(metrics, "metrics", a, b)}
<h2>Figures (<code>{FIGURES}/*.png</code>)</h2>
{fig_html}
</body></html>
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", default="HEAD", help="old revision (default HEAD)")
    parser.add_argument("--head", default=None, help="new revision (default: the working tree)")
    parser.add_argument("--out", type=Path, default=ROOT / "reports" / "diff", help="output directory")
    parser.add_argument("--all", action="store_true", help="list unchanged params and metrics too")
    args = parser.parse_args(argv)
    head = args.head or None
    try:
        a, b = label(args.base), label(head)
        revs = [args.base] + ([head] if head else [])
        extra = ["--all"] if args.all else []
        params_md = dvc("params", "diff", *revs, "--md", *extra)
        metrics_md = dvc("metrics", "diff", *revs, "--md", *extra)
        params = json.loads(dvc("params", "diff", *revs, "--json", *extra) or "{}")
        metrics = json.loads(dvc("metrics", "diff", *revs, "--json", *extra) or "{}")
        old_figs, new_figs = figures(args.base), figures(head)
    except (RuntimeError, json.JSONDecodeError) as exc:
        print(f"diff: {exc}", file=sys.stderr)
        return 1
    figs = [(n, old_figs.get(n), new_figs.get(n), figure_status(old_figs.get(n), new_figs.get(n)))
            for n in sorted(set(old_figs) | set(new_figs))]

    args.out.mkdir(parents=True, exist_ok=True)
    if args.out.resolve().is_relative_to(ROOT.resolve()) and not (args.out / ".gitignore").exists():
        (args.out / ".gitignore").write_text("# generated by ci/ (smoke.py, diff.py); never committed\n*\n")
    index = args.out / "index.html"
    index.write_text(page(a, b, params, metrics, figs))

    md = [f"## `{a}` → `{b}`", "",
          "### Params (`dvc params diff`)", "", params_md.strip() if any(params.values()) else "No parameter changed.",
          "", "### Metrics (`dvc metrics diff --md`)", "",
          metrics_md.strip() if any(metrics.values()) else "No metric changed.", "",
          f"### Figures (`{FIGURES}/*.png`)", ""]
    if figs:
        md += [f"| Figure | {a} | {b} | Status |", "|---|---|---|---|"]
        md += [f"| {n} | {_short(o)} | {_short(w)} | {s} |" for n, o, w, s in figs]
    else:
        md.append("No figures in either revision.")
    shown = os.path.relpath(index, Path.cwd()) if index.resolve().is_relative_to(Path.cwd().resolve()) else index
    md += ["", f"Side by side: `{shown}`", ""]
    text = "\n".join(md)
    (args.out / "diff.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
