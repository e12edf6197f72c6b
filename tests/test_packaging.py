"""The library installs alone (issue 13, item 4): the wheel holds zpolicy only, with numpy, scipy and
mujoco as its only unconditional requirements, its MJCF files and py.typed; pipeline/ is not in it."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

from pipeline.core.app import ROOT


def uv() -> str:
    """The uv the Makefile uses: one on PATH, else the one it bootstraps into .venv-tools/."""
    found = shutil.which("uv") or str(ROOT / ".venv-tools" / "bin" / "uv")
    assert Path(found).exists(), "no uv on PATH and none in .venv-tools/ (make setup bootstraps it)"
    return found


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run([uv(), "build", "--wheel", "--out-dir", str(out), str(ROOT)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    (path,) = out.glob("zpolicy-*.whl")
    return zipfile.ZipFile(path)


@pytest.mark.slow
def test_the_wheel_requires_numpy_scipy_and_mujoco_only(wheel):
    meta_name = next(n for n in wheel.namelist() if n.endswith(".dist-info/METADATA"))
    meta = Parser().parsestr(wheel.read(meta_name).decode())
    requires = meta.get_all("Requires-Dist") or []
    unconditional = sorted(r.split(">")[0].split("<")[0].split("=")[0].strip() for r in requires if "extra ==" not in r)
    assert unconditional == ["mujoco", "numpy", "scipy"]
    extras = {r.split("extra ==")[1].strip().strip("'\"") for r in requires if "extra ==" in r}
    assert extras == {"analysis", "gym", "progress", "slurm", "video"}
    assert [r for r in requires if r.startswith("gymnasium")] and all("extra == \"gym\"" in r.replace("'", '"')
                                                                    for r in requires if r.startswith("gymnasium"))
    assert not any(n in r for r in requires if "extra ==" not in r for n in ("dvc", "hydra", "pandas", "matplotlib"))


@pytest.mark.slow
def test_the_wheel_holds_the_library_its_models_and_py_typed_but_not_the_pipeline(wheel):
    names = wheel.namelist()
    assert "zpolicy/py.typed" in names
    assert {"zpolicy/plants/cartpole/cartpole.xml",
            "zpolicy/plants/ball_interception/ball_interception.xml"} <= set(names)
    assert not [n for n in names if n.startswith(("pipeline/", "tests/", "ci/", "conf/"))]
