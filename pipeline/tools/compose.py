"""Compose ``conf/`` into ``params.yaml`` (``dvc repro`` never composes; DVC's ``exp run -S`` does).

``python -m pipeline.tools.compose [overrides...]`` checks the composition (every key typed and
range-checked, one line naming the key otherwise) and writes params.yaml;
``--check`` exits 1 if the committed params.yaml differs from the composition (2 if ``deps/`` holds no
symbolic links DVC can follow: :mod:`pipeline.core.dep_links`);
``--validate [FILE]`` only checks a params file (default params.yaml), as every stage does first.
"""

from __future__ import annotations

import argparse
import sys

from omegaconf import OmegaConf

from pipeline.core.app import ROOT, compose_config, load
from pipeline.core import dep_links
from pipeline.core.config import ConfigError
from pipeline.core.io import atomic_write


def compose(overrides=()) -> str:
    """``conf/`` composed with ``overrides``, checked as every stage checks it, as YAML.

    Raises
    ------
    ConfigError
        One line naming the key, or the group and its options (:func:`pipeline.core.app.compose_config`).
    """
    cfg = compose_config(overrides)
    load(cfg)
    return OmegaConf.to_yaml(cfg, resolve=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. profile=smoke")
    parser.add_argument("--check", action="store_true", help="compare with params.yaml instead of writing")
    parser.add_argument("--output", default=str(ROOT / "params.yaml"))
    parser.add_argument("--validate", nargs="?", const=str(ROOT / "params.yaml"), metavar="FILE",
                        help="only check FILE (default params.yaml) against the schema")
    args = parser.parse_args(argv)
    try:
        if args.validate:
            load(OmegaConf.load(args.validate))
            print(f"{args.validate}: valid")
            return 0
        text = compose(args.overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.check:
        links = dep_links.problems(ROOT)  # make repro: dvc.yaml's code deps must be links DVC can follow
        if links:
            print("\n".join(f"error: {p}" for p in links), file=sys.stderr)
            return 2
        with open(args.output) as fh:
            current = fh.read()
        if current != text:
            print(f"{args.output} is not the composition of conf/ {args.overrides}; "
                  "run `python -m pipeline.tools.compose`")
            return 1
        print(f"{args.output} matches conf/")
        return 0
    atomic_write(args.output, text.encode())
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
