"""Loading pickles written before bench/ became subpackages: a stored artifact names the
classes it holds by module (``bench.api.Trajectory``), and those modules moved
(``bench.core.api``). :func:`loads` reads such a pickle as :func:`pickle.loads` does, with
each old module path read as its new one."""

from __future__ import annotations

import io
import pickle
from typing import Any

SHAPES_RESULTS = False
"""Reads stores only: out of every stage key (:func:`bench.core.registry.shapes_results`)."""

PACKAGES = {
    "core": ("api", "params", "contracts", "registry", "kernels", "distances", "errors"),
    "spec": ("experiment", "specfile", "validate", "profiles"),
    "engine": ("plan", "estimate", "stages", "execute", "reaper", "progress", "provenance",
               "policies", "check", "tune", "paper"),
    "storage": ("store", "results", "verify", "prune"),
    "reporting": ("report", "collect", "compare", "pivot", "curves", "stats", "index"),
}
MOVED = {f"bench.{old}": f"bench.{package}.{old}"
         for package, modules in PACKAGES.items() for old in modules}
"""Old module path -> its module now."""
MOVED["bench.reference"] = "bench.reporting.printed"  # the paper's printed numbers


class _Unpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        return super().find_class(MOVED.get(module, module), name)


def loads(blob: bytes) -> Any:
    """:func:`pickle.loads`, reading a class of a moved module (:data:`MOVED`) from where
    it is now."""
    return _Unpickler(io.BytesIO(blob)).load()
