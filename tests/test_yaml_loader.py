"""pipeline.core.yaml_loader reads what OmegaConf's own loading reads, and fails where and as it fails.

Each comparison is of the Python objects the two loaders make (their ``repr``, so that 1, 1.0 and True differ)
and of the configs ``OmegaConf.load`` makes, on every YAML file of the repository and of Hydra's package, on texts
that pick out YAML 1.1's corners, and on malformed texts and files (the same exception type and message, the
file named alike).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import hydra
import pytest
import yaml
from omegaconf import OmegaConf, _utils

import pipeline.core.composition  # noqa: F401  (installs the loader, as every stage and tool does)
from conftest import ROOT
from pipeline.core import yaml_loader

OWN = yaml_loader.omegaconf_loader()


def _own_loading(monkeypatch) -> None:
    """OmegaConf's own loader class and its own ``OmegaConf.load`` (no cache) for the rest of the test."""
    monkeypatch.setattr(_utils, "get_yaml_loader", lambda: OWN)
    monkeypatch.setattr(OmegaConf, "load", staticmethod(yaml_loader.omegaconf_load()))


def _ours(text):
    return yaml.load(text, Loader=_utils.get_yaml_loader())  # noqa: S506  (OmegaConf's loader class, installed)


def _own(text):
    return yaml.load(text, Loader=OWN)  # noqa: S506  (OmegaConf's own loader class)


