"""The optimal plans a timetable needs, and building their cache ahead of a run.

``netsim plans TIMETABLE --out data/plans`` computes, for every on-time leg of the timetable
(each distinct segment, train and scheduled running time), the energy-optimal plan the
simulation will ask for, so that a later ``netsim run`` finds them all on disk.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Iterator

from netsim.line import Line
from netsim.planning import CoastingPlanner
from optimise.profiles.plans import OptimalPlanner


def needed_plans(tt, line: Line, book, tick_s: float = 1.0,
                 margin_s: float = 0.5, railway=None) -> Iterator[tuple]:
    """(train params, path, running time asked for) of every distinct on-time leg that needs
    a plan (legs with no more time than flat-out run flat-out and need none). On a ``railway``
    (:class:`netsim.infrastructure.Network`) each trip's legs are on its route's line."""
    flat = CoastingPlanner(tick_s)
    seen = set()
    for trip in tt.trips:
        tp = book.get(trip.vehicle, trip.load)
        on = line if railway is None else railway.route(trip.route).line
        for leg in trip.legs():
            path = on.path(leg.origin, leg.destination)
            t_key = round(leg.running_time_s) - margin_s
            if t_key <= flat.flat_out(tp, path)[0] + 0.5:
                continue
            k = (id(tp), trip.route, leg.origin, leg.destination, t_key)
            if k not in seen:
                seen.add(k)
                yield tp, path, t_key


def build(tt, line: Line, book, receptivities, out_dir: Path, progress: bool = True,
          railway=None) -> int:
    """Compute the missing plans into ``out_dir``; return how many were computed. On a
    ``railway`` the plans are filed under its name, as ``netsim run --railway`` asks for them."""
    computed = 0
    name = line.name if railway is None else railway.name
    for rec in receptivities:
        planner = OptimalPlanner(1.0, name, rec, cache_dir=out_dir)
        todo = list(needed_plans(tt, line, book, railway=railway))
        for i, (tp, path, t_key) in enumerate(todo, 1):
            t0 = time.perf_counter()
            before = planner.cache.misses
            planner.cache.get(name, path, tp, t_key, rec)
            if planner.cache.misses > before:
                computed += 1
                if progress:
                    print(f"  [{i}/{len(todo)}] {path.origin}-{path.destination} {tp.load} {t_key:g} s "
                          f"receptivity {rec:g}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return computed
