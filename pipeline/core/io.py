"""Reading and writing a stage's files: byte-deterministic, atomic, never over a result it did not produce.

A stage sees two :class:`Folder` s: its inputs (``in_dir``) and its outputs
(``out_dir``), both set by ``dvc.yaml`` on the command line (a hand run writes
into its Hydra run directory). An output folder only writes the file names the
stage declared, refuses to start when one of them exists already, and writes
each file through a temporary file and ``os.replace``, so an interrupted stage
leaves either the whole file or none.
"""

from __future__ import annotations

import errno
import fnmatch
import io
import json
import math
import tempfile
import zipfile
import zlib
from functools import lru_cache
from pathlib import Path

import numpy as np

from zpolicy._files import atomic_write as zpolicy_atomic_write

ROOT = Path(__file__).resolve().parents[2]

# What a stage may rely on in each file it reads, by the name it is read under (shell patterns):
# JSON files: field -> kind ("number", "int", "numbers", "list", "mapping"); .npz files: array names.
JSON_FIELDS = {
    "initial.json": {"theta": "numbers", "degrees": "ints", "policies": "list", "imitated_return": "number"},
    "demo.json": {"return": "number"},
    "anchor.json": {"return": "number", "gain": "numbers"},
    "generalise.json": {"variants": "mapping", "starts": "list"},
    "evaluate.json": {"initial": "mapping", "final": "mapping", "trials": "int"},
    "evaluate/*/evaluate.json": {"initial": "mapping", "final": "mapping", "trials": "int"},
    "analysis.json": {"closed_loop_spectral_radius": "mapping", "region_of_attraction": "mapping"},
    "train/*/summary.json": {"learner": "mapping", "eval_reward_final": "numbers", "runs": "int"},
    "metrics/*.json": {},  # every value a finite number (see check_metrics)
}
NPZ_FIELDS = {
    "demo.npz": ("e", "u_parts", "u", "alive"),
    "analysis.npz": ("roa_positions", "roa_angles"),
    "train/*/history.npz": None,  # a zpolicy.learn.History: all of its fields, see Folder.npz
}
# History fields that are finite in every history the learner writes
_FINITE_HISTORY = ("theta", "trial_reward", "eval_reward", "spectral_radius", "step_norm", "step_scale")


class CorruptFileError(ValueError):
    """A pipeline file that exists but cannot be used: unreadable, or a field missing or malformed."""


@lru_cache(maxsize=None)
def _lock_outs(lock: Path, mtime: float) -> tuple:
    """(stage, out path) pairs of ``dvc.lock``."""
    import yaml

    try:
        stages = (yaml.safe_load(lock.read_text()) or {}).get("stages", {})
    except (OSError, ValueError, yaml.YAMLError):
        return ()
    return tuple((name, out["path"]) for name, st in stages.items() for out in (st or {}).get("outs", []) or ())


def regenerate_hint(path: Path) -> str:
    """How to regenerate ``path``: the ``dvc repro`` target whose outputs hold it, from ``dvc.lock``."""
    path = Path(path).resolve()
    lock = ROOT / "dvc.lock"
    try:
        rel = path.relative_to(ROOT).as_posix()
    except ValueError:
        rel = None
    if rel is not None and lock.exists():
        for stage, out in _lock_outs(lock, lock.stat().st_mtime):
            if rel == out or rel.startswith(out.rstrip("/") + "/"):
                return f"`dvc repro {stage}` regenerates it"
    return "rerun the stage that wrote it"


def _schema(table: dict, name: str):
    for pattern, fields in table.items():
        if fnmatch.fnmatch(name, pattern):
            return pattern, fields
    return None, None


