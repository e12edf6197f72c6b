"""What every stage shares: the Hydra entry point, where outputs go, and writing them safely.

Run by DVC, a stage reads ``params.yaml`` (``--config-dir . --config-name params``)
and writes under ``data/`` or ``reports/``. Run by hand, it composes ``conf/`` and
writes into its Hydra run or sweep directory, so hand runs never touch DVC outputs.
"""

from __future__ import annotations

import json
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"
SECTIONS = ("plant", "policy", "learner", "train", "demo", "imitate", "generalise", "anchor", "evaluate")
_SHORT = re.compile(r"^([+~]{0,2})(" + "|".join(SECTIONS) + r")([.=])")


def _expand_shorthand(argv: list) -> list:
    """``learner.alpha=0`` means ``<exp>.learner.alpha=0`` for the experiment selected by ``exp=``."""
    exp = "cartpole"
    for arg in argv:
        if arg.startswith("exp="):
            exp = arg.split("=", 1)[1]
    return [_SHORT.sub(lambda m: f"{m.group(1)}{exp}.{m.group(2)}{m.group(3)}", a) for a in argv]


def stage(fn):
    """Turn ``fn(cfg)`` into a Hydra app over ``conf/config.yaml``."""
    import hydra

    def main():
        sys.argv = [sys.argv[0]] + _expand_shorthand(sys.argv[1:])
        hydra.main(config_path=str(CONF), config_name="config", version_base="1.3")(fn)()

    main.__doc__ = fn.__doc__
    return main


def dvc_mode() -> bool:
    """True when the app runs on params.yaml, as the DVC stages do."""
    from hydra.core.hydra_config import HydraConfig

    return HydraConfig.get().job.config_name == "params"


def output_dir(*dvc_parts: str) -> Path:
    """``ROOT/<dvc_parts>`` under DVC, else the Hydra job's own output directory."""
    from hydra.core.hydra_config import HydraConfig

    if dvc_mode():
        return ROOT.joinpath(*dvc_parts)
    return Path(HydraConfig.get().runtime.output_dir)


def fresh_file(path: Path) -> Path:
    """Refuse to overwrite a result this run did not produce."""
    path = Path(path)
    if path.exists():
        raise FileExistsError(
            f"{path} already exists and was not produced by this run; remove it (or let `dvc repro` "
            "do so) or choose another output directory (hydra.run.dir=... / hydra.sweep.dir=...)"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def check_fresh(*paths: Path) -> None:
    """Refuse at the start of a stage, before any work, if an output already exists."""
    for path in paths:
        if Path(path).exists():
            fresh_file(path)


def input_path(*parts: str, hint: str) -> Path:
    path = ROOT.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing; {hint}")
    return path


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None  # JSON has no NaN/inf: recorded as null
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


def write_json(path: Path, data: dict) -> None:
    with open(fresh_file(path), "w") as fh:
        json.dump(_jsonable(data), fh, indent=2, sort_keys=False)
        fh.write("\n")


def read_json(path: Path) -> dict:
    with open(path) as fh:
        return json.load(fh)


def write_npz(path: Path, **arrays) -> None:
    with open(fresh_file(path), "wb") as fh:
        np.savez_compressed(fh, **arrays)


class Timer:
    """Wall time of a stage, recorded in its outputs."""

    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.start
