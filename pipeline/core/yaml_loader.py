"""OmegaConf's YAML loader on libyaml's parser, each text parsed once per process: the same configs, sooner.

Every composition reads its YAML files (``conf/``, or ``params.yaml`` under DVC, and Hydra's own) through
``OmegaConf.load``, which parses them with PyYAML's pure-Python loader: about 40% of a composition, and a stage
composes three times (its check before Hydra starts, Hydra's probe of its mode, Hydra's run;
:mod:`pipeline.core.app`). :func:`install` makes OmegaConf parse with :class:`_CachedLoader` instead: OmegaConf's
own loader class (its float resolver, its duplicate-key check, no timestamps, its constructors) with libyaml's
parser in place of PyYAML's reader, scanner, parser and composer, and each distinct text parsed once per process
and handed out as a fresh copy. A text libyaml refuses (malformed YAML, a duplicate key) or that PyYAML's reader
would refuse (a non-printable character, which libyaml lets through) is loaded by OmegaConf's own loader, so its
error is OmegaConf's word for word. Without libyaml (a PyYAML built without it) :func:`install` changes nothing.

``tests/test_yaml_loader.py`` holds the two loaders to the same objects on every YAML file of the repository and
Hydra's, and to the same errors on malformed ones.
"""

from __future__ import annotations

import copy
from typing import Any

_ORIGINAL: list = []  # omegaconf._utils.get_yaml_loader before install()


def install() -> None:
    """Make ``OmegaConf.load`` and ``OmegaConf.create(<YAML text>)`` parse with :class:`_CachedLoader` (once)."""
    import yaml
    from omegaconf import _utils

    if _ORIGINAL or not getattr(yaml, "__with_libyaml__", False):
        return
    _ORIGINAL.append(_utils.get_yaml_loader)
    loader = _cached_loader(_utils.get_yaml_loader())
    _utils.get_yaml_loader = lambda: loader  # OmegaConf.load and .create look it up on every call


def omegaconf_loader() -> Any:
    """OmegaConf's own loader class (PyYAML's pure-Python parser), installed or not."""
    from omegaconf import _utils

    return (_ORIGINAL[0] if _ORIGINAL else _utils.get_yaml_loader)()


def _cached_loader(own: type) -> type:
    """A subclass of OmegaConf's loader class ``own`` that parses with libyaml and remembers what it parsed."""
    import yaml
    from yaml.constructor import SafeConstructor
    from yaml.cyaml import CParser
    from yaml.reader import Reader
    from yaml.resolver import Resolver

    parsed: dict = {}  # text -> the object OmegaConf's loader makes of it

    class _CachedLoader(CParser, own):  # type: ignore[misc, valid-type]  # CParser first: libyaml parses
        def __init__(self, stream: Any) -> None:
            self._text = stream if isinstance(stream, (str, bytes)) else stream.read()
            CParser.__init__(self, self._text)
            SafeConstructor.__init__(self)
            Resolver.__init__(self)

        def get_single_data(self) -> Any:
            text = self._text
            if text not in parsed:
                if isinstance(text, str) and Reader.NON_PRINTABLE.search(text):
                    return _own_load(text)
                try:
                    parsed[text] = super().get_single_data()
                except yaml.YAMLError:
                    return _own_load(text)  # OmegaConf's own loader raises its own error
            return copy.deepcopy(parsed[text])

    def _own_load(text: Any) -> Any:
        loader = own(text)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()

    return _CachedLoader
