"""Hydra's compositions of ``conf/`` made once per process for the same inputs, each caller handed a new copy.

A process composes ``conf/`` with the same overrides more than once: a hand-run stage its check before Hydra
starts (:func:`pipeline.core.composition._precheck`, which composes exactly the overrides Hydra's run composes
next, ``hydra.job.name`` and the ``hydra.mode=RUN`` Hydra adds included) and then Hydra's run; Hydra's basic
sweeper each job of a sweep twice (its check of the batch, then the launch); the learner shorthand its default
learner and then the run; a test process hundreds of times. :func:`install` wraps Hydra's
``ConfigLoaderImpl.load_configuration``: a composition is kept, pickled, and the next one with the same inputs is
unpickled from those bytes (a new object every time, about a fourteenth of the cost of composing: 10 against
140 ms), never one handed out before.

The inputs, all in the key: the config name, the overrides, the run mode, ``validate_sweep_overrides``, the
search path, the working directory (``hydra.runtime.cwd``), every environment variable (``hydra.job.env_copy``
copies some), the job name Hydra falls back on, Hydra's version base, and the bytes of every file of ``conf/``
(about 1 ms to read them all). Only compositions whose file sources are all ``conf/`` itself are kept (the other
sources are Hydra's packaged configs and its ConfigStore, fixed once Hydra's plugins are loaded); a ``--config-dir``
of the user's, or DVC's Hydra mode on ``params.yaml``, composes as Hydra does. ``from_shell`` is not in the key:
it only words the error of a refused override, and a composition that fails is not kept (its error is Hydra's,
every time), nor is one that cannot be pickled (in a submitit or joblib worker, a launcher plugin's config
classes may be imported anew, and pickle refuses a class that is not the one its module names). At most
:data:`KEEP` compositions are kept, the least recently used dropped first.

``tests/test_composition_cache.py`` holds a kept composition to Hydra's own (same YAML, same flags), and counts
the compositions Hydra really makes for a hand run, a sweep and an edited ``conf/``.
"""

from __future__ import annotations

import collections
import hashlib
import os
import pickle
from pathlib import Path
from typing import Any

KEEP = 64  # compositions kept per process (a pickled one is about 60 KB)

_kept: collections.OrderedDict = collections.OrderedDict()  # key -> pickled DictConfig
_ORIGINAL: dict = {}  # Hydra's own ConfigLoaderImpl.load_configuration, before install()


def install(conf: Path) -> None:
    """Keep Hydra's compositions of ``conf`` (a folder) in this process; calling it again does nothing."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    if _ORIGINAL:
        return
    own = ConfigLoaderImpl.load_configuration
    _ORIGINAL["load_configuration"] = own
    conf_dir = str(Path(conf).resolve())

    def load_configuration(loader: Any, config_name: Any, overrides: Any, run_mode: Any, from_shell: bool = True,
                           validate_sweep_overrides: bool = True) -> Any:
        key = _key(loader, conf, conf_dir, config_name, overrides, run_mode, validate_sweep_overrides)
        if key is not None and key in _kept:
            _kept.move_to_end(key)
            return pickle.loads(_kept[key])  # noqa: S301  (bytes this process pickled itself)
        cfg = own(loader, config_name, overrides, run_mode, from_shell, validate_sweep_overrides)
        if key is not None:
            try:
                _kept[key] = pickle.dumps(cfg, pickle.HIGHEST_PROTOCOL)  # before any caller changes it
            except (pickle.PicklingError, TypeError, AttributeError):
                pass  # a launcher's worker whose plugin's config classes were imported anew: not kept
            while len(_kept) > KEEP:
                _kept.popitem(last=False)
        return cfg

    load_configuration.__doc__ = own.__doc__
    ConfigLoaderImpl.load_configuration = load_configuration  # type: ignore[method-assign, assignment]


def clear() -> None:
    """Forget every kept composition (the next ones are composed by Hydra again)."""
    _kept.clear()


def _key(loader: Any, conf: Path, conf_dir: str, config_name: Any, overrides: Any, run_mode: Any,
         validate: bool) -> tuple | None:
    """Everything a composition reads, or None where a file source is not ``conf`` (then nothing is kept)."""
    from hydra import version
    from hydra.core.utils import JobRuntime

    search_path = tuple((p.provider, p.path) for p in loader.config_search_path.get_path())
    # a folder is given as a path or a file:// URL; pkg:// and structured:// are Hydra's packaged configs
    files = [path.removeprefix("file://") for _, path in search_path
             if path is not None and not path.startswith(("pkg://", "structured://"))]
    if not files or any(os.path.realpath(path) != conf_dir for path in files):
        return None
    try:
        job_name = JobRuntime.instance().get("name")
    except KeyError:
        job_name = None
    return (config_name, tuple(overrides), str(run_mode), validate, search_path, os.getcwd(),
            tuple(sorted(os.environ.items())), job_name, str(version.getbase()), _signature(conf))


def _signature(conf: Path) -> bytes:
    """A digest of the names and bytes of every file under ``conf``."""
    digest = hashlib.blake2b(digest_size=16)
    for folder, dirs, names in os.walk(conf):
        dirs.sort()
        for name in sorted(names):
            path = os.path.join(folder, name)
            with open(path, "rb") as fh:
                data = fh.read()
            digest.update(os.path.relpath(path, conf).encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return digest.digest()