def _kind_ok(value, kind: str) -> bool:
    def number(v):
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    if kind == "number":
        return number(value)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "numbers":
        flat = np.asarray(value, dtype=object).ravel() if isinstance(value, list) else None
        return flat is not None and all(number(v) for v in flat)
    if kind == "ints":
        return isinstance(value, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    if kind == "list":
        return isinstance(value, list)
    if kind == "mapping":
        return isinstance(value, dict)
    raise ValueError(f"unknown field kind {kind!r}")


_KIND_TEXT = {"number": "a finite number", "int": "an integer", "numbers": "a list of finite numbers",
              "ints": "a list of integers", "list": "a list", "mapping": "a mapping"}


def non_finite_entries(data, prefix: str = "") -> list[str]:
    """Keys (dotted, list items by index) of every NaN, inf or null in nested JSON-like ``data``."""
    bad = []
    if isinstance(data, dict):
        for k, v in data.items():
            bad += non_finite_entries(v, f"{prefix}{k}.")
    elif isinstance(data, (list, tuple)):
        for i, v in enumerate(data):
            bad += non_finite_entries(v, f"{prefix}{i}.")
    elif isinstance(data, np.ndarray):
        bad += non_finite_entries(data.tolist(), prefix)
    elif data is None or (isinstance(data, (float, np.floating)) and not math.isfinite(data)):
        bad.append(prefix.rstrip("."))
    return bad


def metrics_namespace(name: str) -> str:
    """The one top-level key of the metrics file ``name``: its stem (``metrics/robot.json`` -> ``robot``)."""
    return Path(name).stem


def check_metrics(name: str, data: dict) -> None:
    """A metrics file holds one object under its namespace (:func:`metrics_namespace`), of finite numbers
    only: raise ValueError naming the namespace or every key that is not finite.

    The namespace keeps the files apart in DVC's views: ``dvc metrics show`` and ``dvc exp show``
    name a column by its key path, so ``robot.reward_final_mean`` never shares a column with a
    cart-pole metric.
    """
    space = metrics_namespace(name)
    if list(data) != [space]:
        raise ValueError(f"{name}: a metrics file holds one object under the key {space!r} (its file name), "
                         f"got top-level keys {sorted(data)}; write it with Folder.write_metrics")
    bad = non_finite_entries(data)
    if bad:
        shown = ", ".join(bad[:8]) + (f" and {len(bad) - 8} more" if len(bad) > 8 else "")
        raise ValueError(f"{name}: metric(s) {shown} are not finite numbers (NaN, inf or null); a metric must be "
                         "a finite number")

# Zip entries of .npz files get this fixed timestamp (numpy's savez stamps the wall clock),
# so the same arrays always give the same bytes and the same DVC hash.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def jsonable(obj):
    """``obj`` with numpy scalars and arrays as JSON values; NaN and inf become null."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None  # JSON has no NaN/inf: recorded as null
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


def atomic_write(path, data: bytes) -> Path:
    """:func:`zpolicy._files.atomic_write`, creating the folder first."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return zpolicy_atomic_write(path, data)


def json_bytes(data: dict) -> bytes:
    return (json.dumps(jsonable(data), indent=2, sort_keys=False) + "\n").encode()


def npz_bytes(arrays: dict) -> bytes:
    """``np.savez_compressed`` of ``arrays`` (in their order) with fixed zip timestamps."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
    return buffer.getvalue()


class Folder:
    """A stage's input or output folder.

    Parameters
    ----------
    root : path
    declared : iterable of str, optional
        For an output folder: the only names (relative paths) it may write.
    hint : str
        Appended to the error when an input is missing (how to produce it).
    """

    def __init__(self, root, declared=None, hint: str = ""):
        self.root = Path(root)
        self.declared = None if declared is None else tuple(declared)
        self.hint = hint
        self.written: list = []  # the files this object wrote, in order (see discard)

    def __repr__(self):
        return f"Folder({str(self.root)!r})"

    # ------------------------------------------------------------------ inputs
    def path(self, name: str) -> Path:
        path = self.root / name
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing{'; ' + self.hint if self.hint else ''}")
        return path

    def corrupt(self, name: str, what: str) -> CorruptFileError:
        """The error for input ``name``: the file, what is wrong with it, and how to regenerate it."""
        path = self.root / name
        return CorruptFileError(f"{path} {what}; {regenerate_hint(path)}")

    def json(self, name: str) -> dict:
        """A JSON input, its fields checked against :data:`JSON_FIELDS`."""
        path = self.path(name)
        try:
            data = json.loads(path.read_bytes().decode("utf-8"))
        except UnicodeDecodeError as err:
            raise self.corrupt(name, f"is not UTF-8 text ({err.reason} at byte {err.start})") from None
        except ValueError as err:
            raise self.corrupt(name, f"is not valid JSON ({err})") from None
        except OSError as err:
            raise self.corrupt(name, f"cannot be read ({err.strerror})") from None
        if not isinstance(data, dict):
            raise self.corrupt(name, f"holds a JSON {type(data).__name__}, not an object")
        pattern, fields = _schema(JSON_FIELDS, name)
        for field, kind in (fields or {}).items():
            if field not in data:
                raise self.corrupt(name, f"has no field {field!r}")
            if not _kind_ok(data[field], kind):
                raise self.corrupt(name, f"field {field!r} is not {_KIND_TEXT[kind]}")
        if pattern == "metrics/*.json":
            space = metrics_namespace(name)
            if list(data) != [space] or not isinstance(data[space], dict):
                raise self.corrupt(name, f"is not one object under the key {space!r} (metrics namespaced by "
                                         f"file name; top-level keys {sorted(data)})")
            bad = non_finite_entries(data)
            if bad:
                raise self.corrupt(name, f"has non-finite metric(s) {', '.join(bad[:8])}")
        return data

    def metrics(self, name: str) -> dict:
        """The metrics of ``metrics/<name>.json``, without their namespace (``name``): checked as :meth:`json`."""
        return self.json(f"metrics/{name}.json")[name]

    def npz(self, name: str) -> dict:
        """An .npz input, every array read (so a damaged entry shows here), its names checked against
        :data:`NPZ_FIELDS`; a history is checked as a :class:`zpolicy.learn.History`."""
        path = self.path(name)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as err:
            raise self.corrupt(name, f"is not a readable .npz file ({type(err).__name__}: {err})") from None
        pattern, fields = _schema(NPZ_FIELDS, name)
        if pattern == "train/*/history.npz":
            from zpolicy.learn import History

            try:
                History.from_arrays(arrays)
            except ValueError as err:
                raise self.corrupt(name, f"is not a learning history ({err})") from None
            for field in _FINITE_HISTORY:
                if not np.all(np.isfinite(arrays[field])):
                    raise self.corrupt(name, f"field {field!r} holds NaN or inf")
        for field in fields or ():
            if field not in arrays:
                raise self.corrupt(name, f"has no array {field!r}")
        return arrays

    # ----------------------------------------------------------------- outputs
    def check_writable(self) -> None:
        """Refuse, before any work, a folder that cannot be created or written into.

        It is tried, not asked: the folder is created (as the first write would) and a temporary
        file opened in it and removed. ``os.access`` says yes to root for a folder it cannot write,
        e.g. under ``/proc`` or on a read-only bind mount.

        Raises
        ------
        OSError
            Of the kind that occurred (``PermissionError``, ``NotADirectoryError``, ...), one line
            naming the folder: ``<folder> is not writable (<why>); ...``.
        """
        try:
            if self.root.exists() and not self.root.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, "it is a file, not a folder")
            self.root.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=self.root, prefix=".write-test-"):
                pass
        except OSError as err:
            raise type(err)(f"{self.root} is not writable ({err.strerror or err}); choose another output "
                            "directory (out_dir=... or hydra.run.dir=...)") from None

    def discard(self) -> list:
        """Remove every file this object wrote, and the declared folders left empty; returns their paths.

        What an interrupted stage calls so that it leaves no partial set of outputs (each file is
        whole, being written atomically, but some would be missing).
        """
        removed = []
        for path in reversed(self.written):
            try:
                path.unlink()
                removed.append(path)
            except FileNotFoundError:
                pass
        self.written.clear()
        for name in self.declared or ():
            folder = self.root / name
            if name.endswith("/") and folder.is_dir() and not any(folder.iterdir()):
                folder.rmdir()
        return removed

    def check_fresh(self) -> None:
        """Refuse, before any work, when a declared output already exists."""
        for name in self.declared or ():
            path = self.root / name
            if path.exists():
                raise FileExistsError(
                    f"{path} already exists and was not produced by this run; remove it (or let `dvc repro` "
                    "do so) or choose another output directory (out_dir=... or hydra.run.dir=...)")

    def _declares(self, name: str) -> bool:
        """``name`` is a declared output, or lies in a declared folder (a declared name ending in ``/``)."""
        assert self.declared is not None  # asked only of an output folder with declared names
        return name in self.declared or any(d.endswith("/") and name.startswith(d) for d in self.declared)

    def _target(self, name: str) -> Path:
        if self.declared is not None and not self._declares(name):
            raise RuntimeError(f"{name} is not a declared output of this stage ({', '.join(self.declared)})")
        path = self.root / name
        if path.exists():
            raise FileExistsError(f"{path} already exists and was not produced by this run")
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def write_bytes(self, name: str, data: bytes) -> Path:
        path = self._target(name)
        self.written.append(path)  # first: an interrupt right after the write still finds it
        return atomic_write(path, data)

    def write_json(self, name: str, data: dict) -> Path:
        """JSON output; a metrics file (``metrics/*.json``) must hold finite numbers only."""
        if fnmatch.fnmatch(name, "metrics/*.json"):
            check_metrics(str(self.root / name), data)
        return self.write_bytes(name, json_bytes(data))

    def write_metrics(self, name: str, values: dict) -> Path:
        """``metrics/<name>.json``: ``values`` under the namespace ``name`` (see :func:`check_metrics`)."""
        return self.write_json(f"metrics/{name}.json", {name: values})

    def write_npz(self, name: str, arrays: dict) -> Path:
        return self.write_bytes(name, npz_bytes(arrays))

    def write_text(self, name: str, text: str) -> Path:
        return self.write_bytes(name, text.encode())

    def write_csv(self, name: str, frame) -> Path:
        return self.write_text(name, frame.to_csv(index=False, float_format="%.6g"))

    def write_figure(self, name: str, fig, dpi: int = 120) -> Path:
        buffer = io.BytesIO()
        fig.savefig(buffer, format=Path(name).suffix.lstrip("."), dpi=dpi)
        return self.write_bytes(name, buffer.getvalue())
