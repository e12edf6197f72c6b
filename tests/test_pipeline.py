"""The pipeline glue: composition, one-line config errors, paths only in dvc.yaml, hand runs, sweeps.

Most tests run a stage app as a subprocess, the way a user or DVC does, and check only
what that user sees: the exit status, stderr, and the files on disk. None of them trains
beyond a trivial size; none writes into the repository (``git status`` is compared).
"""

from __future__ import annotations

import importlib.util

import ast
import importlib
import io
import json
import os
import posixpath
import re
import shlex
import subprocess
import time
from dataclasses import is_dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir

from pipeline import experiments
from pipeline.core.app import CONF, expand_shorthand
from pipeline.tools.compose import compose as compose_params
from pipeline.core.config import ConfigError
from pipeline.experiments.base import Experiment
from pipeline.core.io import Folder, npz_bytes
from conftest import BIN, PY, ROOT, run_in_process, run_python

STAGE_MODULES = ("demonstrate", "imitate", "train", "anchor", "generalise", "references", "evaluate", "render",
                 "report", "analyse", "media", "score", "gym_metrics", "analyse_model",
                 "render_analysis")


def run(args, cwd=ROOT, timeout=300) -> subprocess.CompletedProcess:
    """``python <args>`` as a user types it, with the environment's scripts (dvc) first on PATH."""
    return run_python(args, cwd=cwd, timeout=timeout,
                      extra_env={"PATH": f"{BIN}:{os.environ.get('PATH', '')}", "DVC_NO_ANALYTICS": "1"})


def run_here(args, cwd=ROOT) -> subprocess.CompletedProcess:
    """:func:`run` in this process (conftest.run_in_process): for what needs no process of its own."""
    return run_in_process(args, cwd=cwd,
                          extra_env={"PATH": f"{BIN}:{os.environ.get('PATH', '')}", "DVC_NO_ANALYTICS": "1"})


def one_error_line(res: subprocess.CompletedProcess) -> str:
    """The single ``error: ...`` line of a refused run (asserting there is exactly one, and no traceback)."""
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}:\n{res.stderr}"
    assert lines[0].startswith("error:"), lines[0]
    assert "Traceback" not in res.stderr + res.stdout
    return lines[0]


def names_key(line: str, key: str) -> bool:
    """``key`` appears in ``line`` as a whole key (``exp`` not inside ``experiment``, nor ``alpha`` in ``alphas``)."""
    return re.search(rf"(?<![\w.]){re.escape(key)}(?![\w])", line) is not None


def files_under(folder: Path) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) if folder.exists() else []


# --------------------------------------------------------------------------------------- 1. params.yaml


@pytest.mark.slow
def test_params_yaml_is_the_composition_of_conf():
    committed = (ROOT / "params.yaml").read_text()
    assert committed == compose_params(), "params.yaml is stale: run `python -m pipeline.tools.compose`"


