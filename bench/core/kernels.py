"""Pinned CPU kernels: one instruction-set level on every x86-64 machine, so that a stage
gives the same numbers wherever it runs.

torch (ATen), MKL, oneDNN, numpy and the OpenBLAS that numpy and scipy ship each pick their
kernels from the CPU when they load, and their last digits follow that choice (a torch
training parts from another machine's within a few episodes; an inverse fit's alternating
solves, fed by OpenBLAS's products, end elsewhere). :func:`pin` fixes them to x86-64-v3
(AVX2 + FMA, on every x86-64 CPU since about 2015) through the environment variables those
libraries read when they load, overriding whatever the shell set; ``bench/__init__`` calls
it before anything imports numpy or torch, and Ray workers get the same variables at
start. A machine without that level (another architecture, an older CPU) runs on its own
kernels, and the stage record says so (:func:`in_force`). ``BENCH_KERNELS=native`` opts
out, to measure what the pin changes.

OpenBLAS is pinned to its Haswell core (``OPENBLAS_CORETYPE=Haswell``: the AVX2 + FMA
kernels, which every CPU of the level executes correctly), so an AVX-512 machine
computes a product as a Haswell one does.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import sys
from collections.abc import MutableMapping
from pathlib import Path
from typing import Any

LEVEL = "x86-64-v3"
"""The pinned level: AVX2 and FMA."""
REQUIRED_FLAGS = ("avx2", "fma")
"""The CPU flags (``/proc/cpuinfo``) the pinned kernels execute."""
MODES = ("pinned", "native")
"""``BENCH_KERNELS``: pinned (the default) or native (each library's own choice)."""
PINNED = {
    "ATEN_CPU_CAPABILITY": "avx2",   # torch's vectorized kernels
    "MKL_CBWR": "AVX2,STRICT",       # MKL's conditional numerical reproducibility
    "ONEDNN_MAX_CPU_ISA": "AVX2",    # oneDNN's JIT kernels
    "OPENBLAS_CORETYPE": "Haswell",  # numpy's and scipy's OpenBLAS (DYNAMIC_ARCH builds)
}
NUMPY_ABOVE_V3 = "X86_V4 AVX512_ICL AVX512_SPR"
"""numpy's dispatch targets above x86-64-v3 (its names from 2.4 on)."""
NUMPY_ABOVE_V3_BEFORE_2_4 = ("AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX "
                             "AVX512_CNL AVX512_ICL AVX512_SPR")

_state: dict[str, Any] = {}


def cpu_flags() -> set[str] | None:
    """The CPU's feature flags from ``/proc/cpuinfo``; None where they cannot be read."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("flags"):
            return set(line.partition(":")[2].split())
    return None


def numpy_features_above_v3() -> str:
    """The ``NPY_DISABLE_CPU_FEATURES`` value that stops numpy above x86-64-v3 (read from
    the installed version's metadata: numpy must not be imported yet)."""
    try:
        major, minor = (int(p) for p in importlib.metadata.version("numpy").split(".")[:2])
    except (importlib.metadata.PackageNotFoundError, ValueError):
        return NUMPY_ABOVE_V3
    return NUMPY_ABOVE_V3 if (major, minor) >= (2, 4) else NUMPY_ABOVE_V3_BEFORE_2_4


def pinned_variables() -> dict[str, str]:
    """Every variable of the pin, with its value."""
    return {**PINNED, "NPY_DISABLE_CPU_FEATURES": numpy_features_above_v3()}


def wanted(environ: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """The variables :func:`pin` sets on this machine: none where it opts out or the CPU
    lacks the level."""
    environ = os.environ if environ is None else environ
    if environ.get("BENCH_KERNELS", "pinned") == "native":
        return {}
    flags = cpu_flags()
    if platform.machine().lower() not in ("x86_64", "amd64") or flags is None or \
            not set(REQUIRED_FLAGS) <= flags:
        return {}
    return pinned_variables()


def pin(environ: MutableMapping[str, str] | None = None) -> dict[str, str]:
    """Set the pinned kernels' variables in ``environ`` (default: this process's, read by
    the libraries when they load) and return them; this process keeps the shell's values
    it overrode, for the stage record."""
    environ = os.environ if environ is None else environ
    variables = wanted(environ)
    if not variables:  # a Ray worker on a machine without the level: drop the driver's pin
        for name, value in pinned_variables().items():
            if environ.get(name) == value:
                del environ[name]
    if environ is os.environ and "variables" not in _state:
        _state["variables"] = dict(variables)
        _state["overridden"] = {k: environ[k] for k, v in variables.items()
                                if k in environ and environ[k] != v}
    environ.update(variables)
    return variables


def check_mode(environ: MutableMapping[str, str] | None = None) -> str | None:
    """An error message for a ``BENCH_KERNELS`` that is not one of :data:`MODES`."""
    environ = os.environ if environ is None else environ
    mode = environ.get("BENCH_KERNELS", "pinned")
    if mode in MODES:
        return None
    return f"BENCH_KERNELS={mode!r}: must be one of {', '.join(MODES)}"


def _torch_capability() -> str | None:
    torch = sys.modules.get("torch")
    return None if torch is None else str(torch.backends.cpu.get_cpu_capability())


def _numpy_dispatch() -> str | None:
    """The highest numpy dispatch target in force (None before numpy loads)."""
    if "numpy" not in sys.modules:
        return None
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    on = [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]
    return on[-1] if on else "baseline"


def _openblas_cores() -> set[str]:
    """The core types of the OpenBLAS libraries loaded in this process, lower case."""
    if "numpy" not in sys.modules:
        return set()
    from threadpoolctl import threadpool_info

    return {str(lib["architecture"]).lower() for lib in threadpool_info()
            if lib.get("internal_api") == "openblas" and lib.get("architecture")}


def in_force() -> dict[str, Any]:
    """The kernels this process runs: ``level`` (the pinned level, or ``native`` and why),
    torch's CPU capability, numpy's highest dispatch target, MKL's, oneDNN's and
    OpenBLAS's settings, and the shell's values the pin overrode."""
    variables = _state.get("variables", {})
    if variables:  # a library loaded before the pin keeps its own choice
        late = []
        if _torch_capability() not in (None, "AVX2"):
            late.append("torch")
        if _numpy_dispatch() in variables.get("NPY_DISABLE_CPU_FEATURES", "").split():
            late.append("numpy")
        if _openblas_cores() - {variables.get("OPENBLAS_CORETYPE", "").lower()}:
            late.append("openblas")
        level = LEVEL if not late else \
            f"{LEVEL} in part ({', '.join(sorted(set(late)))} loaded before the pin)"
    elif os.environ.get("BENCH_KERNELS") == "native":
        level = "native (BENCH_KERNELS=native)"
    else:
        level = f"native (this CPU lacks {LEVEL}: {platform.machine()})"
    return {
        "level": level,
        "torch": _torch_capability(),
        "numpy": _numpy_dispatch(),
        "mkl_cbwr": os.environ.get("MKL_CBWR"),
        "onednn_max_isa": os.environ.get("ONEDNN_MAX_CPU_ISA"),
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE"),
        "overridden": dict(_state.get("overridden", {})),
    }
