#!/usr/bin/env python3
"""Turn ``dvc metrics diff --json`` (smoke run against the committed smoke metrics) into a verdict.

Usage::

    dvc metrics diff --all --json > metrics.json
    python ci/verdict.py metrics.json [--rel-tol R] [--abs-tol A] [--ignore PATTERN ...]
                                      [--baseline-dir DIR --new-dir DIR]

Exit status 0 when every smoke metric is where the committed baseline (``reports/smoke/``) says it
is, 1 when any metric

* moved by more than ``rel_tol * max(|old|, |new|)`` (floats; plus ``abs_tol``, 0 by default) or
  changed at all (integers, strings, booleans),
* was added or removed (DVC writes ``null`` for the side where it is missing; a metric recorded as
  ``null`` -- how the pipeline writes NaN/inf -- looks the same and fails the same way),
* is non-finite (NaN/inf/null) -- smoke metrics must be finite numbers,

and 2 on unusable input. Every offending metric is listed.

Tolerance: by default purely relative, ``|new - old| <= 1e-7 * max(|old|, |new|)``, with no
absolute floor; integers (counts) compare exactly. The smoke metrics span 1e-37 (the robot's
``mean_lam``) to a few hundred, so any absolute floor is either too coarse for the small ones (the
former ``abs 1e-9 + rel 1e-9`` judged ``mean_lam`` 8.5e-37 -> 5e-10, 27 orders of magnitude, "ok")
or meaningless for the large ones. Relative to the larger of the two magnitudes, an exact zero
equals only zero (0 -> 1e-30 is a change; 0 and -0.0 are the same number).

Why 1e-7: the smoke profile is deterministic for a given seed on one machine (a second run gives
every byte again), so the slack only has to absorb floating-point noise from another BLAS kernel or
CPU. Measured on the committed smoke baseline (written with OpenBLAS's SkylakeX kernels), rerunning
the smoke pipeline with ``OPENBLAS_CORETYPE=Haswell`` or ``=Prescott`` moved about half of the
428 metrics (226 and 224), by at most 4.4e-9 relative (``sensitivity.unreg_final.norm`` and
``.relative``, the eigenvalue sensitivity of a closed loop with spectral radius 0.995; absolute
3.2e-11 on a metric of 0.0073) and 1.2e-10 relative for every other metric (largest absolute
move 1.1e-9, on a metric of 136; ``mean_lam`` at most 5e-13 relative). A tolerance of 1e-9 would
fail on that noise; 1e-7 leaves a factor 20 above the worst metric and about 1000 above the rest,
and still fails on a change in the seventh significant digit of any metric, however small. Override with
``--rel-tol/--abs-tol`` or the environment variables ``ZP_SMOKE_REL_TOL`` / ``ZP_SMOKE_ABS_TOL``
(an absolute part adds to the relative one: ``abs_tol + rel_tol * max(|old|, |new|)``).

Metrics that are not results -- wall-clock timings -- are ignored: ``--ignore`` / ``ZP_SMOKE_IGNORE``
take comma-separated shell patterns (fnmatch) matched against ``key`` and ``path:key``; the
default is ``*wall_time*``.

``dvc metrics diff`` skips lists (e.g. ``generalisation_per_run``). With ``--baseline-dir`` and
``--new-dir`` (directories holding the old and new ``<name>.json`` metric files) the verdict also
compares the raw files, flattening lists to ``key.0``, ``key.1``..., and adds whatever DVC skipped.

The params of the smoke run get a verdict of their own (``params_changes`` / ``render_params``,
used by ``ci/smoke.py check``): every key of the composed ``params.yaml`` must equal, value and
type, the committed ``reports/smoke/params.yaml``; no tolerance, a config is not measured.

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

REL_TOL = 1e-7  # relative to max(|old|, |new|); measured BLAS noise <= 4.4e-9 (module docstring)
ABS_TOL = 0.0   # no absolute floor by default: it would hide every change of a tiny metric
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
        if isinstance(old, int) and isinstance(new, int):  # counts: no tolerance
            return (OK, "") if old == new else (FAIL, f"changed from {old} to {new}")
        delta = new - old
        allowed = abs_tol + rel_tol * max(abs(old), abs(new))
        if abs(delta) > allowed:
            if (old == 0) != (new == 0):
                return FAIL, f"{'changed from' if old == 0 else 'became'} exactly 0 (moved by {delta:+.6g})"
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


class _Absent:
    """The side of a params change where the key does not exist (``null`` is a value: ``None``)."""

    def __repr__(self) -> str:
        return "(absent)"


ABSENT = _Absent()


def params_changes(old: dict, new: dict) -> list:
    """``(dotted key, committed, smoke run)`` for every param that differs, sorted by key.

    ``old`` / ``new`` are the parsed committed ``reports/smoke/params.yaml`` and the smoke run's
    composed ``params.yaml``. Lists are compared element by element (``key.0``, ...); the side
    where a key is missing is ``ABSENT``. Values must be equal and of the same type (``3`` and
    ``3.0`` are different configs; ``True`` is not ``1``); there is no tolerance.
    """
    def leaves(obj, prefix=""):  # flatten, keeping empty lists and mappings as values of their own
        if isinstance(obj, (dict, list)) and obj:
            items = obj.items() if isinstance(obj, dict) else enumerate(obj)
            return {k: v for key, value in items for k, v in leaves(value, f"{prefix}{key}.").items()}
        return {prefix[:-1]: obj}

    before, after = leaves(old), leaves(new)
    changes = []
    for key in sorted(set(before) | set(after)):
        a, b = before.get(key, ABSENT), after.get(key, ABSENT)
        if type(a) is not type(b) or a != b:
            changes.append((key, a, b))
    return changes


def render_params(changes, baseline: str = "reports/smoke/params.yaml") -> str:
    """Markdown verdict of ``params_changes``: which keys differ and what to do about it."""
    if not changes:
        return f"**Params verdict: pass** -- the smoke run's composed `params.yaml` equals `{baseline}`.\n"
    lines = [f"**Params verdict: FAIL** -- the smoke run's composed `params.yaml` differs from the committed "
             f"`{baseline}` in {len(changes)} key(s). If the change is intended, run `make smoke` and commit "
             "`reports/smoke/` (the new baseline) in the same commit as the change.",
             "", "| Param | committed | smoke run |", "|---|---|---|"]

    def show(v):
        return "null" if v is None else repr(v) if isinstance(v, (str, _Absent)) else f"{v}"

    lines += [f"| {k} | {show(o)} | {show(n)} |" for k, o, n in changes]
    return "\n".join(lines) + "\n"


def _fmt(v) -> str:
    return "-" if v is None else repr(v) if isinstance(v, str) else f"{v}"


def render(rows, abs_tol: float, rel_tol: float, ignore) -> str:
    failed = [r for r in rows if r[4] == FAIL]
    checked = sum(r[4] != IGNORED for r in rows)
    tol = f"rel {rel_tol:g} of the larger magnitude" + (f" + abs {abs_tol:g}" if abs_tol else "")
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
