"""One numerical environment for every stage, test and CI run: the same bits on every x86-64 with AVX2.

Floating-point results depend on which kernels do the arithmetic. OpenBLAS picks its kernels by
the CPU it finds (SkylakeX on an AVX-512 machine, Haswell on an AVX2 one), and the caller's
``OPENBLAS_CORETYPE`` overrides that; numpy dispatches its ufunc loops (``exp``, ``sin``,
reductions) to the widest SIMD the CPU has. The kernels round differently, and the chaotic
unregularised learner turns a last-digit difference into a different table. So, before numpy or
scipy is loaded, :func:`pin` sets

- ``OPENBLAS_CORETYPE=Haswell``: one OpenBLAS kernel, for numpy's OpenBLAS and scipy's alike
  (both read this variable when they load), the widest one every x86-64 with AVX2 runs;
- ``OPENBLAS_NUM_THREADS=1`` (and ``OMP_NUM_THREADS=1``): one BLAS thread, whatever the machine
  has, so that no blocked reduction is split differently;
- ``NPY_DISABLE_CPU_FEATURES`` to numpy's dispatch targets above x86-64-v3 (AVX-512), so that
  numpy runs the AVX2/FMA3 loops every such computer has (``NPY_ENABLE_CPU_FEATURES`` is removed:
  numpy refuses both at once).

Whatever the caller's shell had set for these is overridden. The mechanism is this module,
imported first by ``pipeline/__init__.py`` (``python -m pipeline.stages.<stage>`` imports the package
before anything else, so it covers every stage command, a hand run, a sweep's workers, which
inherit the environment, and ``tests/conftest.py``, which imports it first): one place, in the
code that needs it, which a ``dvc.yaml`` command line or a wrapper script would spread over every
command and which a user running a stage by hand would bypass.

Where the pin cannot hold (another architecture, a CPU without AVX2, numpy imported before this
module, a BLAS that ignores the variables), :func:`check` names what differs and the stage says
so in one line and goes on. MuJoCo needs no pin: its arithmetic has no runtime dispatch.
"""

from __future__ import annotations

import os
import platform
import sys

KERNEL = "Haswell"           # OpenBLAS's name for its AVX2/FMA3 kernels
THREADS = "1"
NUMPY_ALLOWED = ("X86_V2", "X86_V3")  # numpy's baseline and dispatch targets that every AVX2 x86-64 has
NUMPY_DISABLED = "X86_V4 AVX512_ICL AVX512_SPR"  # numpy 2.4's dispatch targets above x86-64-v3
_PINNED: dict = {}            # what pin() set: variable -> value
_PROBLEMS: list = []          # why pin() could not set it all


def _has_avx2() -> bool | None:
    """Whether the CPU has AVX2, from /proc/cpuinfo (None where it cannot be read)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return "avx2" in line.split()
    except OSError:
        return None
    return None


def pin() -> dict:
    """Set the pinned numerical environment in ``os.environ`` (before numpy is loaded).

    Returns the variables set. Idempotent; subprocesses inherit the environment.
    """
    if _PINNED or _PROBLEMS:
        return dict(_PINNED)
    env = {"OPENBLAS_NUM_THREADS": THREADS, "OMP_NUM_THREADS": THREADS}
    enabled = "NPY_ENABLE_CPU_FEATURES" in os.environ
    if platform.machine().lower() not in ("x86_64", "amd64"):
        _PROBLEMS.append(f"{platform.machine()} is not x86-64: no kernel pinned")
    elif _has_avx2() is False:
        _PROBLEMS.append("this CPU has no AVX2: OpenBLAS's Haswell kernels cannot run, no kernel pinned")
    else:
        env.update(OPENBLAS_CORETYPE=KERNEL, NPY_DISABLE_CPU_FEATURES=NUMPY_DISABLED)
        os.environ.pop("NPY_ENABLE_CPU_FEATURES", None)
    # a numpy loaded under this very environment (a sweep's worker inherits it) chose the pinned kernels already
    inherited = all(os.environ.get(k) == v for k, v in env.items()) and not enabled
    if "numpy" in sys.modules and not inherited:
        _PROBLEMS.append("numpy was loaded before pipeline.core.numerics: its kernels were chosen already")
    os.environ.update(env)
    _PINNED.update(env)
    return dict(env)


def state() -> dict:
    """What the arithmetic runs on now: each loaded OpenBLAS's kernel and threads, numpy's dispatch targets."""
    import numpy as np  # noqa: F401  (loads numpy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's)
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    from threadpoolctl import threadpool_info

    blas = sorted((os.path.basename(i["filepath"]), i.get("internal_api"), i.get("architecture"),
                   int(i.get("num_threads", 0))) for i in threadpool_info() if i.get("user_api") == "blas")
    return {"blas": [{"library": lib, "api": api, "kernel": arch, "threads": n} for lib, api, arch, n in blas],
            "numpy_dispatch": sorted(t for t in __cpu_dispatch__ if __cpu_features__.get(t))}


def check(current: dict | None = None) -> list[str]:
    """Why the arithmetic is not the pinned one (an empty list when it is)."""
    problems = list(_PROBLEMS)
    current = state() if current is None else current
    if not current["blas"]:
        problems.append("no BLAS that threadpoolctl can read: its kernel is unknown")
    for lib in current["blas"]:
        if lib["api"] != "openblas":
            problems.append(f"{lib['library']} is {lib['api']}, not OpenBLAS: the kernel pin does not apply")
        elif not _PROBLEMS and (lib["kernel"] or "").lower() != KERNEL.lower():
            problems.append(f"{lib['library']} runs {lib['kernel']} kernels, not {KERNEL}")
        if lib["threads"] != int(THREADS):
            problems.append(f"{lib['library']} runs {lib['threads']} threads, not {THREADS}")
    extra = [t for t in current["numpy_dispatch"] if t not in NUMPY_ALLOWED]
    if extra and not _PROBLEMS:
        problems.append(f"numpy dispatches to {', '.join(extra)} (beyond x86-64-v3)")
    return problems


def describe(current: dict | None = None) -> str:
    """One line: the kernels in use, e.g. ``OpenBLAS Haswell x1 (2 libraries), numpy X86_V3``."""
    current = state() if current is None else current
    kernels = sorted({f"{b['kernel']} x{b['threads']}" for b in current["blas"]}) or ["unknown"]
    return (f"OpenBLAS {', '.join(kernels)} ({len(current['blas'])} libraries), "
            f"numpy {' '.join(current['numpy_dispatch']) or 'baseline only'}")
