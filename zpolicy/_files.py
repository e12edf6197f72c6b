"""The one way the project writes a file: atomically, beside its target."""

from __future__ import annotations

import os
import threading
from pathlib import Path


def atomic_write(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file beside it and ``os.replace``.

    A reader (or a killed writer) sees the old file or the whole new one, never a part, and a
    failure leaves no temporary file. The temporary file is created exclusively (``O_EXCL``:
    never someone else's), with mode 0o666 so that the umask decides, as for ``open``. The
    directory must exist.
    """
    path = Path(path)
    temp = path.with_name(f".{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(temp, path)
    finally:
        temp.unlink(missing_ok=True)
    return path
