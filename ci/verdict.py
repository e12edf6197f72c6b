#!/usr/bin/env python3
"""Turn ``dvc metrics diff --json`` (smoke run against the committed smoke metrics) into a verdict.

Usage::

    dvc metrics diff --all --json > metrics.json
    python ci/verdict.py metrics.json [--abs-tol A] [--rel-tol R] [--ignore PATTERN ...]
                                      [--baseline-dir DIR --new-dir DIR]

Exit status 0 when every smoke metric is where the committed baseline (``reports/smoke/``) says it
is, 1 when any metric

* moved by more than ``abs_tol + rel_tol * |old|`` (numbers) or changed at all (strings, booleans),
* was added or removed (DVC writes ``null`` for the side where it is missing; a metric recorded as
  ``null`` -- how the pipeline writes NaN/inf -- looks the same and fails the same way),
* is non-finite (NaN/inf/null) -- smoke metrics must be finite numbers,

and 2 on unusable input. Every offending metric is listed.

Tolerance: by default ``abs 1e-9 + rel 1e-9``. The smoke profile is deterministic for a given
seed on one machine, so anything larger is a real change in results; the slack only absorbs
floating-point noise from a different BLAS/CPU. Override with ``--abs-tol/--rel-tol`` or the
environment variables ``ZP_SMOKE_ABS_TOL`` / ``ZP_SMOKE_REL_TOL``.

Metrics that are not results -- wall-clock timings -- are ignored: ``--ignore`` / ``ZP_SMOKE_IGNORE``
take comma-separated shell patterns (fnmatch) matched against ``key`` and ``path:key``; the
default is ``*wall_time*``.

``dvc metrics diff`` skips lists (e.g. ``generalisation_per_run``). With ``--baseline-dir`` and
``--new-dir`` (directories holding the old and new ``<name>.json`` metric files) the verdict also
compares the raw files, flattening lists to ``key.0``, ``key.1``..., and adds whatever DVC skipped.

Stdlib only, so it runs before (and without) the project environment.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import os
import sys
from pathlib import Path

ABS_TOL = 1e-9
REL_TOL = 1e-9
IGNORE = ("*wall_time*",)

OK, FAIL, IGNORED = "ok", "fail", "ignored"


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v) -> bool:
    return _is_number(v) and math.isfinite(v)


def judge(old, new, abs_tol: float = ABS_TOL, rel_tol: float = REL_TOL) -> tuple[str, str]:
    """(status, reason) for one metric's old and new value (``None`` = missing or null)."""
    if old is None and new is None:
        return FAIL, "null (non-finite) in the baseline and in the run"
    if old is None:
        return FAIL, "added (or was null in the baseline)"
    if new is None:
        return FAIL, "removed or became null (non-finite)"
    if _is_number(old) and _is_number(new):
        if not math.isfinite(new):
            return FAIL, "became non-finite" if math.isfinite(old) else "non-finite in the baseline and in the run"
        if not math.isfinite(old):
            return FAIL, "was non-finite in the baseline"
        delta = new - old
        allowed = abs_tol + rel_tol * abs(old)
        if abs(delta) > allowed:
            return FAIL, f"moved by {delta:+.6g} (tolerance {allowed:.3g})"
        return OK, "" if delta == 0 else f"moved by {delta:+.3g}, within tolerance"
    if type(old) is not type(new) or old != new:
        return FAIL, f"changed from {old!r} to {new!r}"
    return OK, ""


def flatten(obj, prefix: str = "") -> dict:
    """``{"a": {"b": [1, 2]}}`` -> ``{"a.b.0": 1, "a.b.1": 2}`` (DVC's dotted keys, plus list indices)."""
    out = {}
    if isinstance(obj, dict):
        for k, v in obj.items():
            out.update(flatten(v, f"{prefix}{k}."))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            out.update(flatten(v, f"{prefix}{i}."))
    else:
        out[prefix[:-1]] = obj
    return out


def file_diff(baseline_dir: Path, new_dir: Path, prefix: str = "reports/metrics/") -> dict:
    """The raw metric files as a ``dvc metrics diff --all --json``-shaped dict (lists included)."""
    out = {}
    names = {p.name for d in (baseline_dir, new_dir) if d.is_dir() for p in d.glob("*.json")}
    for name in sorted(names):
        sides = []
        for d in (baseline_dir, new_dir):
            p = d / name
            sides.append(flatten(json.loads(p.read_text())) if p.is_file() else {})
        old, new = sides
        out[prefix + name] = {k: {"old": old.get(k), "new": new.get(k)} for k in sorted(set(old) | set(new))}
    return out


def merge(dvc: dict, files: dict) -> dict:
    """DVC's diff, plus the keys of the raw-file diff that DVC did not report (lists)."""
    merged = {path: dict(entries) for path, entries in dvc.items()}
    for path, entries in files.items():
        target = merged.setdefault(path, {})
        for key, entry in entries.items():
            if key not in target:
                target[key] = entry
    return merged


