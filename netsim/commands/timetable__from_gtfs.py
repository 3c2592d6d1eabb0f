"""``netsim timetable from-gtfs FEED --route R --line L --out FILE``: GTFS -> our timetable CSV."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from netsim.foundation.paths import DEFAULT_LINE, resolve_data_file
from netsim.gtfs import convert_route, parse_dates
from netsim.line import load_line
from netsim.timetable import parse_timetable, timetable_csv, write_timetable


def register(sub) -> None:
    p = sub.add_parser("from-gtfs", help="convert one route of a GTFS feed to a netsim timetable CSV")
    p.add_argument("feed", metavar="FEED", help="GTFS feed: a directory or a .zip")
    p.add_argument("--route", required=True,
                   help="route_id, or route_short_name / route_long_name (case-insensitive)")
    p.add_argument("--line", default=DEFAULT_LINE, help=f"line file or bundled name (default: {DEFAULT_LINE})")
    p.add_argument("--out", required=True, help="timetable CSV to write")
    p.add_argument("--vehicle", default=None, help="vehicle name to put in the vehicle column")
    p.add_argument("--load", default=None, help="load level to put in the load column (e.g. peak)")
    p.add_argument("--date", action="append", metavar="[TYPE=]YYYY-MM-DD",
                   help="take a day type's services from this date (repeat for each type; TYPE "
                        "defaults to the date's own). Default: the representative date of each type, "
                        "the most common set of services on the feed's non-holiday dates of that type")
    p.set_defaults(func=_run)


def _run(args) -> int:
    line = load_line(resolve_data_file(args.line, "lines"))
    conv = convert_route(args.feed, args.route, line, vehicle=args.vehicle, load=args.load,
                         dates=parse_dates(args.date))
    tt = conv.timetable
    parse_timetable(timetable_csv(tt), line, source="(converted)")   # what we write must load
    out = write_timetable(tt, Path(args.out))
    counts = Counter((t.service_id, t.direction) for t in tt.trips)
    per = ", ".join(f"{s} {d} {n}" for (s, d), n in sorted(counts.items()))
    print(f"wrote {out}: {len(tt)} trips of route {', '.join(conv.routes)} ({per})")
    for c in conv.chosen.values():
        print(f"  {c.describe()}")
    for reason, n in sorted(conv.skipped.items()):
        print(f"  skipped {n} trip{'s' if n != 1 else ''}: {reason}")
    return 0
