"""dvc.yaml's deps and params are what the stages really import, open and read, no more and no less.

The session's probed smoke ``dvc repro`` (``tests/smoke/smoke_run.py``) records, for every stage process,
the modules of ``zpolicy/`` and ``pipeline/`` it imported, the files it opened for reading and the config
keys it read. Then, for every stage of dvc.yaml (DVC's own expansion of ``foreach``):

- its code deps (its group's folder of links ``deps/<group>/`` and the files under ``zpolicy/`` and
  ``pipeline/`` it names itself) are exactly those files: nothing missing, and no folder wider than what
  it imports; a failure prints the links to add or remove;
- every data file it opened is inside one of its deps;
- every config key it read is in its ``params:``, and every ``params:`` entry is read (by the
  stage, or for a ``foreach`` entry by one of its items);
- adding a module that no stage imports leaves every stage cached; changing a module makes stale
  exactly the stages that import it (in a copy of the reproduced repository).

A plant added by configuration alone: ``tests/smoke/test_added_plant.py``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from smoke_run import dvc_status, own_copy, probed  # noqa: F401  (probed: the session's smoke run, a fixture)

CODE = ("pipeline/", "zpolicy/")
# keys a stage is handed by dvc.yaml's command line or that steer only how it runs, never what it writes
# (configured: every stage checks its keys against the experiments it is handed; dvc.yaml's foreach reads it)
PLUMBING = {"exp", "variant", "in_dir", "out_dir", "timings", "progress", "resume", "configured", "generalised",
            "referenced", "modules", "trained", "evaluated"}
# files a stage reads that are not its inputs: the params file (its keys are the params: entries) and
# dvc.lock (read to refuse overwriting another stage's outputs; pipeline.core.io)
NOT_INPUTS = {"params.yaml", "dvc.lock"}


def _rel(repo: Path, paths) -> set:
    root = str(repo) + os.sep
    return {os.path.relpath(p, repo) for p in paths if p.startswith(root)}


def code_closure(repo: Path, record: dict) -> set:
    """The files of zpolicy/ and pipeline/ a stage imported or opened (the MJCF files, say)."""
    modules = {p for p in _rel(repo, record["modules"]) if p.startswith(CODE)}
    opened = {p for p in _rel(repo, record["opened"]) if p.startswith(CODE) and "__pycache__" not in p}
    return modules | opened


def _files(repo: Path, dep: str) -> set:
    """The files a dep stands for: itself, a folder's files, or the files deps/<group>/'s links link to."""
    path = repo / dep
    if path.is_dir():
        real = os.path.realpath(repo)
        return {os.path.relpath(os.path.realpath(p), real) for p in path.rglob("*")
                if p.is_file() and "__pycache__" not in p.parts}
    return {dep}


def _fix(name: str, stage, wrong: dict) -> list:
    """The commands that make ``name``'s deps/<group>/ link what it imports (the group's other items may differ)."""
    folder = next((d for d in _deps(stage) if d.startswith("deps/")), f"deps/{_group(name)}")
    add = [f"mkdir -p {os.path.dirname(f'{folder}/{f}')} && ln -sr {f} {folder}/{f}" for f in wrong["missing"]]
    return add + [f"rm {folder}/{f}" for f in wrong["not imported"]]


def _deps(stage) -> list:
    return [d.def_path for d in stage.deps if type(d).__name__ == "Dependency"]


def _params(stage) -> list:
    return [p for d in stage.deps if type(d).__name__ == "ParamsDependency" for p in d.params]


def _group(name: str) -> str:
    return name.split("@", 1)[0]


@pytest.mark.slow
def test_code_deps_are_exactly_what_each_stage_imports_and_opens(probed):
    repo, records, stages = probed
    wrong = {}
    for name, stage in stages.items():
        code = [d for d in _deps(stage) if d.startswith((*CODE, "deps/"))]
        missing_paths = [d for d in code if not (repo / d).exists()]
        declared = set().union(*(_files(repo, d) for d in code)) if code else set()
        expected = code_closure(repo, records[name])
        if declared != expected or missing_paths:
            wrong[name] = {"missing": sorted(expected - declared), "not imported": sorted(declared - expected),
                           "no such path": missing_paths}
            wrong[name]["fix"] = _fix(name, stage, wrong[name])
    assert not wrong, "code deps of dvc.yaml differ from the imports:\n" + json.dumps(wrong, indent=1)


@pytest.mark.slow
def test_every_data_file_a_stage_opens_is_inside_one_of_its_deps(probed):
    repo, records, stages = probed
    wrong = {}
    for name, stage in stages.items():
        outs = [o.def_path for o in stage.outs]
        deps = _deps(stage)
        # the environment's files are not inputs, except a model an installed package ships (gymnasium's MJCF)
        opened = {p for p in _rel(repo, records[name]["opened"])
                  if not p.startswith((*CODE, ".git/", ".dvc/")) and p not in NOT_INPUTS
                  and not (p.startswith(".venv/") and not p.endswith(".xml"))}
        inside = lambda p, roots: any(p == r or p.startswith(r.rstrip("/") + "/") for r in roots)  # noqa: E731
        missing = sorted(p for p in opened if not inside(p, deps) and not inside(p, outs))
        if missing:
            wrong[name] = missing
    assert not wrong, f"files opened but not declared as deps: {wrong}"


@pytest.mark.slow
def test_params_are_exactly_the_keys_each_stage_reads(probed):
    repo, records, stages = probed
    missing, unread = {}, {}
    read_by_group: dict = {}
    for name, stage in stages.items():
        everything = set(records[name]["params"])
        read = {k for k in everything if k.split(".", 1)[0] not in PLUMBING}  # plumbing need not be declared
        declared = _params(stage)
        covered = lambda key: any(key == p or key.startswith(p + ".") for p in declared)  # noqa: E731, B023 (used in this iteration)
        if [k for k in read if not covered(k)]:
            missing[name] = sorted(k for k in read if not covered(k))
        for p in declared:  # ... but where it is (gym_metrics: configured), it must be read
            hit = any(k == p or k.startswith(p + ".") for k in everything)
            read_by_group.setdefault((_group(name), p.split(".", 1)[-1] if "@" in name else p), []).append(hit)
    # a foreach entry (``${item.experiment}.train.start``) counts as read when one of its items reads it
    unread = sorted(f"{group}: {p}" for (group, p), hits in read_by_group.items() if not any(hits))
    assert not missing, f"keys read but not in params: {json.dumps(missing, indent=1)}"
    assert not unread, f"params: entries that no run of the stage reads: {unread}"


@pytest.mark.slow
def test_a_new_module_leaves_every_stage_cached_and_a_changed_one_reruns_exactly_its_importers(probed, tmp_path):
    shared, records, _ = probed
    repo = own_copy(shared, tmp_path / "repo")
    assert dvc_status(repo) == set(), "the smoke run left a stale stage"
    for new in ("zpolicy/plants/new_plant/__init__.py", "zpolicy/new_module.py", "pipeline/experiments/newexp.py",
                "pipeline/tools/new_tool.py"):
        (repo / new).parent.mkdir(parents=True, exist_ok=True)
        (repo / new).write_text('"""A module no stage imports."""\n')
    assert dvc_status(repo) == set(), "adding a module no stage imports made stages stale"
    for changed in ("pipeline/reporting/stats.py", "pipeline/reporting/metrics.py",
                    "zpolicy/plants/ball_interception/model.py", "zpolicy/plants/cartpole/cartpole.xml",
                    "zpolicy/policy_file.py", "pipeline/reporting/figures.py"):
        path = repo / changed
        before = path.read_bytes()
        path.write_bytes(before + (b"\n<!-- changed -->\n" if changed.endswith(".xml") else b"\n# changed\n"))
        try:
            importers = {n for n, r in records.items() if changed in code_closure(shared, r)}
            assert importers, f"no stage imports {changed}: pick another module for this test"
            assert dvc_status(repo) == importers, changed
        finally:
            path.write_bytes(before)
    assert dvc_status(repo) == set()
