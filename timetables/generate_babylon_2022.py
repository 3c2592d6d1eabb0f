"""Generate ``timetables/babylon_2022.csv``: the 2022 Babylon line service (Jamaica - Seaford).

Deterministic: the same code and data give the same bytes. ``--check`` regenerates in memory and
fails (exit 1) unless the committed file is reproduced exactly.

    python timetables/generate_babylon_2022.py            # (re)write the CSV
    python timetables/generate_babylon_2022.py --check    # verify the committed CSV

Facts used (sources in ``docs/data-sources.md``; the choices are explained in ``timetables/README.md``):

- 125 trains per weekday, both directions (MTA, 8 Feb 2023, for the pre-27 Feb 2023 timetable).
- Peak-direction trains at Jamaica 5-8 per hour (AM westbound, PM eastbound), 2-3 per hour
  per direction off-peak; most trains Jamaica - Lynbrook non-stop then all stops; a few call at
  St. Albans or Valley Stream (LIRR GTFS 2015/2025 patterns).
- 23,172 eastbound trains a year: 4,299 summer-peak, 8,597 winter-peak, 10,286 off-peak
  (Allen 2022, Sec. 5.3.1 / Table 5.5). The hourly profile below is shaped to meet these
  within 5 % over the 2022 calendar (see the README for the arithmetic).

Running times are our TPS's flat-out times (M7 10-car at the trip's load) plus a schedule
allowance (:data:`ALLOWANCE_FRACTION`), rounded up to :data:`ROUND_S`; dwells are
:data:`DWELL_S`.
"""

from __future__ import annotations

import argparse
import math
import sys
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from netsim.driving import flat_out_run  # noqa: E402
from netsim.line import load_line  # noqa: E402
from netsim.timetable import Stop, Timetable, Trip, parse_timetable, timetable_csv  # noqa: E402
from netsim.vehicle import load_vehicle, train_params  # noqa: E402

OUT = ROOT / "timetables" / "babylon_2022.csv"
LINE_FILE = ROOT / "data" / "lines" / "babylon.yaml"
VEHICLE_FILE = ROOT / "data" / "vehicles" / "m7_10car.yaml"
VEHICLE = "m7_10car"

#: Schedule allowance on top of the TPS flat-out running time [-]. A deliberate choice (README):
#: about the 5-10 % running-time supplement of European practice (UIC leaflet 451-1), NOT the
#: LIRR's 13-14 min Jamaica - Lynbrook, whose extra ~5 min is speed restrictions around Jamaica
#: that our line file does not model (an allowance that large would be spent coasting).
ALLOWANCE_FRACTION = 0.08
#: Scheduled running times are rounded UP to this step [s], like a public timetable's half minutes.
ROUND_S = 30
#: Dwell [s]: at Jamaica (the transfer hub; the first stop of eastbound trips, which arrive there
#: from the city) and at every other station. The first stop's arrival is its departure minus the
#: dwell (the Babylon trains run through beyond both ends of our line); the last stop has no departure.
DWELL_S = {"JAM": 120}
DEFAULT_DWELL_S = 30
#: Weekday passenger peaks (Allen 2022, Table 5.5 note): 06-10 and 16-22 -> load "peak".
PEAK_HOURS = ((6, 10), (16, 22))

ALL_STOPS_EAST_OF_LYN = ("LYN", "RVC", "BWN", "FPT", "MRK", "BMR", "WGH", "SFD")

# Trains per clock hour (hour of the service day; 24, 25 = after midnight). Eastbound counted at
# the departure from Jamaica, westbound at the arrival at Jamaica (the peak-direction point).
WEEKDAY_EB = {4: 1, 5: 2, 6: 2, 7: 3,                                  # 8 before 08:00
              8: 3, 9: 2, 10: 3, 11: 2, 12: 3, 13: 2, 14: 3, 15: 2,    # 20 off-peak midday
              16: 5, 17: 7, 18: 7, 19: 5,                              # 24 PM peak direction
              20: 3, 21: 3,                                            # 6
              22: 2, 23: 2, 24: 1, 25: 1}                              # 6 after 22:00
WEEKDAY_WB = {4: 1, 5: 3,
              6: 5, 7: 8, 8: 7, 9: 5,                                  # 25 AM peak direction
              10: 3, 11: 2, 12: 3, 13: 2, 14: 3, 15: 2,
              16: 2, 17: 3, 18: 2, 19: 3, 20: 2, 21: 2,
              22: 2, 23: 1}
