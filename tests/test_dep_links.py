"""deps/<group>/: the folders of links that dvc.yaml names as each stage group's code (deps/README.md).

What the links must link (exactly the files a group's stages import) is tests/smoke/test_dvc_deps.py's, on a
probed smoke run; here: every entry is a relative link at its target's path to a file of the code, dvc.yaml
names each folder in its own group and nowhere else, and a broken folder is found and refused in one line.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, SMOKE, run_in_process
from pipeline.core import dep_links


def test_the_repositorys_links_stand_for_the_code():
    assert dep_links.problems(ROOT) == []
    links = [p for p in (ROOT / "deps").rglob("*") if p.is_symlink()]
    assert len(links) > 20 * 20, "deps/ links fewer files than its groups import"


def test_dvc_yaml_names_each_folder_in_its_own_group_only():
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    named = {}
    for group, stage in stages.items():
        body = stage.get("do", stage)
        folders = [d for d in body.get("deps", []) if isinstance(d, str) and d.startswith("deps/")]
        assert folders == [f"deps/{group}"], f"{group}: its code deps must be deps/{group}, got {folders}"
        named[group] = folders[0]
        code = [d for d in body["deps"] if isinstance(d, str) and d.startswith(("zpolicy/", "pipeline/"))]
        assert all("${" in d for d in code), f"{group}: a module every item imports belongs in deps/{group}: {code}"
    folders = {p.name for p in (ROOT / "deps").iterdir() if p.is_dir()}
    assert folders == set(named), f"folders of deps/ that no group names: {sorted(folders - set(named))}"


def _checkout(tmp_path: Path) -> Path:
    """A root with the code files and a deps/ folder of one group linking two of them."""
    for rel in ("zpolicy/policy.py", "pipeline/core/io.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("# a module\n")
        link = tmp_path / "deps" / "train" / rel
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(os.path.relpath(tmp_path / rel, link.parent))
    (tmp_path / "deps" / "README.md").write_text("# deps/\n")
    return tmp_path


def test_a_folder_of_good_links_has_no_problem(tmp_path):
    assert dep_links.problems(_checkout(tmp_path)) == []


@pytest.mark.parametrize("damage, expected", [
    ("text", "deps/train/zpolicy/policy.py is no symbolic link: this checkout has none"),
    ("absolute", "deps/train/zpolicy/policy.py must be a relative link to a file of zpolicy/ or pipeline/"),
    ("elsewhere", "deps/train/zpolicy/policy.py links to ../../../pipeline/core/io.py, not to zpolicy/policy.py"),
    ("broken", "deps/train/zpolicy/policy.py links to zpolicy/policy.py, which does not exist"),
    ("outside", "deps/train/docs/x.md must be a relative link to a file of zpolicy/ or pipeline/"),
    ("folder", "deps/train/zpolicy/plants links to a folder: link each file"),
    ("no deps", "deps/ is missing"),
])
def test_each_way_a_folder_can_be_wrong_is_named(tmp_path, damage, expected):
    root = _checkout(tmp_path)
    link = root / "deps" / "train" / "zpolicy" / "policy.py"
    if damage == "text":  # what git checks out where it makes no links
        link.unlink()
        link.write_text("../../../zpolicy/policy.py")
    elif damage == "absolute":
        link.unlink()
        link.symlink_to(root / "zpolicy" / "policy.py")
    elif damage == "elsewhere":
        link.unlink()
        link.symlink_to("../../../pipeline/core/io.py")
    elif damage == "broken":
        (root / "zpolicy" / "policy.py").unlink()
    elif damage == "outside":
        (root / "docs").mkdir()
        (root / "docs" / "x.md").write_text("x\n")
        (root / "deps" / "train" / "docs").mkdir()
        (root / "deps" / "train" / "docs" / "x.md").symlink_to("../../../docs/x.md")
    elif damage == "folder":
        (root / "zpolicy" / "plants").mkdir()
        (root / "deps" / "train" / "zpolicy" / "plants").symlink_to("../../../zpolicy/plants")
    else:
        shutil.rmtree(root / "deps")
    found = dep_links.problems(root)
    assert len(found) == 1 and found[0].startswith(expected), found


@pytest.mark.slow
def test_a_stage_run_by_dvc_refuses_a_checkout_without_links_in_one_line(tmp_path):
    root = _checkout(tmp_path / "root")
    link = root / "deps" / "train" / "zpolicy" / "policy.py"
    link.unlink()
    link.write_text("../../../zpolicy/policy.py")
    res = run_in_process(["-m", "pipeline.stages.demonstrate", *SMOKE, f"out_dir={tmp_path / 'out'}"],
                         extra_env={"DVC_ROOT": str(root)})
    assert res.returncode == 1, res.stderr
    assert res.stderr.strip().splitlines() == [
        "error: demonstrate: deps/train/zpolicy/policy.py is no symbolic link: this checkout has none (git config "
        "core.symlinks true, then check out again), and DVC would hash it instead of the module it stands for "
        "(HYDRA_FULL_ERROR=1 shows the traceback)"], res.stderr
    assert not (tmp_path / "out").exists()