def _yaml_files() -> list[Path]:
    """The repository's YAML files (tracked, or untracked and not ignored) and those of Hydra's package."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "--", "*.yaml",
                             "*.yml"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split("\0")
    ours = [ROOT / rel for rel in filter(None, listed) if (ROOT / rel).is_file()]
    return sorted(ours) + sorted(Path(hydra.__file__).parent.rglob("*.yaml"))


def test_the_installed_loader_parses_with_libyaml():
    loader = _utils.get_yaml_loader()
    assert yaml.__with_libyaml__, "PyYAML without libyaml: the loader is OmegaConf's own, untested here"
    assert loader.__mro__[1:3] == (yaml.cyaml.CParser, loader.__mro__[2]), loader.__mro__  # libyaml parses
    assert (loader.__mro__[2].__module__, loader.__mro__[2].__name__) == ("omegaconf._utils", "OmegaConfLoader")
    load = OmegaConf.load
    assert load is not yaml_loader.omegaconf_load()
    yaml_loader.install()  # a second install changes nothing
    assert _utils.get_yaml_loader() is loader and OmegaConf.load is load


@pytest.mark.slow
def test_every_yaml_file_of_the_repository_and_of_hydra_loads_to_the_same_objects():
    files = _yaml_files()
    assert len([p for p in files if (ROOT / "conf") in p.parents]) >= 20 and (ROOT / "params.yaml") in files
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert repr(_ours(text)) == repr(_own(text)), path


@pytest.mark.parametrize("text", [
    "a: 1\nb: 1.0\nc: 1e-3\nd: 1_000\ne: .inf\nf: -.Inf\ng: .nan\nh: 0o17\ni: 010\nj: 0x1f\nk: 1:30\nl: 1.5e3\n",
    "a: yes\nb: no\nc: on\nd: off\ne: true\nf: False\ng: ~\nh: null\ni: ''\nj: 'null'\n",
    "day: 2001-12-14\nstamp: 2001-12-14t21:59:43.10-05:00\n",  # OmegaConf drops the timestamp resolver: strings
    "base: &b {x: 1, y: [1, 2]}\nderived:\n  <<: *b\n  y: 3\nalias: *b\n",
    "text: |\n  two\n  lines\nfolded: >\n  one\n  line\nquoted: \"tab\\there\"\nunicode: ünïcödé ✓\n",
    "path: !!python/object/apply:pathlib.Path [a, b]\n",
    "- 1\n- [2, 3]\n- {a: b}\n",
    "just a string",
    "",
    "key: ${interpolation.of:1,2}\n'${quoted}': ???\n",
])
def test_yaml_corners_load_to_the_same_objects(text):
    assert repr(_ours(text)) == repr(_own(text))


MALFORMED = [
    "a: 1\na: 2\n",                    # OmegaConf's duplicate-key check
    "a:\n  b: 1\n  b: 2\n",
    "a: [1, 2\n",                      # unclosed flow sequence
    "a: b: c\n",                       # a mapping value where none is allowed
    "a:\n\tb: 1\n",                    # a tab as indentation
    "bell: \x07\n",                    # a non-printable character (libyaml would let it through)
    "a: *undefined\n",
    "--- 1\n--- 2\n",                  # two documents
]


@pytest.mark.parametrize("text", MALFORMED)
def test_a_malformed_text_fails_with_omegaconfs_own_error(text):
    with pytest.raises(yaml.YAMLError) as own:
        _own(text)
    with pytest.raises(yaml.YAMLError) as ours:
        _ours(text)
    assert (type(ours.value), str(ours.value)) == (type(own.value), str(own.value))


def test_each_load_hands_out_a_fresh_copy():
    text = "a: {b: [1, 2]}\n"
    first = _ours(text)
    first["a"]["b"].append(3)
    assert _ours(text) == {"a": {"b": [1, 2]}}


def test_each_omegaconf_load_hands_out_a_fresh_config(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("a: {b: [1, 2]}\nc: ${a.b}\n")
    first = OmegaConf.load(path)
    first.a.b.append(3)
    first.d = 4
    OmegaConf.set_readonly(first, True)
    second = OmegaConf.load(path)
    assert second is not first and OmegaConf.to_container(second) == {"a": {"b": [1, 2]}, "c": "${a.b}"}
    assert not OmegaConf.is_readonly(second) and second.c == [1, 2]
    second.a.b.append(5)  # writable, and no change reaches a third
    assert OmegaConf.to_container(OmegaConf.load(path))["a"] == {"b": [1, 2]}


def _made_of(path: Path) -> tuple:
    """What ``OmegaConf.load(path)`` gives: the config (type, metadata, contents) or the error (type, message)."""
    try:
        config = OmegaConf.load(path)
    except Exception as err:  # noqa: BLE001  (a file OmegaConf refuses, a workflow's ${{ }} say: refused alike)
        return type(err), str(err)
    return type(config), config._metadata, repr(OmegaConf.to_container(config))  # noqa: SLF001


@pytest.mark.slow
def test_every_yaml_file_of_the_repository_and_of_hydra_makes_the_same_config(monkeypatch):
    files = _yaml_files()
    ours = [_made_of(path) for path in files]
    assert sum(len(made) == 3 for made in ours) >= 100, "fewer configs made than the repository holds"
    _own_loading(monkeypatch)
    for path, made in zip(files, ours):
        assert made == _made_of(path), path


@pytest.mark.parametrize("text", MALFORMED)
def test_a_malformed_file_fails_with_omegaconfs_own_error_naming_the_file(text, tmp_path, monkeypatch):
    path = tmp_path / "malformed.yaml"
    path.write_text(text, encoding="utf-8")

    def errors() -> list:
        found = []
        for how in ("path", "stream"):
            with pytest.raises(yaml.YAMLError) as err:
                if how == "path":
                    OmegaConf.load(path)
                else:
                    with open(path, encoding="utf-8") as fh:
                        fh.read(512)  # as Hydra reads a file's header before loading it
                        fh.seek(0)
                        OmegaConf.load(fh)
            found.append((type(err.value), str(err.value)))
        return found

    ours = errors()
    assert all(str(path) in message for _, message in ours), ours
    _own_loading(monkeypatch)
    assert ours == errors()


@pytest.mark.slow
def test_omegaconf_load_of_a_file_and_of_a_stream_give_what_omegaconfs_own_loader_gives(monkeypatch):
    path = ROOT / "params.yaml"
    ours = [OmegaConf.to_yaml(OmegaConf.load(path))]
    with open(path, encoding="utf-8") as fh:
        fh.read(512)  # as Hydra reads a file's header before loading it
        fh.seek(0)
        ours.append(OmegaConf.to_yaml(OmegaConf.load(fh)))
    _own_loading(monkeypatch)
    own = OmegaConf.to_yaml(OmegaConf.load(path))
    assert ours == [own, own]


@pytest.mark.slow
def test_a_composition_of_conf_is_the_same_with_omegaconfs_own_loader(monkeypatch):
    from pipeline.core import composition_cache
    from pipeline.core.composition import compose_config

    overrides = [["exp=cartpole"], ["exp=robot", "profile=smoke"], ["exp=inverted_pendulum", "variant=enac"]]
    ours = [OmegaConf.to_yaml(compose_config(o)) for o in overrides]
    _own_loading(monkeypatch)
    composition_cache.clear()  # composed again, not handed the compositions kept above
    assert ours == [OmegaConf.to_yaml(compose_config(o)) for o in overrides]
