#!/usr/bin/env python3
"""Run the smoke profile of the whole pipeline in a temporary copy of the repository.

``python ci/smoke.py check [--out DIR]`` (what ``.ci/run`` does after the tests):
  copy the working tree (``git ls-files --cached --others --exclude-standard``; in CI that is the
  checked-out commit) to a temporary directory, commit there a *baseline* whose ``params.yaml``
  and ``reports/metrics/*.json`` are the committed smoke results ``reports/smoke/params.yaml`` and
  ``reports/smoke/metrics/*.json``, run ``python -m pipeline.tools.compose profile=smoke`` and
  ``dvc repro`` from nothing, then write ``dvc params diff`` and ``dvc metrics diff`` of the run
  against that baseline to DIR (default ``reports/diff/ci``, git-ignored): ``smoke.md`` (the
  markdown, also printed), ``params.json``, ``metrics.json``, ``verdict.md`` and ``repro.log``.
  The check fails (exit 1) when any smoke metric moved beyond the tolerance, was added or removed,
  or is non-finite (``ci/verdict.py``), and when the composed ``params.yaml`` differs in any key
  from the committed ``reports/smoke/params.yaml`` (section "Params verdict" of ``smoke.md`` lists
  the keys; run ``make smoke`` and commit the baseline with the change). The same copy then checks
  reproducibility (the section "Reproducibility" of ``smoke.md``): ``dvc status`` is clean, every
  file the run created is an output ``dvc.yaml`` declares, the report table is filled, every output
  is byte for byte the one of the committed smoke run (``reports/smoke/outputs.json``: sha256 of
  every file under data/ and reports/ that ``make smoke`` wrote, the clips aside, which the
  system's OpenGL renders), and rerunning the cart-pole trainings (the chaotic unregularised
  learner among them) from a shell that asks for other numerics (``OTHER_NUMERICS``: another
  OpenBLAS kernel, two threads, numpy's baseline loops; the stages pin their own,
  ``pipeline/core/numerics.py``) changes no byte; any failure there fails the check too.
  With ``--run DIR`` the check takes the smoke run that the tests made (tests/smoke/smoke_run.py
  keeps its copy in ``$ZP_SMOKE_RUN``, prepared as here) instead of running the pipeline again;
  ``.ci/run`` does so, and falls back to its own run when the tests did not leave one.

``python ci/smoke.py update`` (``make smoke``):
  the same smoke run, then copy its ``params.yaml`` and ``reports/metrics/*.json`` into
  ``reports/smoke/`` of the checkout and write ``reports/smoke/outputs.json``, to be committed with
  the change that moved them.

The copy is made by ``ci/smoke_copy.py`` (no dvc.lock, ``.venv`` linked, PATH without it).
The checkout itself is never used to run the pipeline: nothing under data/ or reports/ changes
there except ``reports/smoke/`` on ``update`` and the report directory on ``check``.
Set ``ZP_SMOKE_KEEP=1`` to keep the temporary copy (its path is printed).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import verdict as verdict_mod  # noqa: E402  (ci/verdict.py, stdlib only)
from smoke_copy import (  # noqa: E402  (ci/smoke_copy.py: the temporary copy the run works in)
    BIN, GENERATED, MANIFEST, METRICS, RENDERED, ROOT, SMOKE, _env, _git, copy_worktree, dvc, prepare, run_smoke)


def load_params(path: Path) -> dict:
    """A params file as the stages see it (OmegaConf's YAML reading), as plain containers."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(path)) or {}


def params_verdict(repo: Path) -> tuple[list, str]:
    """(changes, markdown): the smoke run's composed ``params.yaml`` against the committed baseline.

    ``changes`` is ``verdict.params_changes``'s list (empty: pass), or ``None`` when there is no
    committed ``reports/smoke/params.yaml`` (a failure too).
    """
    baseline = repo / SMOKE / "params.yaml"
    if not baseline.is_file():
        return None, (f"**Params verdict: FAIL** -- no committed `{SMOKE}/params.yaml` to compare the smoke "
                      "run's params with: run `make smoke` and commit `reports/smoke/`.\n")
    changes = verdict_mod.params_changes(load_params(baseline), load_params(repo / "params.yaml"))
    return changes, verdict_mod.render_params(changes, f"{SMOKE}/params.yaml")


def snapshot(repo: Path) -> dict:
    """sha256 of every file under data/ and reports/ (DVC's own .gitignore files aside) and of dvc.lock."""
    import hashlib

    files = [p for rel in ("data", "reports") for p in (repo / rel).rglob("*") if p.is_file()]
    files.append(repo / "dvc.lock")
    return {str(p.relative_to(repo)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(files)
            if p.name != ".gitignore"}


def declared_outputs(repo: Path) -> list[str]:
    res = subprocess.run([sys.executable, "-c", "from dvc.repo import Repo\n"
                          "for s in Repo('.').index.stages:\n    for o in s.outs: print(o.def_path)"],
                         cwd=repo, env=_env(repo), capture_output=True, text=True, check=True)
    return [line.strip() for line in res.stdout.splitlines() if line.strip()]


def manifest(repo: Path) -> dict:
    """:func:`snapshot` of the files a smoke run wrote: all of :data:`GENERATED` (emptied by :func:`prepare`, but
    for the baseline's metrics), elsewhere none that the copy's commit holds unchanged (reports/studies/, the
    baseline in reports/smoke/); no dvc.lock (it hashes the code, which every commit changes), no clip
    (:data:`RENDERED`)."""
    import hashlib

    unchanged = set()
    if (repo / ".git").exists():
        for line in _git(repo, "ls-files", "-s").splitlines():  # "<mode> <blob sha1> <stage>\t<path>"
            meta, rel = line.split("\t", 1)
            path = repo / rel
            if path.is_file() and not path.is_symlink():
                data = path.read_bytes()
                if hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest() == meta.split()[1] \
                        and not rel.startswith(tuple(f"{g}/" for g in GENERATED)):
                    unchanged.add(rel)
    return {rel: h for rel, h in snapshot(repo).items()
            if rel != "dvc.lock" and rel not in unchanged and not rel.startswith((f"{SMOKE}/", *RENDERED))}


def write_manifest(repo: Path, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(manifest(repo), indent=1, sort_keys=True) + "\n")


def reproducibility(repo: Path, log: Path) -> list[str]:
    """Problems with the smoke run in ``repo`` ([] if none); see the module's docstring."""
    problems = []
    status = dvc(repo, "status")
    if "up to date" not in status:
        problems.append(f"`dvc status` after `dvc repro` is not clean:\n{status.strip()}")
    before = snapshot(repo)
    outs = declared_outputs(repo)
    committed = set(_git(repo, "ls-files").split())
    for rel in before:
        if rel in committed or rel == "dvc.lock":
            continue
        if not any(rel == o or rel.startswith(o.rstrip("/") + "/") for o in outs):
            problems.append(f"{rel} was written by the pipeline but is no output in dvc.yaml")
    report = (repo / "reports" / "REPORT.md").read_text()
    if "n/a" in report.split("## Figures")[0]:
        problems.append("reports/REPORT.md: the paper-versus-ours table has unfilled (n/a) cells")
    return problems + manifest_problems(repo) + other_numerics(repo, before, log)


def manifest_problems(repo: Path) -> list[str]:
    """Every output of the run in ``repo`` that is not byte for byte the committed smoke run's (:data:`MANIFEST`)."""
    committed_run = repo / MANIFEST
    if not committed_run.is_file():
        return [f"no committed {MANIFEST}: run `make smoke` and commit reports/smoke/"]
    expected, got, problems = json.loads(committed_run.read_text()), manifest(repo), []
    for rel in sorted(set(expected) | set(got)):
        if expected.get(rel) != got.get(rel):
            where = "" if rel in expected and rel in got else (
                " (not written by this run)" if rel in expected else " (new: not in the committed run)")
            problems.append(f"{rel} differs from the committed smoke run ({MANIFEST}){where}; if it moved on "
                            "purpose, run `make smoke` and commit reports/smoke/")
    return problems


# A caller whose shell asks for other numerics than the pin (pipeline/core/numerics.py): another OpenBLAS
# kernel (Prescott runs on every x86-64), two BLAS threads, numpy's baseline loops only.
OTHER_NUMERICS = {"OPENBLAS_CORETYPE": "Prescott", "OPENBLAS_NUM_THREADS": "2", "OMP_NUM_THREADS": "2",
                  "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"}
CHAOTIC = ("train@cartpole-reg", "train@cartpole-unreg")  # the unregularised learner amplifies any rounding


def other_numerics(repo: Path, before: dict, log: Path) -> list[str]:
    """Problems when the cart-pole trainings, rerun from a shell with other numerics, change a byte."""
    with open(log, "a") as fh:
        fh.write(f"$ {' '.join(f'{k}={v!r}' for k, v in OTHER_NUMERICS.items())} dvc repro --force --single-item "
                 f"{' '.join(CHAOTIC)} (must reproduce every byte)\n")
        fh.flush()
        res = subprocess.run([str(BIN / "dvc"), "repro", "--force", "--single-item", *CHAOTIC], cwd=repo,
                             env=dict(_env(repo), **OTHER_NUMERICS), stdout=fh, stderr=subprocess.STDOUT, text=True)
    if res.returncode != 0:
        return [f"the cart-pole trainings under other caller numerics failed with exit code {res.returncode} "
                f"(log {log})"]
    after = snapshot(repo)
    return [f"{rel} differs when the caller's shell sets {', '.join(OTHER_NUMERICS)} (the pin did not hold)"
            for rel in sorted(set(before) | set(after)) if before.get(rel) != after.get(rel)]


@contextlib.contextmanager
def smoke_run(keep: bool):
    """A prepared, reproduced temporary copy: yields (repo, notes, seconds, log), then removes it."""
    tmp = Path(tempfile.mkdtemp(prefix="zpolicy-smoke-"))
    repo = tmp / "repo"
    repo.mkdir()
    log = tmp / "repro.log"
    try:
        copy_worktree(repo)
        notes = prepare(repo)
        print(f"smoke: running `python -m pipeline.tools.compose profile=smoke && dvc repro` in {repo}", flush=True)
        seconds = run_smoke(repo, log)
        print(f"smoke: pipeline reproduced in {seconds:.0f} s", flush=True)
        yield repo, notes, seconds, log
    finally:
        if keep:
            print(f"smoke: kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def kept_run(run_dir: Path):
    """The tests' smoke copy (``smoke_copy.keep_run``) as :func:`smoke_run` yields it; it is removed afterwards."""
    info = json.loads((run_dir.parent / f"{run_dir.name}.json").read_text())
    log = run_dir.parent / f"{run_dir.name}.log"
    print(f"smoke: checking the tests' smoke run in {run_dir} (tests/smoke/smoke_run.py)", flush=True)
    try:
        yield run_dir, [f"the smoke run is the one tests/smoke/smoke_run.py made in a copy of this commit "
                        f"({run_dir})"], info["seconds"], log
    finally:
        shutil.rmtree(run_dir, ignore_errors=True)


def _nonempty(diff_json: str) -> bool:
    """Whether a ``dvc ... diff --json`` output lists anything (its --md is a bare header otherwise)."""
    try:
        return any(json.loads(diff_json or "{}").values())
    except ValueError:
        return bool(diff_json.strip())


def self_ignoring(out: Path) -> None:
    """Create ``out``; inside the checkout it gets a ``.gitignore`` of ``*`` (generated, never committed)."""
    out.mkdir(parents=True, exist_ok=True)
    if out.resolve().is_relative_to(ROOT.resolve()) and not (out / ".gitignore").exists():
        (out / ".gitignore").write_text("# generated by ci/ (smoke.py, diff.py); never committed\n*\n")


def check(out: Path, keep: bool, run_dir: Path | None = None) -> int:
    self_ignoring(out)
    for stale in ("smoke.md", "verdict.md", "params.json", "metrics.json", "repro.log"):
        (out / stale).unlink(missing_ok=True)
    fallback = []
    if run_dir is not None and not (run_dir.is_dir() and (run_dir.parent / f"{run_dir.name}.json").is_file()):
        fallback = [f"no smoke run of the tests in {run_dir} (tests/smoke/smoke_run.py did not run): ran it here"]
        run_dir = None
    try:
        with (kept_run(run_dir) if run_dir is not None else smoke_run(keep)) as (repo, notes, seconds, log):
            notes = fallback + notes
            log.touch()
            shutil.copy2(log, out / "repro.log")
            params_md = dvc(repo, "params", "diff", "--md")
            params_json = dvc(repo, "params", "diff", "--json")
            metrics_md = dvc(repo, "metrics", "diff", "--md")
            metrics_changed = _nonempty(dvc(repo, "metrics", "diff", "--json"))
            metrics_json = dvc(repo, "metrics", "diff", "--all", "--json")
            (out / "params.json").write_text(params_json)
            (out / "metrics.json").write_text(metrics_json)
            argv = [str(out / "metrics.json"), "--baseline-dir", str(repo / SMOKE / "metrics"),
                    "--new-dir", str(repo / METRICS), "--output", str(out / "verdict.md")]
            with contextlib.redirect_stdout(io.StringIO()):  # its report goes into smoke.md, printed below
                status = verdict_mod.main(argv)
            param_changes, params_md_verdict = params_verdict(repo)
            print(f"smoke: checking reproducibility against the committed smoke run ({MANIFEST}) and under other "
                  "caller numerics", flush=True)
            problems = reproducibility(repo, log)
            shutil.copy2(log, out / "repro.log")
    except RuntimeError as exc:
        print(f"smoke: {exc}", file=sys.stderr)
        (out / "smoke.md").write_text(f"## Smoke run\n\n**The smoke pipeline failed.**\n\n```\n{exc}\n```\n")
        return 1
    rev = _git(ROOT, "rev-parse", "--short", "HEAD").strip() if (ROOT / ".git").exists() else "?"
    md = [f"## Smoke results of `{rev}` against the committed smoke baseline (`{SMOKE}/`)", "",
          f"`profile=smoke`, every experiment, from nothing in {seconds:.0f} s.", ""]
    md += [f"> note: {n}" for n in notes] + ([""] if notes else [])
    md += [(out / "verdict.md").read_text().rstrip(), "", params_md_verdict.rstrip(), "", "### Reproducibility", ""]
    md += ([f"**FAIL**: {p}" for p in problems] if problems else
           ["pass: `dvc status` clean, every written file is a declared output, the report table is filled, "
            f"every file of data/ and reports/ is byte for byte the committed smoke run's (`{MANIFEST}`, "
            f"{len(json.loads((ROOT / MANIFEST).read_text())) if (ROOT / MANIFEST).is_file() else 0} files; "
            "the clips aside), and so are the cart-pole trainings rerun from a shell that sets other numerics "
            f"({', '.join(f'{k}={v}' for k, v in OTHER_NUMERICS.items())})."])
    md += ["",
           "### Params (`dvc params diff`)", "",
           params_md.strip() if _nonempty(params_json) else "No smoke parameter changed.", "",
           "### Metrics (`dvc metrics diff --md`)", "",
           metrics_md.strip() if metrics_changed else "No smoke metric changed.", ""]
    params_failed = param_changes != []
    if status != 0 or params_failed:
        md += ["", "_If these changes are intended, run `make smoke` and commit `reports/smoke/` in the same "
               "commit._", ""]
    text = "\n".join(md)
    (out / "smoke.md").write_text(text)
    print("\n" + text)
    if params_failed:
        keys = ", ".join(k for k, _old, _new in param_changes or [])
        print(f"smoke: the composed params.yaml differs from the committed {SMOKE}/params.yaml"
              + (f" in {keys}" if keys else " (there is none)")
              + ": run `make smoke` and commit reports/smoke/ in the same commit", file=sys.stderr)
    return status or (1 if params_failed or problems else 0)


def update(keep: bool) -> int:
    try:
        with smoke_run(keep) as (repo, _notes, _seconds, _log):
            dest = ROOT / SMOKE
            (dest / "metrics").mkdir(parents=True, exist_ok=True)
            for old in (dest / "metrics").glob("*.json"):
                old.unlink()
            shutil.copy2(repo / "params.yaml", dest / "params.yaml")
            written = []
            for p in sorted((repo / METRICS).glob("*.json")):
                shutil.copy2(p, dest / "metrics" / p.name)
                written.append(p.name)
            write_manifest(repo, ROOT / MANIFEST)
    except RuntimeError as exc:
        print(f"smoke: {exc}", file=sys.stderr)
        return 1
    print(f"smoke: wrote {SMOKE}/params.yaml, {MANIFEST} and {SMOKE}/metrics/{{{','.join(written)}}}; "
          "review `git diff reports/smoke` and commit it with the change that moved them")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    c = sub.add_parser("check", help="smoke run + diff + verdict against reports/smoke/ (CI)")
    c.add_argument("--out", type=Path, default=ROOT / "reports" / "diff" / "ci", help="report directory")
    c.add_argument("--run", type=Path, default=None,
                   help="check this smoke run (the copy tests/smoke/smoke_run.py keeps in $ZP_SMOKE_RUN) "
                        "instead of running the pipeline; missing, the check runs it")
    sub.add_parser("update", help="smoke run, then rewrite reports/smoke/ from it (make smoke)")
    args = parser.parse_args(argv)
    keep = os.environ.get("ZP_SMOKE_KEEP", "") not in ("", "0")
    if args.command == "check":
        return check(args.out, keep, args.run)
    return update(keep)


if __name__ == "__main__":
    sys.exit(main())
