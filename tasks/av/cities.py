"""The public AMoD cities by name: their files, checksums, sources and calibrations.

``cities.yaml`` gives each city's file name, sha256, public source and the calibration of
the public meta-RL AMoD work (demand ratio, start hour, minutes per step, cost per
vehicle-minute). The files are not shipped: :func:`city_file` looks them up in the folder
``$AMOD_DATA``, then in the user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``, under
``hierbench/amod``), and refuses a missing file (saying where to get it) or one whose
checksum differs.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path
from typing import Any

import yaml

CITIES_FILE = Path(__file__).with_name("cities.yaml")
CALIBRATED = ("demand_ratio", "start_hour", "step_minutes", "cost_per_minute")


@functools.lru_cache(maxsize=1)
def cities() -> dict[str, dict[str, Any]]:
    """Every named city: {file, sha256, source, calibration}."""
    with open(CITIES_FILE) as fh:
        return yaml.safe_load(fh)


def cache_folder() -> Path:
    """Where a user keeps the city files: ``$XDG_CACHE_HOME/hierbench/amod``."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hierbench" / "amod"


def search_path() -> list[Path]:
    """The folders searched for a city file, in order."""
    folders = [Path(os.environ["AMOD_DATA"])] if os.environ.get("AMOD_DATA") else []
    return [*folders, cache_folder()]


@functools.lru_cache(maxsize=32)
def _sha256(path: Path, size: int, mtime: float) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def city_file(name: str) -> Path:
    """The checked file of a named city."""
    entry = cities()[name]
    for folder in search_path():
        path = folder / entry["file"]
        if path.is_file():
            stat = path.stat()
            sha = _sha256(path, stat.st_size, stat.st_mtime)
            if sha != entry["sha256"]:
                raise ValueError(f"scenario: {path} is not the public {name} file (sha256 "
                                 f"{sha[:16]}..., expected {entry['sha256'][:16]}...); get "
                                 f"it again from {entry['source']}")
            return path
    where = ", ".join(str(f) for f in search_path())
    raise ValueError(f"scenario: the {name} file {entry['file']} is in none of {where}; get "
                     f"it from {entry['source']} (sha256 {entry['sha256']}) and put it in "
                     f"$AMOD_DATA or {cache_folder()}")


def calibration(name: str) -> dict[str, float]:
    """The city's demand ratio, start hour, minutes per step and cost per vehicle-minute."""
    return dict(cities()[name]["calibration"])