WEEKEND = {4: 1, 5: 2, **{h: 3 for h in range(6, 24)}, 24: 2, 25: 2}  # a 20-minute service
PROFILES = {
    ("weekday", "eastbound"): WEEKDAY_EB, ("weekday", "westbound"): WEEKDAY_WB,
    ("saturday", "eastbound"): WEEKEND, ("saturday", "westbound"): WEEKEND,
    ("sunday", "eastbound"): WEEKEND, ("sunday", "westbound"): WEEKEND,
}
#: Minute of the hour of the first train in each direction (eastbound leaves Jamaica at :05,
#: westbound reaches Jamaica at :02), then evenly spaced, to the whole minute.
FIRST_MINUTE = {"eastbound": 5, "westbound": 2}
SERVICE_PREFIX = {"weekday": "WD", "saturday": "SA", "sunday": "SU"}
#: Minimum scheduled headway between successive trains of a direction at any station [s]; the
#: generator refuses a timetable closer than this (1,500 m blocks clear in about 2 min).
MIN_HEADWAY_S = 180


def stopping_pattern(index: int) -> tuple[str, ...]:
    """Stations called at, Jamaica first, for the index-th train of its day and direction.

    Most trains run Jamaica - Lynbrook non-stop; every 6th (index 2, 8, ...) also calls at
    St. Albans and every 8th (index 5, 13, ...) at Valley Stream (data-notes: "a few").
    """
    west = ["JAM"]
    if index % 6 == 2:
        west.append("SAB")
    if index % 8 == 5:
        west.append("VSM")
    return tuple(west) + ALL_STOPS_EAST_OF_LYN


def _is_peak(service: str, seconds: float) -> bool:
    h = seconds / 3600.0
    return service == "weekday" and any(a <= h < b for a, b in PEAK_HOURS)


class Scheduler:
    """Scheduled running times from the TPS, cached per (origin, destination, load)."""

    def __init__(self) -> None:
        self.line = load_line(LINE_FILE)
        self.veh = load_vehicle(VEHICLE_FILE)
        self.flat_out_s: dict[tuple[str, str, str], float] = {}

    @lru_cache(maxsize=None)
    def running_time_s(self, a: str, b: str, load: str) -> int:
        """Flat-out TPS time x (1 + allowance), rounded up to ROUND_S [s]."""
        t = flat_out_run(train_params(self.veh, load), self.line.path(a, b)).running_time_s
        self.flat_out_s[(a, b, load)] = t
        return int(math.ceil(t * (1.0 + ALLOWANCE_FRACTION) / ROUND_S - 1e-9) * ROUND_S)

    def trip(self, trip_id: str, service: str, direction: str, stations: tuple[str, ...],
             anchor_s: int) -> Trip:
        """A trip through ``stations`` (in travel order); eastbound ``anchor_s`` is the departure
        from Jamaica, westbound the arrival at Jamaica."""
        # the load follows the departure from the first stop; iterate once for westbound,
        # whose first departure depends on the running times of its load
        load = "peak" if _is_peak(service, anchor_s) else "offpeak"
        for _ in range(2):
            rel = self._relative(stations, load)
            shift = anchor_s - (rel[0][1] if direction == "eastbound" else rel[-1][0])
            first_dep = rel[0][1] + shift
            new_load = "peak" if _is_peak(service, first_dep) else "offpeak"
            if new_load == load:
                break
            load = new_load
        stops = tuple(Stop(st, None if arr is None else float(arr + shift),
                           None if dep is None else float(dep + shift), i + 1)
                      for i, (st, (arr, dep)) in enumerate(zip(stations, rel)))
        return Trip(trip_id, service, direction, stops, VEHICLE, load)

    def _relative(self, stations: tuple[str, ...], load: str) -> list[tuple[int | None, int | None]]:
        """(arrival, departure) per stop relative to the first arrival [s]."""
        out: list[tuple[int | None, int | None]] = []
        t = 0
        for i, st in enumerate(stations):
            dwell = DWELL_S.get(st, DEFAULT_DWELL_S)
            if i == len(stations) - 1:
                out.append((t, None))
            else:
                out.append((t, t + dwell))
                t += dwell + self.running_time_s(st, stations[i + 1], load)
        return out


