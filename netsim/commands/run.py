"""``netsim run TIMETABLE``: the multi-train simulation (issue #4 lands it)."""

from __future__ import annotations

import sys


def register(sub) -> None:
    p = sub.add_parser("run", help="simulate a timetable (multi-train, with the power network)")
    p.add_argument("timetable")
    p.add_argument("--out", default="out/run")
    p.set_defaults(func=_run)


def _run(args) -> int:
    print("netsim run: the multi-train simulation is not yet available "
          "(see `netsim profile` for one train)", file=sys.stderr)
    return 0