def verdict(diff: dict, abs_tol: float = ABS_TOL, rel_tol: float = REL_TOL, ignore=IGNORE) -> list:
    """Rows ``(path, key, old, new, status, reason)`` for every metric in a ``dvc metrics diff --json``."""
    rows = []
    for path in sorted(diff):
        entries = diff[path]
        if not isinstance(entries, dict):
            raise ValueError(f"{path}: expected an object of metrics, got {type(entries).__name__}")
        for key in sorted(entries):
            entry = entries[key]
            if not isinstance(entry, dict) or not ({"old", "new"} & set(entry)):
                raise ValueError(f"{path}:{key}: expected {{'old': ..., 'new': ...}}, got {entry!r}")
            old, new = entry.get("old"), entry.get("new")
            if any(fnmatch.fnmatchcase(key, p) or fnmatch.fnmatchcase(f"{path}:{key}", p) for p in ignore):
                rows.append((path, key, old, new, IGNORED, "ignored (not a result)"))
                continue
            status, reason = judge(old, new, abs_tol, rel_tol)
            rows.append((path, key, old, new, status, reason))
    return rows


def _fmt(v) -> str:
    return "-" if v is None else repr(v) if isinstance(v, str) else f"{v}"


def render(rows, abs_tol: float, rel_tol: float, ignore) -> str:
    failed = [r for r in rows if r[4] == FAIL]
    checked = sum(r[4] != IGNORED for r in rows)
    tol = f"abs {abs_tol:g} + rel {rel_tol:g}"
    lines = []
    if not rows:
        lines.append("**Smoke verdict: FAIL** -- the diff holds no metrics at all (did the smoke run write any?)")
    elif failed:
        lines.append(f"**Smoke verdict: FAIL** -- {len(failed)} of {checked} smoke metrics differ from the "
                     f"committed baseline `reports/smoke/` (tolerance {tol}). If the change is intended, run "
                     "`make smoke` and commit `reports/smoke/` with it.")
        lines += ["", "| Path | Metric | committed | smoke run | Why |", "|---|---|---|---|---|"]
        lines += [f"| {p} | {k} | {_fmt(o)} | {_fmt(n)} | {why} |" for p, k, o, n, _, why in failed]
    else:
        lines.append(f"**Smoke verdict: pass** -- all {checked} smoke metrics match the committed baseline "
                     f"(tolerance {tol}).")
    skipped = [f"{p}:{k}" for p, k, *_rest in rows if _rest[2] == IGNORED]
    if skipped:
        lines += ["", f"Ignored ({', '.join(ignore)}): " + ", ".join(f"`{s}`" for s in skipped)]
    return "\n".join(lines) + "\n"


def _env_float(name: str, default: float) -> float:
    raw = os.environ.get(name, "").strip()
    return float(raw) if raw else default


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("diff", help="output of `dvc metrics diff --all --json` (a file, or - for stdin)")
    parser.add_argument("--abs-tol", type=float, default=None,
                        help=f"absolute tolerance (env ZP_SMOKE_ABS_TOL; default {ABS_TOL:g})")
    parser.add_argument("--rel-tol", type=float, default=None,
                        help=f"relative tolerance (env ZP_SMOKE_REL_TOL; default {REL_TOL:g})")
    parser.add_argument("--ignore", action="append", default=None,
                        help=f"fnmatch pattern of metrics to skip (env ZP_SMOKE_IGNORE, comma-separated; "
                             f"default {','.join(IGNORE)})")
    parser.add_argument("--baseline-dir", type=Path, help="directory of the committed smoke metric files")
    parser.add_argument("--new-dir", type=Path, help="directory of the smoke run's metric files")
    parser.add_argument("--output", type=Path, help="also write the verdict (markdown) here")
    args = parser.parse_args(argv)

    try:
        abs_tol = args.abs_tol if args.abs_tol is not None else _env_float("ZP_SMOKE_ABS_TOL", ABS_TOL)
        rel_tol = args.rel_tol if args.rel_tol is not None else _env_float("ZP_SMOKE_REL_TOL", REL_TOL)
    except ValueError as exc:
        print(f"verdict: bad tolerance: {exc}", file=sys.stderr)
        return 2
    if args.ignore is not None:
        ignore = tuple(args.ignore)
    elif "ZP_SMOKE_IGNORE" in os.environ:
        ignore = tuple(p.strip() for p in os.environ["ZP_SMOKE_IGNORE"].split(",") if p.strip())
    else:
        ignore = IGNORE

    try:
        text = sys.stdin.read() if args.diff == "-" else Path(args.diff).read_text()
        diff = json.loads(text) if text.strip() else {}
        if not isinstance(diff, dict):
            raise ValueError("expected a JSON object {path: {metric: {old, new, diff}}}")
        if (args.baseline_dir is None) != (args.new_dir is None):
            raise ValueError("--baseline-dir and --new-dir go together")
        if args.baseline_dir is not None:
            diff = merge(diff, file_diff(args.baseline_dir, args.new_dir))
        rows = verdict(diff, abs_tol, rel_tol, ignore)
    except (OSError, ValueError) as exc:
        print(f"verdict: cannot read the metrics diff: {exc}", file=sys.stderr)
        return 2

    report = render(rows, abs_tol, rel_tol, ignore)
    print(report, end="")
    if args.output:
        args.output.write_text(report)
    return 1 if not rows or any(r[4] == FAIL for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
