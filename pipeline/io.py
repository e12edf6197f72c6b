"""Reading and writing a stage's files: byte-deterministic, atomic, never over a result it did not produce.

A stage sees two :class:`Folder` s: its inputs (``in_dir``) and its outputs
(``out_dir``), both set by ``dvc.yaml`` on the command line (a hand run writes
into its Hydra run directory). An output folder only writes the file names the
stage declared, refuses to start when one of them exists already, and writes
each file through a temporary file and ``os.replace``, so an interrupted stage
leaves either the whole file or none.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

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

    def __repr__(self):
        return f"Folder({str(self.root)!r})"

    # ------------------------------------------------------------------ inputs
    def path(self, name: str) -> Path:
        path = self.root / name
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing{'; ' + self.hint if self.hint else ''}")
        return path

    def json(self, name: str) -> dict:
        path = self.path(name)
        try:
            return json.loads(path.read_text())
        except ValueError as err:
            raise ValueError(f"{path} is not valid JSON ({err}); rerun the stage that writes it") from None

    def npz(self, name: str) -> dict:
        path = self.path(name)
        try:
            with np.load(path, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError, zipfile.BadZipFile) as err:
            raise ValueError(f"{path} is not a readable .npz file ({err}); rerun the stage that writes it") \
                from None

    # ----------------------------------------------------------------- outputs
    def check_fresh(self) -> None:
        """Refuse, before any work, when a declared output already exists."""
        for name in self.declared or ():
            path = self.root / name
            if path.exists():
                raise FileExistsError(
                    f"{path} already exists and was not produced by this run; remove it (or let `dvc repro` "
                    "do so) or choose another output directory (out_dir=... or hydra.run.dir=...)")

    def _target(self, name: str) -> Path:
        if self.declared is not None and name not in self.declared:
            raise RuntimeError(f"{name} is not a declared output of this stage ({', '.join(self.declared)})")
        path = self.root / name
        if path.exists():
            raise FileExistsError(f"{path} already exists and was not produced by this run")
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def write_bytes(self, name: str, data: bytes) -> Path:
        path = self._target(name)
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        try:
            tmp.write_bytes(data)
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        return path

    def write_json(self, name: str, data: dict) -> Path:
        return self.write_bytes(name, json_bytes(data))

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
