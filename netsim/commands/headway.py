"""``netsim headway LINE --vehicle V``: the technical minimum headway per direction and station
pair by the blocking-time method (docs/signalling.md)."""

from __future__ import annotations

from pathlib import Path

from netsim.headway import headway_report
from netsim.simulation import DEFAULT_MIN_DWELL_S


def register(sub) -> None:
    p = sub.add_parser("headway", help="minimum headway per direction and station pair (blocking times)")
    p.add_argument("line", help="line file or name in data/lines (e.g. babylon)")
    p.add_argument("--vehicle", required=True, help="vehicle file or name in data/vehicles (e.g. m7_10car)")
    p.add_argument("--load", default="peak", help="load level of the vehicle file (default peak)")
    p.add_argument("--stops", help="stopping pattern, station codes in order (default: all stations, "
                                   "both directions), e.g. JAM,LYN,RVC")
    p.add_argument("--dwell-s", type=float, default=DEFAULT_MIN_DWELL_S,
                   help=f"dwell at intermediate stops [s] (default {DEFAULT_MIN_DWELL_S:g}, the run's minimum)")
    p.add_argument("--csv", help="also write the table to this CSV file")
    p.set_defaults(func=_run)


def _run(args) -> int:
    stops = [s.strip() for s in args.stops.split(",")] if args.stops else None
    line, rows = headway_report(args.line, args.vehicle, args.load, stops, args.dwell_s)
    print(f"minimum headway on {line.name} ({args.vehicle}, {args.load}), blocking-time method, "
          f"{line.aspects}-aspect signals, dwell {args.dwell_s:g} s")
    print(f"  {'direction':<10} {'from':<5} {'to':<5} {'headway [s]':>11} {'run [s]':>8}  critical block [m]")
    for r in rows:
        print(f"  {r.direction:<10} {r.origin:<5} {r.destination:<5} {r.headway_s:>11.1f} "
              f"{r.running_time_s:>8.1f}  {r.critical_entry_m:,.0f} - {r.critical_exit_m:,.0f}")
    if args.csv:
        import pandas as pd

        from netsim.foundation.io import write_csv
        write_csv(Path(args.csv), pd.DataFrame([r.as_row() for r in rows]))
        print(f"  wrote {args.csv}")
    return 0
