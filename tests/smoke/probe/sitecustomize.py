"""A probe of what a pipeline stage really reads: put this folder on PYTHONPATH (tests/smoke/smoke_run.py).

Active only in a process started as ``python -m pipeline.stages.<stage>`` with ``ZPOLICY_PROBE_DIR`` set.
At exit it writes ``<ZPOLICY_PROBE_DIR>/<pid>.json``:

- ``modules``: the files of every loaded module under ``zpolicy/`` and ``pipeline/``;
- ``opened``: every file opened for reading (Python's ``open`` audit event, and the MuJoCo loaders,
  which open their model file in C);
- ``params``: every config key the typed config handed out to the stage (an attribute read on the
  dataclass objects that :func:`pipeline.core.config.typed` built, leaves only, once the config is typed
  and checked: the checks read every key of a section and decide nothing else), and the top-level
  keys read from the raw ``Run.params`` mapping.
"""

from __future__ import annotations

import atexit
import dataclasses
import json
import os
import sys


def _stage_module():
    argv = list(getattr(sys, "orig_argv", []))
    if "-m" in argv and argv.index("-m") + 1 < len(argv) and argv[argv.index("-m") + 1].startswith("pipeline.stages."):
        return argv
    return None


def _install(out_dir: str, argv: list) -> None:
    opened: set = set()
    read: set = set()
    paths: dict = {}   # id(config object) -> (key path, the object, kept alive so that ids stay unique)
    patched: set = set()
    active = []        # non-empty once the stage's config is typed: reads while checking it do not count

    def audit(event, args):
        if event != "open" or not isinstance(args[0], (str, bytes, os.PathLike)):
            return
        path, mode, flags = args
        if mode is not None and any(c in mode for c in "wxa+"):
            return
        if mode is None and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
            return
        opened.add(os.path.abspath(os.fsdecode(path)))

    sys.addaudithook(audit)

    import pipeline  # noqa: F401  (first: the numerical pin, before numpy loads)
    import mujoco
    import pipeline.core.config as config

    for cls, name in ((mujoco.MjModel, "from_xml_path"), (mujoco.MjModel, "from_binary_path"),
                      (mujoco.MjSpec, "from_file")):
        original = getattr(cls, name)

        def loader(path, *args, _original=original, **kwargs):
            opened.add(os.path.abspath(os.fsdecode(path)))
            return _original(path, *args, **kwargs)

        setattr(cls, name, staticmethod(loader))

    def is_config(value) -> bool:
        if isinstance(value, dict):
            return bool(value) and all(id(v) in paths for v in value.values())
        return id(value) in paths

    def instrument(cls) -> None:
        if cls in patched:
            return
        patched.add(cls)
        fields = {f.name for f in dataclasses.fields(cls)}
        original = cls.__getattribute__

        def getattribute(self, name, _original=original, _fields=fields):
            value = _original(self, name)
            if name in _fields:
                entry = paths.get(id(self))
                if active and entry is not None and entry[1] is self and not is_config(value):
                    read.add(f"{entry[0]}.{name}" if entry[0] else name)
            return value

        cls.__getattribute__ = getattribute

    typed = config.typed

    def recording_typed(cls, node, path):
        obj = typed(cls, node, path)
        if dataclasses.is_dataclass(obj):
            paths[id(obj)] = ("" if path in ("", "<root>") else path, obj)
            instrument(type(obj))
        return obj

    config.typed = recording_typed

    class RecordingParams(dict):
        """``Run.params``: a raw mapping; every top-level key handed out counts as read."""

        def __getitem__(self, key):
            read.add(str(key))
            return super().__getitem__(key)

        def get(self, key, default=None):
            read.add(str(key))
            return super().get(key, default)

        def items(self):
            read.update(map(str, self))
            return super().items()

    import pipeline.core.app as app

    prepare = app._prepare

    def recording_prepare(*args, **kwargs):
        run = prepare(*args, **kwargs)
        active.append(True)
        if run is not None:
            run.params = RecordingParams(run.params)
        return run

    app._prepare = recording_prepare

    def dump() -> None:
        modules = sorted({os.path.abspath(m.__file__) for m in list(sys.modules.values())
                          if isinstance(getattr(m, "__file__", None), str)})
        record = {"argv": argv, "cwd": os.getcwd(), "modules": modules, "opened": sorted(opened),
                  "params": sorted(read)}
        with open(os.path.join(out_dir, f"{os.getpid()}.json"), "w", encoding="utf-8") as fh:
            json.dump(record, fh, indent=1)

    atexit.register(dump)


_argv = _stage_module()
if os.environ.get("ZPOLICY_PROBE_DIR") and _argv is not None:
    _install(os.environ["ZPOLICY_PROBE_DIR"], _argv)
