"""``netsim timetable from-gtfs FEED --route R --line L --out FILE``: GTFS -> our timetable CSV."""

from __future__ import annotations

import csv
import re
from collections import Counter
from pathlib import Path

from netsim.foundation.errors import InputError
from netsim.foundation.io import write_text
from netsim.foundation.paths import DEFAULT_LINE, resolve_data_file
from netsim.gtfs import convert_route, parse_dates
from netsim.line import load_line
from netsim.timetable import parse_timetable, timetable_csv


def register(sub) -> None:
    p = sub.add_parser("from-gtfs", help="convert one route of a GTFS feed to a netsim timetable CSV")
    p.add_argument("feed", metavar="FEED", help="GTFS feed: a directory or a .zip")
    p.add_argument("--route", required=True,
                   help="route_id, or route_short_name / route_long_name (case-insensitive)")
    p.add_argument("--line", default=DEFAULT_LINE, help=f"line file or bundled name (default: {DEFAULT_LINE})")
    p.add_argument("--out", required=True, help="timetable CSV to write (written in one step)")
    p.add_argument("--vehicle", default=None, help="vehicle name to put in the vehicle column")
    p.add_argument("--load", default=None, help="load level to put in the load column (e.g. peak)")
    p.add_argument("--date", action="append", metavar="[TYPE=]YYYY-MM-DD",
                   help="take a day type's services from this date (repeat for each type; TYPE "
                        "defaults to the date's own). Default: the representative date of each type, "
                        "the most common set of services on the feed's non-holiday dates of that type")
    p.set_defaults(func=_run)


def check_out_file(path: str | Path, option: str = "--out") -> Path:
    """A file netsim may write: not a folder, and its folder exists or can be created."""
    out = Path(path).expanduser()
    if out.is_dir():
        raise InputError("is a folder; expected the name of the CSV file to write", where=option,
                         file=out)
    anc = out.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"cannot be created: {anc} is a file, not a folder", where=option, file=out)
    return out


_LINE = re.compile(r"^(\s*)line (\d+): (.*)$")


def _by_trip(err: InputError, text: str, feed: str, route: str) -> InputError:
    """The converted timetable's problems named by GTFS trip and stop, not by lines of a CSV
    the user never saw."""
    rows = list(csv.reader(text.splitlines()))
    head = rows[0] if rows else []
    col = {c: head.index(c) for c in ("trip_id", "stop_sequence", "station") if c in head}

    def name(m: re.Match) -> str:
        k = int(m.group(2)) - 1
        if 0 < k < len(rows) and len(col) == 3:
            r = rows[k]
            return (f"{m.group(1)}trip {r[col['trip_id']]}, stop {r[col['stop_sequence']]} "
                    f"({r[col['station']]}): {m.group(3)}")
        return m.group(0)
    detail = "\n".join(_LINE.sub(name, ln) for ln in err.detail.splitlines())
    return InputError(detail.replace("in the timetable:", "in the converted timetable:"),
                      file=feed, where=f"route {route}")


def _run(args) -> int:
    out = check_out_file(args.out)
    line = load_line(resolve_data_file(args.line, "lines"))
    if args.vehicle is not None or args.load is not None:
        # the columns must name a vehicle and load a run can use (checked here, not at the run)
        from netsim.foundation.paths import DEFAULT_VEHICLE
        from netsim.runner import VehicleBook
        name = args.vehicle or DEFAULT_VEHICLE
        if not resolve_data_file(name, "vehicles").is_file():
            raise InputError(f"unknown vehicle {name!r} (not a file, nor a bundled vehicle)",
                             where="--vehicle")
        VehicleBook(name).get(name, args.load)
    conv = convert_route(args.feed, args.route, line, vehicle=args.vehicle, load=args.load,
                         dates=parse_dates(args.date))
    tt = conv.timetable
    text = timetable_csv(tt)
    try:                                       # what we write must load
        parse_timetable(text, line, source=f"{args.feed} (route {args.route}, converted)")
    except InputError as e:
        raise _by_trip(e, text, args.feed, args.route) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out, text)
    counts = Counter((t.service_id, t.direction) for t in tt.trips)
    per = ", ".join(f"{s} {d} {n}" for (s, d), n in sorted(counts.items()))
    print(f"wrote {out}: {len(tt)} trips of route {', '.join(conv.routes)} ({per})")
    for c in conv.chosen.values():
        print(f"  {c.describe()}")
    for reason, n in sorted(conv.skipped.items()):
        print(f"  skipped {n} trip{'s' if n != 1 else ''}: {reason}")
    return 0