def anchors(profile: dict[int, int], direction: str) -> list[int]:
    """Times [s] of the trains of an hourly profile, evenly spaced within each hour."""
    out = []
    for hour in sorted(profile):
        n = profile[hour]
        for k in range(n):
            minute = FIRST_MINUTE[direction] + round(k * 60 / n)
            out.append(hour * 3600 + minute * 60)
    return out


def build(sched: Scheduler | None = None) -> Timetable:
    sched = sched or Scheduler()
    trips: list[Trip] = []
    for service in ("weekday", "saturday", "sunday"):
        for direction, letter in (("eastbound", "E"), ("westbound", "W")):
            for i, anchor in enumerate(anchors(PROFILES[(service, direction)], direction)):
                stations = stopping_pattern(i)
                if direction == "westbound":
                    stations = tuple(reversed(stations))
                tid = f"{SERVICE_PREFIX[service]}-{letter}-{i + 1:03d}"
                trips.append(sched.trip(tid, service, direction, stations, anchor))
    tt = Timetable(tuple(trips), source=str(OUT.relative_to(ROOT)))
    check_headways(tt)
    return tt


def check_headways(tt: Timetable) -> None:
    """Refuse overtaking or successive trains closer than MIN_HEADWAY_S at any shared station."""
    for service in tt.service_ids:
        for direction in ("eastbound", "westbound"):
            trips = [t for t in tt.by_service(service) if t.direction == direction]
            for a, b in zip(trips, trips[1:]):
                ta = {s.station: s for s in a.stops}
                for s in b.stops:
                    if s.station in ta:
                        gap = s.time_in_s - ta[s.station].time_in_s
                        if gap < MIN_HEADWAY_S:
                            raise SystemExit(f"{b.trip_id} follows {a.trip_id} at {s.station} only "
                                             f"{gap:.0f} s later (minimum {MIN_HEADWAY_S} s)")


def report(tt: Timetable, sched: Scheduler) -> str:
    from netsim.timetable import annual_trips_by_period, trips_per_hour
    from optimise.tariffs import load_tariff

    lines = []
    for service in tt.service_ids:
        ts = tt.by_service(service)
        eb = [t for t in ts if t.direction == "eastbound"]
        wb = [t for t in ts if t.direction == "westbound"]
        lines.append(f"{service}: {len(ts)} trips ({len(eb)} eastbound, {len(wb)} westbound)")
        he = trips_per_hour(eb, "JAM", at="departure")
        hw = trips_per_hour(wb, "JAM", at="arrival")
        lines.append("  hour  " + " ".join(f"{h:>2d}" for h in range(4, 26)))
        lines.append("  EB    " + " ".join(f"{he.get(h, 0):>2d}" for h in range(4, 26)))
        lines.append("  WB    " + " ".join(f"{hw.get(h, 0):>2d}" for h in range(4, 26)))
    counts = annual_trips_by_period(tt, load_tariff("coned_tou_allen2022"))
    published = {"summer_peak": 4299, "winter_peak": 8597, "off_peak": 10286}
    lines.append("eastbound trains in 2022 per Con Edison period (ours vs Allen 2022 Table 5.5):")
    for k, v in published.items():
        lines.append(f"  {k:12s} {counts[k]:6d}  {v:6d}  {100 * (counts[k] - v) / v:+.1f} %")
    lines.append(f"  {'total':12s} {sum(counts.values()):6d}  {sum(published.values()):6d}")
    lines.append("scheduled running times [s] (flat-out -> scheduled), load offpeak / peak:")
    for (a, b, load), t in sorted(sched.flat_out_s.items()):
        lines.append(f"  {a}-{b} {load:8s} {t:6.1f} -> {sched.running_time_s(a, b, load)}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="verify the committed file, write nothing")
    ap.add_argument("--report", action="store_true", help="print the timetable's numbers")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    sched = Scheduler()
    tt = build(sched)
    text = timetable_csv(tt)
    parse_timetable(text, sched.line, source="(generated)")   # the loader's checks must pass
    if args.report:
        print(report(tt, sched))
    if args.check:
        if not args.out.exists():
            print(f"{args.out}: missing; run without --check to generate it", file=sys.stderr)
            return 1
        if args.out.read_bytes() != text.encode("utf-8"):
            print(f"{args.out}: differs from what the generator produces; regenerate it",
                  file=sys.stderr)
            return 1
        print(f"{args.out}: reproduced exactly ({len(tt)} trips)")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(text.encode("utf-8"))
    print(f"wrote {args.out} ({len(tt)} trips)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
