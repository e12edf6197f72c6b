"""The code deps of each DVC stage group, ``deps/<group>/``: folders of relative symbolic links (deps/README.md).

``deps/train/zpolicy/policy.py`` links to ``zpolicy/policy.py``: each folder mirrors, link by link, exactly the
files of ``zpolicy/`` and ``pipeline/`` that the group's stages import and open, and ``dvc.yaml`` names the folder
as one dep. DVC hashes the files behind the links, so an edited module makes stale exactly the groups that link
it, and ``dvc.lock`` holds one entry for them instead of one per file (tests/smoke/test_dvc_deps.py holds the
links to what the stages import). A checkout without symbolic links (git's ``core.symlinks=false``) has small
text files in their place, which DVC would hash instead of the modules: :func:`problems` finds that, and every
stage that DVC runs and ``python -m pipeline.tools.compose --check`` (``make repro``) refuse to go on.
"""

from __future__ import annotations

import os
from pathlib import Path

FOLDER = "deps"
CODE = ("zpolicy", "pipeline")
README = "README.md"


def problems(root: Path) -> list[str]:
    """Why ``root/deps/`` does not stand for the code it links (an empty list when it does).

    Each entry of a group's folder must be a relative symbolic link at the path of its target (``deps/<group>/<path>``
    links to ``<path>``), to an existing file of ``zpolicy/`` or ``pipeline/``.
    """
    root = Path(root)
    folder = root / FOLDER
    if not folder.is_dir():
        return [f"{FOLDER}/ is missing: dvc.yaml's code deps are its folders of links (deps/README.md)"]
    found = []
    for here, dirs, files in os.walk(folder):  # links to folders are not followed: listed, then refused
        dirs.sort()
        for name in [d for d in dirs if (Path(here) / d).is_symlink()]:
            found.append(f"{FOLDER}/{(Path(here) / name).relative_to(folder).as_posix()} links to a folder: link "
                         "each file")
        for name in sorted(files):
            path = Path(here) / name
            rel = path.relative_to(folder).as_posix()
            if rel == README:
                continue
            target = rel.partition("/")[2]  # deps/<group>/<target>
            if not path.is_symlink():
                found.append(f"{FOLDER}/{rel} is no symbolic link: this checkout has none (git config core.symlinks "
                             "true, then check out again), and DVC would hash it instead of the module it stands for")
            elif os.path.isabs(os.readlink(path)) or not target.startswith(tuple(f"{c}/" for c in CODE)):
                found.append(f"{FOLDER}/{rel} must be a relative link to a file of zpolicy/ or pipeline/")
            elif Path(os.path.normpath(path.parent / os.readlink(path))) != root / target:
                found.append(f"{FOLDER}/{rel} links to {os.readlink(path)}, not to {target}")
            elif not (root / target).is_file():
                found.append(f"{FOLDER}/{rel} links to {target}, which does not exist (remove the link)")
    return found