@pytest.mark.slow
def test_dvcs_hydra_mode_composes_conf_as_the_pipeline_does(tmp_path):
    """``dvc exp run -S`` composes conf/ in DVC's own process (``dvc.utils.hydra.compose_and_dump``, with the plugins
    path of .dvc/config), which never imports the pipeline: it ended in UnsupportedInterpolationType for the
    registry's resolvers, and then in UnsupportedValueType for a mapping one returned."""
    import configparser

    dvc_config = configparser.ConfigParser()
    dvc_config.read(ROOT / ".dvc" / "config")
    plugins = ROOT / dvc_config["hydra"]["plugins_path"]
    out = tmp_path / "params.yaml"
    code = ("import sys\nfrom dvc.utils.hydra import compose_and_dump\n"
            f"compose_and_dump({str(out)!r}, {str(ROOT / 'conf')!r}, None, 'config', {str(plugins)!r}, [])\n"
            "assert 'pipeline' in sys.modules\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    res = subprocess.run([PY, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=120, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    assert out.read_text() == (ROOT / "params.yaml").read_text()


@pytest.mark.slow
def test_compose_validate_accepts_params_yaml():
    res = run_here(["-m", "pipeline.tools.compose", "--validate"])
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip().endswith("params.yaml: valid"), res.stdout
    assert res.stderr.strip() == ""


# ---------------------------------------------------------------------- 2. one-line config errors (hand runs)

# (id, stage, overrides, keys the line must name, the bad value it must quote or None)
CONFIG_ERRORS = [
    ("wrong-type", "train", ["learner.alpha=abc"], ["cartpole.learners.reg.alpha", "learner.alpha"], "abc"),
    ("wrong-type-variant", "train", ["variant=unreg", "learner.horizon=2.5"],
     ["cartpole.learners.unreg.horizon", "learner.horizon"], "2.5"),
    ("inf-learning-rate", "train", ["learner.learning_rate=inf"], ["cartpole.learners.reg.learning_rate"], "inf"),
    ("zero-workers", "train", ["workers=0"], ["workers"], "0"),
    ("zero-sigma", "imitate", ["policy.sigma=0"], ["cartpole.policy.sigma"], "0"),
    ("start-outside-limits", "train", ["train.start=[3,0]"], ["cartpole.train.start"], "3"),
    ("robot-start-beyond-lose-distance", "train", ["exp=robot", "robot.train.start=[9]"], ["robot.train.start"],
     "9"),
    ("old-form-key", "train", ["cartpole.learner.alpha=0.02"], ["cartpole.learner.alpha"], None),
    ("misspelt-key", "train", ["learner.alpah=1"], ["cartpole.learners.reg.alpah"], None),
    ("malformed-bracket", "train", ["learner.alpha=[1"], ["cartpole.learners.reg.alpha"], None),
    ("malformed-no-equals", "train", ["learner.alpha"], ["cartpole.learners.reg.alpha"], None),
    ("unknown-variant", "train", ["variant=nope"], ["variant"], "nope"),
    ("unknown-experiment", "demonstrate", ["exp=nope"], ["exp"], "nope"),
]
_CASE = {case[0]: case for case in CONFIG_ERRORS}


@pytest.fixture(scope="module")
def config_error_runs(tmp_path_factory):
    """Every CONFIG_ERRORS case run once (in this process: each is a composition, no work)."""
    root = tmp_path_factory.mktemp("config_errors")

    def go(case):
        name, stage, overrides = case[:3]
        run_dir = root / name
        res = run_here(["-m", f"pipeline.stages.{stage}", *overrides, f"hydra.run.dir={run_dir}"])
        return name, (res, run_dir)

    return dict(map(go, CONFIG_ERRORS))


@pytest.mark.slow
@pytest.mark.parametrize("name", [c[0] for c in CONFIG_ERRORS])
def test_config_error_is_one_line_naming_the_key(config_error_runs, name):
    _, stage, _, keys, value = _CASE[name]
    res, run_dir = config_error_runs[name]
    assert res.returncode == 2, (res.returncode, res.stderr)
    line = one_error_line(res)
    for key in keys:
        assert names_key(line, key), f"{key!r} not named in: {line}"
    if value is not None:
        assert value in line, f"the bad value {value!r} is not quoted in: {line}"
    # nothing the stage declares, and no timing record, was written
    declared = importlib.import_module(f"pipeline.stages.{stage}").OUTPUTS
    assert [n for n in (*declared, "timings.json") if (run_dir / n).exists()] == []


@pytest.mark.slow
@pytest.mark.parametrize("name", [c[0] for c in CONFIG_ERRORS])
def test_config_error_leaves_the_run_dir_untouched(config_error_runs, name):
    """A refused config writes nothing at all (not even .hydra/), so the corrected command can reuse the run dir."""
    res, run_dir = config_error_runs[name]
    assert res.returncode == 2, res.stderr
    assert files_under(run_dir) == []


@pytest.mark.slow
@pytest.mark.parametrize("name, typed, expanded", [
    pytest.param("malformed-bracket", "learner.alpha=[1", "cartpole.learners.reg.alpha=[1", id="malformed-bracket"),
    pytest.param("malformed-no-equals", "learner.alpha", "cartpole.learners.reg.alpha", id="malformed-no-equals"),
])
def test_malformed_override_is_quoted_as_given(config_error_runs, name, typed, expanded):
    line = one_error_line(config_error_runs[name][0])
    assert f"'{typed}'" in line or f"'{expanded}'" in line, line


# ----------------------------------------------------------------- 2b. broken params files (DVC mode)


def _edit(params: dict, key: str, value=None, delete: bool = False) -> None:
    *parents, last = key.split(".")
    node = params
    for part in parents:
        node = node[part]
    if delete:
        del node[last]  # KeyError here: the key this case deletes is not in params.yaml any more
    else:
        assert last not in node, f"{key} is a real key; this case needs an unknown one"
        node[last] = value


# (id, key, value or None to delete it)
BROKEN_PARAMS = [
    ("missing-key", "robot.learners.enac.learning_rate", None),
    # a stage types only its own experiment's section (its deps hold no other experiment's code); the
    # whole file is checked by compose --check (make repro) and --validate
    ("unknown-key", "cartpole.plant.mass_cartt", 1.0),
    ("unknown-top-level-key", "worker", 2),
]


def broken_params(folder: Path, key: str, value) -> Path:
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    _edit(params, key, value, delete=value is None)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(params, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def broken_params_runs(tmp_path_factory):
    """Each BROKEN_PARAMS file run through the train stage as DVC runs it, and through ``compose --validate``."""
    root = tmp_path_factory.mktemp("broken_params")

    def go(job):
        (name, key, value), how = job
        folder = root / name / how
        path = broken_params(folder, key, value)
        if how == "validate":
            return (name, how), (run_here(["-m", "pipeline.tools.compose", "--validate", str(path)]), None)
        out = folder / "out"
        return (name, how), (run_here(["-m", "pipeline.stages.train", "--config-dir", str(folder),
                                       "--config-name", "params",
                                       f"hydra.run.dir={folder / 'run'}", "hydra.output_subdir=null",
                                       f"exp={'cartpole' if key.startswith('cartpole.') else 'robot'}",
                                       f"out_dir={out}"]), out)

    return dict(map(go, [(case, how) for case in BROKEN_PARAMS for how in ("stage", "validate")]))


@pytest.mark.slow
@pytest.mark.parametrize("name, key", [pytest.param(i, k, id=i) for i, k, _ in BROKEN_PARAMS])
def test_broken_params_file_fails_the_dvc_stage_in_one_line(broken_params_runs, name, key):
    res, out = broken_params_runs[name, "stage"]
    assert res.returncode == 2, (res.returncode, res.stderr)
    line = one_error_line(res)
    assert names_key(line, key), line
    assert files_under(out) == []


@pytest.mark.slow
@pytest.mark.parametrize("name, key", [pytest.param(i, k, id=i) for i, k, _ in BROKEN_PARAMS])
def test_compose_validate_rejects_a_broken_params_file(broken_params_runs, name, key):
    res, _ = broken_params_runs[name, "validate"]
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    line = one_error_line(res)
    assert names_key(line, key), line
    assert "valid" not in res.stdout


# ----------------------------------------------------------------------------- 3. paths only in dvc.yaml


def _interpolate(node, context):
    """DVC's ``${name}`` / ``${item.field}`` / ``${item.list[1]}`` substitution, by hand (an unknown name is a
    KeyError, an index past the end an IndexError)."""
    if isinstance(node, str):
        def value(match):
            found = context
            for part in match.group(1).strip().split("."):
                name, *indices = part.split("[")
                found = found[name]
                for index in indices:
                    found = found[int(index.rstrip("]"))]
            return str(found)
        return re.sub(r"\$\{([^}]+)\}", value, node)
    if isinstance(node, list):
        return [_interpolate(v, context) for v in node]
    if isinstance(node, dict):
        return {_interpolate(k, context): _interpolate(v, context) for k, v in node.items()}
    return node


def dvc_stages() -> dict:
    """Every stage of dvc.yaml with its foreach expanded: ``{"train@cartpole-reg": {...}, ...}``."""
    # libyaml's parser (PyYAML's C loader): the pure-Python one takes a second for dvc.yaml, at every collection
    dvc = yaml.load((ROOT / "dvc.yaml").read_text(), Loader=yaml.CSafeLoader)
    variables = {}
    for entry in dvc.get("vars", []):
        assert isinstance(entry, dict), f"vars entry {entry!r}: only inline variables are expanded here"
        variables.update(entry)
    stages = {}
    for name, stage in dvc["stages"].items():
        if "foreach" not in stage:
            stages[name] = _interpolate(stage, variables)
            continue
        items = stage["foreach"]
        if isinstance(items, str):  # foreach: ${key}, a variable of dvc.yaml or a mapping of params.yaml
            var = items.strip("${}")
            items = variables[var] if var in variables else \
                yaml.load((ROOT / "params.yaml").read_text(), Loader=yaml.CSafeLoader)[var]
        pairs = items.items() if isinstance(items, dict) else ((None, item) for item in items)
        for key, item in pairs:
            context = dict(variables, item=item, **({} if key is None else {"key": key}))
            stages[f"{name}@{item if key is None else key}"] = _interpolate(stage["do"], context)
    return stages


# dvc.yaml's ${python} after the shell's quote removal: the stage commands never use PATH's python
DVC_PYTHON = "$DVC_ROOT/.venv/bin/python"


def parse_cmd(cmd: str) -> tuple[str, dict]:
    argv = shlex.split(cmd)
    assert argv[:2] == [DVC_PYTHON, "-m"] and argv[2].startswith("pipeline.stages."), cmd
    return argv[2], dict(a.split("=", 1) for a in argv[3:] if "=" in a and not a.startswith("-"))


def _paths(entries) -> list:
    """outs / metrics entries (``path`` or ``{path: {cache: false}}``) as normalised paths."""
    out = []
    for entry in entries or []:
        out += list(entry) if isinstance(entry, dict) else [entry]
    return [posixpath.normpath(p) for p in out]


def declared_outputs(module_name: str, exp: str | None) -> list:
    module = importlib.import_module(module_name)
    names = module.OUTPUTS if hasattr(module, "OUTPUTS") else module.outputs(experiments.get(exp))
    return list(names)


DVC_STAGES = dvc_stages()


def test_dvc_yaml_foreach_expansion_is_complete():
    """The hand expansion finds the stages DVC runs (so the tests below check all of them)."""
    assert {"demonstrate@cartpole", "demonstrate@robot", "imitate@cartpole", "imitate@robot", "train@cartpole-reg",
            "train@cartpole-unreg", "train@robot-enac", "train@robot-no_line_search", "anchor", "generalise",
            "references", "evaluate@robot-enac", "evaluate@robot-no_line_search", "render@cartpole", "render@robot",
            "media@cartpole", "media@robot", "render_analysis", "report"} <= set(DVC_STAGES)
    assert not [n for n, s in DVC_STAGES.items() if "${" in json.dumps(s)], "an unexpanded ${...} is left"
    run_modules = {parse_cmd(s["cmd"])[0].removeprefix("pipeline.stages.") for s in DVC_STAGES.values()}
    assert run_modules == set(STAGE_MODULES)


@pytest.mark.parametrize("name", sorted(DVC_STAGES))
def test_dvc_stage_outs_are_exactly_the_stage_outputs(name):
    stage = DVC_STAGES[name]
    module, args = parse_cmd(stage["cmd"])
    assert "out_dir" in args, f"{name}: no out_dir= on the command line"
    exp = args.get("exp")
    if exp is not None:
        experiments.get(exp)  # ConfigError: the stage runs an experiment that does not exist
    written = [posixpath.normpath(posixpath.join(args["out_dir"], n)) for n in declared_outputs(module, exp)]
    outs = _paths(stage.get("outs")) + _paths(stage.get("metrics"))
    uncovered = [p for p in written if p not in outs and not any(p.startswith(o + "/") for o in outs)]
    assert uncovered == [], f"{name} writes {uncovered}, which dvc.yaml does not declare"
    unproduced = [o for o in outs if o not in written and not any(p.startswith(o + "/") for p in written)]
    assert unproduced == [], f"dvc.yaml declares {unproduced} for {name}, which the stage does not write"
    own = f"{module.replace('.', '/')}.py"
    linked = [d for d in stage["deps"] if d.startswith("deps/") and (ROOT / d / own).is_symlink()]
    assert own in stage["deps"] or linked, f"{name}: its module is not a dependency (nor linked in its deps/ folder)"


@pytest.mark.parametrize("name", sorted(n for n in DVC_STAGES if n.startswith("train@")))
def test_train_stage_depends_on_its_own_learner_only(name):
    """Changing one learner's keys reruns that learner only: its params name <exp>.learners.<own name>."""
    module, args = parse_cmd(DVC_STAGES[name]["cmd"])
    exp, variant = args["exp"], args["variant"]
    params = [p for p in DVC_STAGES[name]["params"] if isinstance(p, str)]
    learners = [p for p in params if p.startswith(f"{exp}.learner")]
    assert learners == [f"{exp}.learners.{variant}"], params
    assert exp not in params, f"{name} depends on the whole {exp} section"


def _docstring_lines(tree) -> set:
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                lines |= set(range(first.lineno, first.end_lineno + 1))
    return lines


def _sources():
    return sorted((ROOT / "pipeline").rglob("*.py"))


PATH_LITERAL = re.compile(r"[\"'](data|reports)/")  # a string literal that starts with data/ or reports/


def test_no_data_or_reports_path_literal_in_pipeline():
    found = []
    for path in _sources():
        text = path.read_text()
        exempt = _docstring_lines(ast.parse(text)) if path.name in ("io.py", "app.py") else set()
        for number, line in enumerate(text.splitlines(), 1):
            if PATH_LITERAL.search(line) and number not in exempt:
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert found == []


def test_the_grep_above_can_see_a_path_literal():
    """The pattern of the test above matches the forms a hard-coded path takes."""
    for line in ('out = "data/cartpole"', "Path('reports/metrics')", 'f"data/{exp}/demo.npz"'):
        assert PATH_LITERAL.search(line), line
    for line in ("the data/ folder", "metadata/x", "'reports'"):
        assert not PATH_LITERAL.search(line), line


@pytest.mark.slow
def test_no_output_folder_named_in_pipeline_source():
    """No string in pipeline/ (docstrings aside) is a path under data/, reports/ or logs/, however it is joined."""
    found = []
    for path in _sources():
        tree = ast.parse(path.read_text())
        docs = _docstring_lines(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.lineno not in docs \
                    and " " not in node.value and node.value.split("/")[0] in ("data", "reports", "logs"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}")
    assert found == []


def _dvc_cmd(stage: str, **replace) -> list:
    """The stage's command exactly as dvc.yaml runs it, with some ``key=value`` arguments replaced."""
    argv = shlex.split(DVC_STAGES[stage]["cmd"])
    assert argv[0] == DVC_PYTHON
    for i, arg in enumerate(argv):
        key = arg.split("=", 1)[0]
        if "=" in arg and key in replace:
            argv[i] = f"{key}={replace.pop(key)}"
    assert replace == {}, f"{stage}'s command has no {sorted(replace)}"
    return argv[1:]


@pytest.mark.slow
def test_dvc_command_writes_exactly_its_outs_byte_for_byte(tmp_path):
    """demonstrate@cartpole as dvc.yaml runs it (params.yaml, Hydra's run dir off), twice: same bytes."""
    stage = DVC_STAGES["demonstrate@cartpole"]
    before = repo_state()
    results = []
    for name in ("first", "second"):
        res = run(_dvc_cmd("demonstrate@cartpole", out_dir=tmp_path / name / "data/cartpole",
                           timings=tmp_path / name / "timings"))
        assert res.returncode == 0, res.stderr[-2000:]
        results.append(tmp_path / name)
    assert state_changes(before, repo_state()) == {}
    outs = sorted(_paths(stage["outs"]))
    for folder in results:
        files = [p for p in files_under(folder) if (folder / p).is_file()]
        assert files == outs + ["timings/demonstrate@cartpole.json"]
    for out in outs:  # the wall time goes to timings/, so the outputs are the same bytes
        assert (results[0] / out).read_bytes() == (results[1] / out).read_bytes(), out


# ------------------------------------------------------------------ 4. hand runs write only into their run dir

_SOURCE_DIRS = ("pipeline/", "zpolicy/", "tests/", "conf/", "ci/")
_NOT_WATCHED = (".venv/", ".venv-tools/", ".pytest_cache/", ".mypy_cache/", ".ruff_cache/", ".git/")


def repo_state() -> dict:
    """``git status`` of everything a stage could write into, with size and mtime of untracked files.

    Left out: the virtualenvs and caches, ``__pycache__`` (Python's own), the source folders
    (other people edit them while the tests run) and other stages' Hydra folders.
    """
    res = subprocess.run(["git", "status", "--porcelain", "--ignored", "--untracked-files=all"], cwd=ROOT,
                         capture_output=True, text=True, check=True)
    state = {}
    for line in res.stdout.splitlines():
        status, path = line[:2], line[3:]
        if path.startswith(_NOT_WATCHED) or "__pycache__/" in path or path.startswith(_SOURCE_DIRS):
            continue
        if path.startswith(("outputs/", "multirun/")) and not path.startswith("outputs/demonstrate/"):
            continue
        file = ROOT / path
        stat = file.stat() if file.is_file() else None
        state[path] = (status, stat and (stat.st_size, stat.st_mtime_ns))
    return state


def state_changes(before: dict, after: dict) -> dict:
    return {p: (before.get(p), after.get(p)) for p in set(before) | set(after) if before.get(p) != after.get(p)}


@pytest.fixture(scope="module")
def hand_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("hand") / "a"
    before = repo_state()
    res = run_here(["-m", "pipeline.stages.demonstrate", "exp=cartpole", f"hydra.run.dir={run_dir}"])
    return res, run_dir, state_changes(before, repo_state())


@pytest.mark.slow
def test_hand_run_writes_only_into_its_run_dir(hand_run):
    res, run_dir, changes = hand_run
    assert res.returncode == 0, res.stderr
    assert changes == {}, f"the hand run changed the repository: {changes}"
    assert set(files_under(run_dir)) == {"demo.npz", "demo.json", "timings.json", "demonstrate.log", ".claim", ".hydra",
                                         ".hydra/config.yaml", ".hydra/hydra.yaml", ".hydra/overrides.yaml"}
    summary = json.loads((run_dir / "demo.json").read_text())
    log = (run_dir / "demonstrate.log").read_text()
    assert f"demonstration (cartpole): return {summary['return']:.1f}, {summary['steps']} steps" in log, log
    assert re.search(r"demonstrate@cartpole: \d+\.\d s", log), log
    timing = json.loads((run_dir / "timings.json").read_text())
    assert timing["stage"] == "demonstrate@cartpole" and timing["seconds"] >= 0
    with np.load(run_dir / "demo.npz") as demo:
        assert int(demo["alive"].sum()) == summary["steps"]
        assert demo["e"].shape == demo["u_parts"].shape == (demo["alive"].size, 2)
    hydra_cfg = yaml.safe_load((run_dir / ".hydra" / "hydra.yaml").read_text())["hydra"]
    assert hydra_cfg["job"]["name"] == "demonstrate"
    assert yaml.safe_load((run_dir / ".hydra" / "overrides.yaml").read_text()) == ["exp=cartpole"]


@pytest.mark.slow
def test_second_run_into_the_same_dir_is_refused(hand_run):
    res, run_dir, _ = hand_run
    assert res.returncode == 0, res.stderr
    kept = {name: (run_dir / name).read_bytes() for name in files_under(run_dir) if (run_dir / name).is_file()}
    # seed=1 would change .hydra/overrides.yaml if the second run got as far as writing it
    again = run_here(["-m", "pipeline.stages.demonstrate", "exp=cartpole", "seed=1", f"hydra.run.dir={run_dir}"])
    assert again.returncode != 0
    assert str(run_dir) in one_error_line(again)
    assert {name: (run_dir / name).read_bytes() for name in files_under(run_dir)
            if (run_dir / name).is_file()} == kept


@pytest.mark.slow
def test_default_run_dir_is_timestamped_under_outputs():
    """Composed, not run (a run would write into the repository)."""
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        # the app names the job after the stage with this very override (pipeline.core.app.stage)
        cfg = compose(config_name="config", overrides=["exp=cartpole", "hydra.job.name=demonstrate"],
                      return_hydra_config=True)
    run_dir = str(cfg.hydra.run.dir)
    assert re.fullmatch(r"outputs/demonstrate/\d{4}-\d{2}-\d{2}_\d{2}-\d{2}-\d{2}", run_dir), run_dir
    sweep_dir = str(cfg.hydra.sweep.dir)
    assert re.fullmatch(r"multirun/demonstrate/\d{4}-\d{2}-\d{2}_\d{2}-\d{2}-\d{2}", sweep_dir), sweep_dir
    assert cfg.hydra.job.chdir is False  # relative paths stay relative to where the user ran it


# --------------------------------------------------------------------------- 5. byte-deterministic outputs


def _arrays():
    rng = np.random.default_rng(7)
    return {"theta": rng.normal(size=(3, 5)), "steps": np.arange(11, dtype=np.int64),
            "alive": rng.random(11) < 0.5, "scalar": np.float64(2.5)}


def test_npz_bytes_are_deterministic_and_round_trip(monkeypatch):
    first = npz_bytes(_arrays())
    assert npz_bytes(_arrays()) == first
    # a day later by the clock zipfile stamps entries with (zip timestamps have a 2 s resolution, so a wall-clock
    # stamp would differ now): the same bytes
    now = time.time()
    monkeypatch.setattr(time, "time", lambda: now + 86400.0)
    assert npz_bytes(_arrays()) == first
    with np.load(io.BytesIO(first), allow_pickle=False) as data:
        assert data.files == list(_arrays())  # the given order
        for name, value in _arrays().items():
            assert data[name].dtype == np.asarray(value).dtype
            np.testing.assert_array_equal(data[name], value)  # exact: a lossless format


def test_folder_writes_the_bytes_of_npz_bytes(tmp_path):
    out = Folder(tmp_path, declared=("a.npz", "b.json"))
    out.write_npz("a.npz", _arrays())
    assert (tmp_path / "a.npz").read_bytes() == npz_bytes(_arrays())
    out.write_json("b.json", {"x": np.float64(1.5), "n": np.int64(3), "bad": float("nan")})
    assert json.loads((tmp_path / "b.json").read_text()) == {"x": 1.5, "n": 3, "bad": None}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "b.json"]  # no temporary file left


def test_folder_refuses_undeclared_and_existing_outputs(tmp_path):
    out = Folder(tmp_path, declared=("summary.json",))
    with pytest.raises(RuntimeError, match="other.json is not a declared output"):
        out.write_json("other.json", {})
    assert not (tmp_path / "other.json").exists()
    (tmp_path / "summary.json").write_text("earlier")
    with pytest.raises(FileExistsError, match="summary.json"):
        out.check_fresh()
    with pytest.raises(FileExistsError, match="summary.json"):
        out.write_json("summary.json", {"new": 1})
    assert (tmp_path / "summary.json").read_text() == "earlier"


@pytest.mark.parametrize("content", [b"this is not an npz file" * 10, npz_bytes(_arrays())[:200]],
                         ids=["garbage", "truncated"])
def test_reading_a_corrupt_npz_names_the_file(tmp_path, content):
    (tmp_path / "demo.npz").write_bytes(content)
    with pytest.raises(ValueError, match=re.escape(str(tmp_path / "demo.npz"))):
        Folder(tmp_path).npz("demo.npz")


# ----------------------------------------------------------------------------------------- 6. shorthand


@pytest.mark.parametrize("argv, expanded", [
    (["learner.alpha=0"], ["cartpole.learners.reg.alpha=0"]),
    (["variant=unreg", "learner.alpha=0"], ["variant=unreg", "cartpole.learners.unreg.alpha=0"]),
    (["learner.alpha=0", "variant=unreg"], ["cartpole.learners.unreg.alpha=0", "variant=unreg"]),
    (["exp=robot", "learner.x=1"], ["exp=robot", "robot.learners.enac.x=1"]),
    (["+policy.sigma=1"], ["+cartpole.policy.sigma=1"]),
    (["exp=robot", "train.start=[2]"], ["exp=robot", "robot.train.start=[2]"]),
    (["seed=1"], ["seed=1"]),
    (["cartpole.learners.reg.alpha=1", "hydra.run.dir=x"], ["cartpole.learners.reg.alpha=1", "hydra.run.dir=x"]),
])
@pytest.mark.slow
def test_shorthand_expands_to_the_full_key(argv, expanded):
    assert expand_shorthand(argv)[0] == expanded


@pytest.mark.slow
def test_shorthand_remembers_what_was_typed():
    assert expand_shorthand(["learner.alpha=0", "seed=1"])[1] == {"cartpole.learners.reg.alpha": "learner.alpha"}


# ------------------------------------------------------------------------------------------------ 7. --help


@pytest.mark.slow
@pytest.mark.parametrize("stage", ["train", "render"])
def test_help_documents_the_choices_without_dumping_the_config(stage):
    res = run_here(["-m", f"pipeline.stages.{stage}", "--help"])
    assert res.returncode == 0, res.stderr
    for needle in ("exp=", "variant=", "learner.", "profile=", "+sweep="):
        assert needle in res.stdout, needle
    assert not re.search(r"^\s*trials_per_update:", res.stdout, re.MULTILINE), "--help dumps the config"
    # the experiments and their learners come from the registry, so a configured plant is listed by its YAML
    from pipeline import experiments

    for name in experiments.names():
        assert re.search(rf"^\s+{name} \(.*learners ", res.stdout, re.MULTILINE), name
    assert "cartpole (its own module; learners reg, unreg)" in res.stdout


# ------------------------------------------------------------------------------------------- 8. multirun


@pytest.mark.slow
def test_two_job_sweep_writes_one_folder_per_job_and_refuses_a_rerun(tmp_path):
    sweep = tmp_path / "sweep"
    args = ["-m", "pipeline.stages.train", "-m", "learner.alpha=0,0.01", "profile=smoke", "train.runs=1",
            "learner.updates=1", "workers=1", "progress=false", f"hydra.sweep.dir={sweep}"]
    res = run_here(args)
    assert res.returncode == 0, res.stderr[-3000:]
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert [p.name for p in jobs] == ["0", "1"]
    alphas = []
    for job in jobs:
        assert {"summary.json", "history.npz", "timings.json"} <= set(files_under(job))
        summary = json.loads((job / "summary.json").read_text())
        alphas.append(summary["learner"]["alpha"])
        assert summary["runs"] == 1 and summary["learner"]["updates"] == 1
        with np.load(job / "history.npz") as h:
            assert h["eval_reward"].shape == (1, 2)  # one run; before and after its one update
    assert alphas == [0.0, 0.01]
    kept = {p: p.read_bytes() for p in sweep.rglob("*") if p.is_file()}
    again = run_here(args)
    assert again.returncode != 0
    assert "already holds a sweep" in again.stderr
    assert {p: p.read_bytes() for p in sweep.rglob("*") if p.is_file()} == kept


# ---------------------------------------------------------------------------------- 9. experiment registry


def test_registry_lists_the_experiments_of_conf():
    assert experiments.names() == ["cartpole", "robot", "inverted_pendulum", "inverted_double_pendulum"]
    assert sorted(experiments.names()) == sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


def test_unknown_experiment_is_a_config_error():
    with pytest.raises(ConfigError, match=r"exp must be one of cartpole, robot, inverted_pendulum, "
                                          r"inverted_double_pendulum, got 'nope'.*experiment@nope"):
        experiments.get("nope")
    for reserved in ("base", "configured"):
        with pytest.raises(ConfigError, match="cannot name an experiment"):
            experiments.experiment_class(reserved)


@pytest.mark.parametrize("name", ["inverted_pendulum", "inverted_double_pendulum"])
@pytest.mark.slow
def test_a_configured_experiment_needs_no_module(name):
    from pipeline.experiments.configured import ConfiguredExperiment

    cls = experiments.get(name)
    assert issubclass(cls, ConfiguredExperiment) and cls.name == name
    assert importlib.util.find_spec(f"pipeline.experiments.{name}") is None
    section = yaml.safe_load((ROOT / "params.yaml").read_text())[name]
    exp = cls(cls.parse(section, name), 0)
    assert exp.plant.n_inputs == exp.controller.n_inputs == len(section["plant"]["inputs"])


@pytest.mark.parametrize("name", ["cartpole", "robot"])
def test_experiment_class_is_complete(name):
    cls = experiments.get(name)
    assert issubclass(cls, Experiment) and cls.name == name
    assert is_dataclass(cls.schema)
    assert {"plant", "policy", "learners", "demo", "imitate", "train"} <= set(cls.schema.__dataclass_fields__)
    assert len(cls.figures) >= 1 and all(isinstance(f, str) for f in cls.figures)
    for method in ("make_plant", "demonstrate", "render"):
        assert getattr(cls, method) is not getattr(Experiment, method), f"{name} does not implement {method}"
    # its config section in params.yaml parses with its schema
    section = yaml.safe_load((ROOT / "params.yaml").read_text())[name]
    assert isinstance(cls.parse(section, name), cls.schema)
