"""``netsim plans TIMETABLE``: compute the optimal plans a timetable needs, ahead of runs."""

from __future__ import annotations

from pathlib import Path

from netsim.foundation.paths import DEFAULT_LINE, DEFAULT_VEHICLE, user_cache_dir


def register(sub) -> None:
    p = sub.add_parser("plans", help="compute and cache the optimal driving plans of a timetable")
    p.add_argument("timetable")
    p.add_argument("--line", default=DEFAULT_LINE)
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE)
    p.add_argument("--railway", help="a railway network (as netsim run --railway): the trips run on "
                   "its routes")
    p.add_argument("--receptivity", type=float, action="append",
                   help="receptivity the plans assume (repeatable; default: 0.2 and 1, the "
                        "defaults of netsim run with the network and the ideal supply)")
    p.add_argument("--out", default=str(user_cache_dir("plans")),
                   help="cache directory (default $XDG_CACHE_HOME or ~/.cache, then netsim/plans; "
                        "data/plans is the bundled one)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.foundation.errors import InputError
    from netsim.plancache import build
    from netsim.runner import NETWORK_PLAN_RECEPTIVITY, VehicleBook, load_timetable_on
    recs = args.receptivity or [NETWORK_PLAN_RECEPTIVITY, 1.0]
    for r in recs:
        if not 0.0 <= r <= 1.0:
            raise InputError("must be between 0 and 1", where="--receptivity")
    line, tt, railway = load_timetable_on(args.timetable, args.line, args.railway)
    n = build(tt, line, VehicleBook(args.vehicle), recs, Path(args.out), railway=railway)
    print(f"{n} plans computed into {args.out}")
    return 0
