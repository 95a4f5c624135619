"""AMoD scenarios: the public JSON format, and a seeded synthetic city.

A scenario gives, per step t of ``step_minutes`` and per ordered pair of regions (i, j):
the expected trips lam[t, i, j] (Poisson rate per step), the price, the trip travel time
and the rebalancing travel time (both in whole steps, at least 1), plus the fleet size.

The JSON format (keys nlat, nlon, demand, rebTime, totalAcc, topology_graph): demand rows
carry time_stamp (minutes since midnight), origin, destination, demand (trips per minute),
travel_time (minutes) and price; rebTime rows carry time_stamp (hour), origin,
destination and reb_time (minutes); totalAcc rows the fleet size per hour.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Scenario:
    """Per-step arrays of an AMoD scenario (T_total steps: the episode plus a look-ahead)."""

    name: str
    n: int
    step_minutes: float
    rate: np.ndarray
    """Expected trips per step, shape (T_total, n, n)."""
    price: np.ndarray
    """Price of a trip, shape (T_total, n, n)."""
    trip_time: np.ndarray
    """Trip travel time in steps (>= 1), shape (T_total, n, n)."""
    reb_time: np.ndarray
    """Rebalancing travel time in steps (>= 1), shape (n, n)."""
    fleet: int
    adjacency: list[tuple[int, int]]
    """Neighbouring regions (undirected pairs) for the graph network."""
    coords: np.ndarray
    """Region coordinates for drawing, shape (n, 2)."""
    dynamics: str = "amod"
    """``amod``: any pair of regions, a vehicle idle again when its trip ends, the fleet split
    evenly (remainder to the first regions); ``dvr`` (the public DVR env's): trips and moves
    only between neighbours of the city graph (and trips within a region), a vehicle idle
    one step after its trip ends, ``fleet // n`` vehicles a region."""

    @property
    def delay(self) -> int:
        """Steps between the end of a trip and the vehicle's next use, beyond the first."""
        return 1 if self.dynamics == "dvr" else 0

    @property
    def moves(self) -> np.ndarray:
        """Which rebalancing moves (i, j) exist, shape (n, n) bool (never i = j)."""
        if self.dynamics == "dvr":
            allowed = np.zeros((self.n, self.n), dtype=bool)
            for i, j in self.adjacency:
                allowed[i, j] = allowed[j, i] = True
            return allowed
        return ~np.eye(self.n, dtype=bool)

    def initial_idle(self) -> np.ndarray:
        """The fleet at the start of an episode, per region."""
        idle = np.full(self.n, float(self.fleet // self.n))
        if self.dynamics != "dvr":
            idle[: self.fleet % self.n] += 1.0
        return idle

    @property
    def horizon(self) -> int:
        return self.rate.shape[0]

    def edges(self) -> np.ndarray:
        """Every ordered pair (i, j), i-major: edge e = i * n + j (self loops included)."""
        i, j = np.divmod(np.arange(self.n * self.n), self.n)
        return np.stack([i, j], axis=1)


def load_json(path: str | Path, start_hour: int, step_minutes: float, demand_ratio: float,
              steps: int, lookahead: int = 0, dynamics: str = "amod") -> Scenario:
    """Read a public AMoD scenario file for ``steps`` steps (plus ``lookahead`` steps for
    the expert's forecast, which see no demand past the file's last hour) from
    ``start_hour``; refuses an episode outside the hours the file has demand, rebalancing
    times and a fleet for. Under ``dynamics`` = dvr the requests between regions that are
    no neighbours are dropped, and the fleet is the file's at the episode's middle hour
    (rounded down as the public DVR env rounds it)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as err:
        raise ValueError(f"scenario: cannot read {path}: {err.strerror or err}") from err
    except json.JSONDecodeError as err:
        raise ValueError(f"scenario: {path} is not JSON ({err})") from err
    for key in ("nlat", "nlon", "demand", "rebTime", "totalAcc"):
        if key not in data:
            raise ValueError(f"scenario: {path} lacks the field {key!r}")
    n = int(data["nlat"]) * int(data["nlon"])
    total = steps + lookahead + 1
    start = start_hour * 60
    hours = sorted({int(row["time_stamp"]) // 60 for row in data["demand"]})
    end = start + steps * step_minutes
    if not hours or start_hour not in hours or end > (hours[-1] + 1) * 60:
        raise ValueError(f"start_hour: {steps} steps of {step_minutes:g} minutes from "
                         f"{start_hour}:00 leave the hours {path.name} has demand for "
                         f"({', '.join(f'{h}:00' for h in hours) or 'none'}, each an hour)")
    trips = np.zeros((total, n, n))
    revenue = np.zeros((total, n, n))
    minutes = np.zeros((total, n, n))
    adjacency = sorted({(min(e["i"], e["j"]), max(e["i"], e["j"]))
                        for e in data.get("topology_graph", []) if e["i"] != e["j"]})
    served = np.ones((n, n), dtype=bool)
    if dynamics == "dvr":  # requests only within a region and between neighbours
        served = np.eye(n, dtype=bool)
        for i, j in adjacency:
            served[i, j] = served[j, i] = True
    for row in data["demand"]:
        t = int((row["time_stamp"] - start) // step_minutes)
        if not 0 <= t < total:
            continue
        o, d, v = int(row["origin"]), int(row["destination"]), float(row["demand"])
        if not served[o, d]:
            continue
        trips[t, o, d] += v * demand_ratio
        revenue[t, o, d] += row["price"] * v * demand_ratio
        minutes[t, o, d] += row["travel_time"] * v * demand_ratio
    with np.errstate(invalid="ignore", divide="ignore"):
        price = np.where(trips > 0, revenue / trips, 0.0)
        trip_minutes = np.where(trips > 0, minutes / trips, 0.0)
    reb_minutes = np.zeros((n, n))
    reb_hours = sorted({int(r["time_stamp"]) for r in data["rebTime"]})
    if start_hour not in reb_hours:
        raise ValueError(f"start_hour: {path.name} has rebalancing times for the hours "
                         f"{reb_hours}, not {start_hour}")
    for row in data["rebTime"]:
        if int(row["time_stamp"]) == start_hour:
            reb_minutes[int(row["origin"]), int(row["destination"])] = float(row["reb_time"])
    reb_time = np.maximum(np.rint(reb_minutes / step_minutes), 1).astype(int)
    # a trip without its own time (no demand in that step) takes the rebalancing time
    trip_time = np.where(trips > 0, np.maximum(np.rint(trip_minutes / step_minutes), 1),
                         reb_time[None]).astype(int)
    fleet_by_hour = {int(r["hour"]): int(r["acc"]) for r in data["totalAcc"]}
    fleet_hour = start_hour
    if dynamics == "dvr":  # Python's round: halves to even, as the public env rounds
        fleet_hour = start_hour + int(round(step_minutes / 2 * steps / 60))
    if fleet_hour not in fleet_by_hour:
        raise ValueError(f"start_hour: {path.name} has fleet sizes for the hours "
                         f"{sorted(fleet_by_hour)}, not {fleet_hour}")
    fleet = fleet_by_hour[fleet_hour]
    if int(data["nlat"]) > 1 and int(data["nlon"]) > 1:
        coords = np.stack([np.arange(n) % int(data["nlon"]), np.arange(n) // int(data["nlon"])],
                          axis=1).astype(float)
    else:  # regions without a grid: drawn on a circle
        angle = 2 * np.pi * np.arange(n) / n
        coords = np.stack([np.cos(angle), np.sin(angle)], axis=1) * n / 4
    return Scenario(name=path.stem, n=n, step_minutes=step_minutes, rate=trips, price=price,
                    trip_time=trip_time, reb_time=reb_time, fleet=fleet, adjacency=adjacency,
                    coords=coords, dynamics=dynamics)


def synthetic_city(rows: int = 3, cols: int = 4, steps: int = 20, step_minutes: float = 4.0,
                   fleet: int = 240, trips_per_step: float = 60.0, imbalance: float = 0.8,
                   seed: int = 0, lookahead: int = 0) -> Scenario:
    """A grid city with a peak-hour commute from the west (homes) to the east (offices).

    Regions sit on a rows x cols grid, 2 km apart. Travel takes 3 minutes per km plus 2 (at
    least one step); a trip costs 4 plus 1.2 per minute. The total demand rises to a peak at mid
    episode; a share ``imbalance`` of it leaves the west half for the east half, the rest is
    uniform, so vehicles pile up in the east unless they are sent back. Region weights are
    drawn from ``seed``.
    """
    rng = np.random.default_rng(seed)
    n = rows * cols
    coords = np.stack([np.arange(n) % cols, np.arange(n) // cols], axis=1).astype(float) * 2.0
    dist = np.abs(coords[:, None, :] - coords[None, :, :]).sum(-1)
    dist = np.where(dist == 0, 1.0, dist)  # a trip within a region is about 1 km
    minutes = 3.0 * dist + 2.0
    travel = np.maximum(np.rint(minutes / step_minutes), 1).astype(int)
    price = 4.0 + 1.2 * minutes
    west = coords[:, 0] < coords[:, 0].mean()
    weight = rng.uniform(0.5, 1.5, size=n)
    commute = np.outer(west * weight, (~west) * weight)
    uniform = np.outer(weight, weight)
    od = imbalance * commute / commute.sum() + (1 - imbalance) * uniform / uniform.sum()
    total = steps + lookahead + 1
    t = np.arange(total)
    profile = 0.6 + 0.8 * np.exp(-0.5 * ((t - steps / 2) / (steps / 4)) ** 2)
    rate = trips_per_step * profile[:, None, None] * od[None]
    adjacency = [(a, b) for a in range(n) for b in range(a + 1, n) if dist[a, b] <= 2.0]
    return Scenario(name=f"synthetic-{rows}x{cols}", n=n, step_minutes=step_minutes,
                    rate=rate, price=np.broadcast_to(price, (total, n, n)).copy(),
                    trip_time=np.broadcast_to(travel, (total, n, n)).copy(), reb_time=travel,
                    fleet=fleet, adjacency=adjacency, coords=coords)
