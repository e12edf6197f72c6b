"""dvc.yaml's deps and params are what the stages really import, open and read, no more and no less.

One smoke ``dvc repro`` of the whole pipeline runs in a temporary copy with ``tests/smoke/probe`` on
PYTHONPATH: its ``sitecustomize`` records, for every stage process, the modules of ``zpolicy/``
and ``pipeline/`` it imported (transitively, at run time, lazy imports included), the files it
opened for reading (the MJCF files among them) and the config keys the typed config handed out.
Then, for every stage of dvc.yaml (DVC's own expansion of ``foreach``):

- its code deps (under ``zpolicy/`` and ``pipeline/``) are exactly those files: nothing missing,
  and no folder wider than what it imports;
- every data file it opened is inside one of its deps;
- every config key it read is in its ``params:``, and every ``params:`` entry is read (by the
  stage, or for a ``foreach`` entry by one of its items);
- adding a module that no stage imports leaves every stage cached; changing a module makes stale
  exactly the stages that import it.

With ``ZP_SMOKE_RUN=<dir>`` (``.ci/run``), the reproduced copy is kept there, and the smoke check
(``ci/smoke.py check --run <dir>``) diffs this run against the committed smoke results instead of
running the pipeline once more.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import BIN, PY, ROOT, copy_worktree

sys.path.insert(0, str(ROOT / "ci"))
import smoke as ci_smoke  # noqa: E402  (ci/smoke.py: the smoke check's copy and its snapshot)

PROBE = Path(__file__).resolve().parent / "probe"
CODE = ("pipeline/", "zpolicy/")
# keys a stage is handed by dvc.yaml's command line or that steer only how it runs, never what it writes
# (configured: every stage checks its keys against the experiments it is handed; dvc.yaml's foreach reads it)
PLUMBING = {"exp", "variant", "in_dir", "out_dir", "timings", "progress", "resume", "configured", "generalised",
            "referenced", "modules", "trained", "evaluated"}
# files a stage reads that are not its inputs: the params file (its keys are the params: entries) and
# dvc.lock (read to refuse overwriting another stage's outputs; pipeline.core.io)
NOT_INPUTS = {"params.yaml", "dvc.lock"}


def _env(repo: Path, probe_dir: Path | None = None) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "DVC_ROOT", "HYDRA_FULL_ERROR")}
    env.update(DVC_NO_ANALYTICS="1", GIT_TERMINAL_PROMPT="0", PYTHONPATH=str(repo))
    if probe_dir is not None:
        env.update(PYTHONPATH=f"{PROBE}{os.pathsep}{repo}", ZPOLICY_PROBE_DIR=str(probe_dir))
    return env


def _run(args, repo: Path, probe_dir: Path | None = None, timeout=900) -> subprocess.CompletedProcess:
    res = subprocess.run(args, cwd=repo, env=_env(repo, probe_dir), capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(map(str, args))}:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}"
    return res


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.email=t@localhost", "-c", "user.name=t", *args], cwd=repo, check=True,
                   capture_output=True)


def dvc_status(repo: Path) -> set:
    """The stages ``dvc status`` finds stale."""
    return set(json.loads(_run([str(BIN / "dvc"), "status", "--json"], repo).stdout or "{}"))


@pytest.fixture(scope="module")
def probed(tmp_path_factory):
    """(repo copy, {stage: probe record}, {stage: DVC stage}) after a probed smoke ``dvc repro``."""
    from dvc.repo import Repo

    base = tmp_path_factory.mktemp("deps")
    repo = copy_worktree(base / "repo")
    ci_smoke.prepare(repo)  # as ci/smoke.py prepares its copy: no dvc.lock, no generated outputs, one commit
    _run([PY, "-m", "pipeline.tools.compose", "profile=smoke"], repo)
    probe_dir = base / "probe"
    probe_dir.mkdir()
    start = time.perf_counter()
    res = _run([str(BIN / "dvc"), "repro"], repo, probe_dir)
    if os.environ.get("ZP_SMOKE_RUN"):  # .ci/run: the smoke check diffs this run instead of running its own
        kept = Path(os.environ["ZP_SMOKE_RUN"])
        ci_smoke.keep_run(repo, kept, time.perf_counter() - start)
        (kept.parent / f"{kept.name}.log").write_text(f"$ dvc repro (tests/test_dvc_deps.py, probed)\n{res.stdout}"
                                                        f"{res.stderr}")
    stages = {s.name: s for s in Repo(str(repo)).index.stages}
    by_argv = {tuple(shlex.split(s.cmd)[1:]): name for name, s in stages.items()}
    records = {}
    for path in sorted(probe_dir.glob("*.json")):
        record = json.loads(path.read_text())
        name = by_argv.get(tuple(record["argv"][1:]))
        if name is not None:
            assert name not in records, f"{name} ran twice"
            records[name] = record
    assert set(records) == set(stages), f"stages without a probe record: {sorted(set(stages) - set(records))}"
    return repo, records, stages


def _rel(repo: Path, paths) -> set:
    root = str(repo) + os.sep
    return {os.path.relpath(p, repo) for p in paths if p.startswith(root)}


def code_closure(repo: Path, record: dict) -> set:
    """The files of zpolicy/ and pipeline/ a stage imported or opened (the MJCF files, say)."""
    modules = {p for p in _rel(repo, record["modules"]) if p.startswith(CODE)}
    opened = {p for p in _rel(repo, record["opened"]) if p.startswith(CODE) and "__pycache__" not in p}
    return modules | opened


def _files(repo: Path, dep: str) -> set:
    path = repo / dep
    if path.is_dir():
        return {str(p.relative_to(repo)) for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts}
    return {dep}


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
        code = [d for d in _deps(stage) if d.startswith(CODE)]
        missing_paths = [d for d in code if not (repo / d).exists()]
        declared = set().union(*(_files(repo, d) for d in code)) if code else set()
        expected = code_closure(repo, records[name])
        if declared != expected or missing_paths:
            wrong[name] = {"missing": sorted(expected - declared), "not imported": sorted(declared - expected),
                           "no such path": missing_paths}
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
def test_a_new_module_leaves_every_stage_cached_and_a_changed_one_reruns_exactly_its_importers(probed):
    repo, records, stages = probed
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
            importers = {n for n, r in records.items() if changed in code_closure(repo, r)}
            assert importers, f"no stage imports {changed}: pick another module for this test"
            assert dvc_status(repo) == importers, changed
        finally:
            path.write_bytes(before)
    assert dvc_status(repo) == set()


@pytest.mark.slow
def test_a_plant_added_by_configuration_alone_runs_and_stales_only_its_own_stages(probed):
    """One YAML file and one list entry in conf/config.yaml: no Python, no dvc.yaml edit (issue 21)."""
    repo, _, _ = probed
    assert dvc_status(repo) == set()
    text = (repo / "conf/experiment/inverted_pendulum.yaml").read_text()
    (repo / "conf/experiment/pendulum_copy.yaml").write_text(
        text.replace("env_id: InvertedPendulum-v5", "env_id: null")
        .replace("configured.inverted_pendulum: configured", "configured.pendulum_copy: configured"))
    config = repo / "conf/config.yaml"
    config.write_text(config.read_text().replace(
        "  - experiment@inverted_double_pendulum: inverted_double_pendulum",
        "  - experiment@inverted_double_pendulum: inverted_double_pendulum\n"
        "  - experiment@pendulum_copy: pendulum_copy"))
    smoke = (repo / "conf/profile/smoke.yaml").read_text()
    block = smoke[smoke.index("inverted_pendulum:"):smoke.index("inverted_double_pendulum:")]
    (repo / "conf/profile/smoke.yaml").write_text(smoke + block.replace("inverted_pendulum:", "pendulum_copy:"))
    _run([PY, "-m", "pipeline.tools.compose", "profile=smoke"], repo)
    new = {f"{g}@pendulum_copy"
           for g in ("demonstrate_model", "imitate_model", "train_model", "analyse_model", "generalise_model",
                         "references_model", "score",
                     "media_model", "render_model")}
    assert dvc_status(repo) == new | {"gym_metrics"}
    _run([str(BIN / "dvc"), "repro"], repo)
    assert dvc_status(repo) == set()
    score = json.loads((repo / "data/gym/pendulum_copy/score.json").read_text())
    assert score == {"env_id": None, "experiment": "pendulum_copy", "scored": False}  # not scored, recorded
    gym = json.loads((repo / "reports/metrics/gym.json").read_text())["gym"]
    assert sorted(gym) == ["InvertedDoublePendulum-v5", "InvertedPendulum-v5"]
    assert (repo / "reports/media/pendulum_copy.gif").stat().st_size > 0  # its clip, named in the report
    report = (repo / "reports/REPORT.md").read_text()
    assert "(media/pendulum_copy.gif)" in report and "(figures/pendulum_copy_learning.png)" in report
