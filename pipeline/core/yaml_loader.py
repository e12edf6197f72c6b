"""OmegaConf's YAML loading on libyaml's parser, each text loaded once per process: the same configs, sooner.

Every composition reads its YAML files (``conf/``, or ``params.yaml`` under DVC, and Hydra's own) through
``OmegaConf.load``, about 22 files a composition, and a process composes often (a stage its check before Hydra
starts, which Hydra's run reuses, and the shorthand's default learner; :mod:`pipeline.core.app`; a test process
hundreds of times). OmegaConf parses them with PyYAML's pure-Python loader and then builds a ``DictConfig`` of the
result. :func:`install` changes two things:

- OmegaConf's loader class parses with libyaml (:class:`_LibyamlLoader`: OmegaConf's own loader class, its float
  resolver, its duplicate-key check, no timestamps, its constructors, with libyaml's parser in place of PyYAML's
  reader, scanner, parser and composer);
- ``OmegaConf.load`` builds the ``DictConfig`` (or ``ListConfig``) of each distinct text once per process, keeps it
  pickled and hands out a new one unpickled from those bytes (about a fifth of the cost of a deep copy, which is
  about half the cost of building it), never one it handed out before.

A text libyaml refuses (malformed YAML, a duplicate key) or that PyYAML's reader would refuse (a non-printable
character, which libyaml lets through) is loaded by OmegaConf's own loader from a stream of the same name, so its
error is OmegaConf's word for word, the file named as OmegaConf names it. Nothing that fails is kept. Without
libyaml (a PyYAML built without it) :func:`install` changes nothing.

``tests/test_yaml_loader.py`` holds the two to the same objects on every YAML file of the repository and Hydra's,
to the same configs and compositions, and to the same errors on malformed texts and files.
"""

from __future__ import annotations

import io
import os
import pathlib
import pickle
from typing import Any

_ORIGINAL: dict = {}  # OmegaConf's own "get_yaml_loader" and "load", before install()


def install() -> None:
    """Make ``OmegaConf.load`` and ``OmegaConf.create(<YAML text>)`` load with libyaml, once a text (once)."""
    import yaml
    from omegaconf import OmegaConf, _utils

    if _ORIGINAL or not getattr(yaml, "__with_libyaml__", False):
        return
    _ORIGINAL.update(get_yaml_loader=_utils.get_yaml_loader, load=OmegaConf.load)
    loader = _libyaml_loader(_utils.get_yaml_loader())
    _utils.get_yaml_loader = lambda: loader  # OmegaConf.load and .create look it up on every call
    OmegaConf.load = staticmethod(_cached_load(OmegaConf.load))  # type: ignore[method-assign]  # Hydra calls it so


def omegaconf_loader() -> Any:
    """OmegaConf's own loader class (PyYAML's pure-Python parser), installed or not."""
    from omegaconf import _utils

    return _ORIGINAL.get("get_yaml_loader", _utils.get_yaml_loader)()


def omegaconf_load() -> Any:
    """OmegaConf's own ``OmegaConf.load`` (loading with what ``get_yaml_loader`` returns), installed or not."""
    from omegaconf import OmegaConf

    return _ORIGINAL.get("load", OmegaConf.load)


def _stream(text: Any, name: str) -> io.IOBase:
    """``text`` as a stream named ``name``: PyYAML's reader names a stream's errors by its ``name``."""
    stream = io.BytesIO(text) if isinstance(text, bytes) else io.StringIO(text)
    stream.name = name  # type: ignore[attr-defined]  # an attribute of this instance, as a file's name is
    return stream


def _cached_load(load: Any) -> Any:
    """``OmegaConf.load`` (``load``) building the config of each distinct text once and handing out copies."""
    made: dict = {}  # text -> the config OmegaConf.load makes of it, pickled (each call unpickles a new one)

    def cached_load(file_: Any) -> Any:
        if isinstance(file_, (str, pathlib.Path)):  # opened as OmegaConf.load opens it: the same errors
            with io.open(os.path.abspath(file_), "r", encoding="utf-8") as fh:
                return cached_load(fh)
        if not getattr(file_, "read", None):
            return load(file_)  # OmegaConf's TypeError
        text = file_.read()
        if text not in made:
            made[text] = pickle.dumps(load(_stream(text, getattr(file_, "name", "<file>"))), pickle.HIGHEST_PROTOCOL)
        return pickle.loads(made[text])  # noqa: S301  (bytes this process pickled itself)

    cached_load.__doc__ = load.__doc__
    return cached_load


def _libyaml_loader(own: type) -> type:
    """A subclass of OmegaConf's loader class ``own`` that parses with libyaml (each text parsed once per process
    already: :func:`_cached_load` keeps what ``OmegaConf.load`` made of it)."""
    import yaml
    from yaml.constructor import SafeConstructor
    from yaml.cyaml import CParser
    from yaml.reader import Reader
    from yaml.resolver import Resolver

    class _LibyamlLoader(CParser, own):  # type: ignore[misc, valid-type]  # CParser first: libyaml parses
        def __init__(self, stream: Any) -> None:
            given_text = isinstance(stream, (str, bytes))
            self._text = stream if given_text else stream.read()
            self._name = None if given_text else getattr(stream, "name", "<file>")  # what PyYAML's reader calls it
            CParser.__init__(self, self._text)
            SafeConstructor.__init__(self)
            Resolver.__init__(self)

        def get_single_data(self) -> Any:
            if isinstance(self._text, str) and Reader.NON_PRINTABLE.search(self._text):
                return self._own_load()
            try:
                return super().get_single_data()
            except yaml.YAMLError:
                return self._own_load()  # OmegaConf's own loader raises its own error

        def _own_load(self) -> Any:
            loader = own(self._text if self._name is None else _stream(self._text, self._name))
            try:
                return loader.get_single_data()
            finally:
                loader.dispose()

    return _LibyamlLoader
