"""Dense service (issue #11): the bundled weekday with two copies of every trip shifted by +4
and +8 minutes (3x), and with one copy (+4 min, 2x), against the 1x weekday, each run to the
end with the ideal and the network supply. Reports wall time, signal waits, delays,
re-plans (and their share of the wall time) and the ledgers; the performance target is
3x weekday with the network supply in at most 3x the wall time of the 1x weekday.

Run: python bench/bench_dense.py [--supply network|ideal|both] [--factors 1,2,3] [--plot FILE]"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from netsim.line import load_line  # noqa: E402
from netsim.runner import RunConfig, VehicleBook, check_day_balance, make_planner, make_supply  # noqa: E402
from netsim.simulation import DaySimulation, SimOptions  # noqa: E402
from netsim.timetable import load_timetable  # noqa: E402

SHIFTS_MIN = (4, 8)          # the copies


def dense_trips(trips, factor: int, window_s: tuple[float, float] | None = None):
    """The trips (those first departing within ``window_s``, if given) with factor - 1
    copies shifted by 4 and 8 minutes; copies' ids get a suffix (+4, +8)."""
    base = [t for t in trips if window_s is None or window_s[0] <= t.first_departure_s < window_s[1]]
    out = list(base)
    for m in SHIFTS_MIN[:factor - 1]:
        d = 60.0 * m
        for t in base:
            out.append(t.shifted(d, f"{t.trip_id}+{m}"))
    return out


def run_day(line, trips, supply: str, planner=None, tick_s: float = 1.0, batch: bool = True):
    cfg = RunConfig(timetable="-", supply=supply, tick_s=tick_s, plans="optimal",
                    plan_cache_dir=tempfile.mkdtemp())
    book = VehicleBook("data/vehicles/m7_10car.yaml")
    planner = planner or make_planner(cfg, line)
    sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                        SimOptions(tick_s=tick_s, record_series=True, batch=batch),
                        supply=make_supply(cfg, line), planner=planner, service_id="weekday")
    t0, c0 = time.perf_counter(), time.process_time()
    day = sim.run()
    wall = time.perf_counter() - t0
    sim.cpu_s = time.process_time() - c0
    err = check_day_balance(day, tick_s)
    return day, wall, err, sim


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--supply", default="both", choices=("ideal", "network", "both"))
    ap.add_argument("--factors", default="1,2,3")
    ap.add_argument("--plot", help="write the benchmark figure (wall time and delays by density)")
    ap.add_argument("--no-batch", action="store_true",
                    help="step the trains one at a time (SimOptions.batch=False, the reference)")
    args = ap.parse_args()
    line = load_line("data/lines/babylon.yaml")
    trips = list(load_timetable("timetables/babylon_2022.csv", line).by_service("weekday"))
    supplies = ("ideal", "network") if args.supply == "both" else (args.supply,)
    factors = [int(f) for f in args.factors.split(",")]
    table = {}
    for supply in supplies:
        for f in factors:
            tr = dense_trips(trips, f)
            day, wall, err, sim = run_day(line, tr, supply, batch=not args.no_batch)
            s = day.summary
            table[(supply, f)] = (wall, s, sim.cpu_s)
            print(f"{supply:8s} {f}x: {len(tr):4d} trips, wall {wall:6.1f} s, CPU {sim.cpu_s:6.1f} s "
                  f"({sim.ticks:,} ticks), ledger error {err:.1e}, "
                  f"signal waits {s['signal_wait_s'] / 60:7.1f} min ({s['signal_stops']} stops), "
                  f"mean delay {s['mean_delay_s']:5.1f} s, max {s['max_delay_s']:6.1f} s, "
                  f"\n{'':14s}punctual 1/3/5 min {s['punctuality_1min']:.3f}/{s['punctuality_3min']:.3f}/"
                  f"{s['punctuality_5min']:.3f}, re-plans {s['replans']} ({sim.replan_runs} rest-of-leg runs) "
                  f"({s['replan_wall_s']:.2f} s = {100 * s['replan_wall_s'] / wall:.1f} % of the wall)",
                  flush=True)
    for supply in supplies:
        if (supply, 1) in table and (supply, 3) in table:
            r = table[(supply, 3)][0] / table[(supply, 1)][0]
            rc = table[(supply, 3)][2] / table[(supply, 1)][2]
            print(f"{supply}: 3x / 1x wall time = {r:.2f}, CPU time = {rc:.2f} (target <= 3)")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        for supply in supplies:
            fs = [f for f in factors if (supply, f) in table]
            ax[0].plot(fs, [table[(supply, f)][0] for f in fs], "o-", label=f"{supply} supply")
            ax[1].plot(fs, [table[(supply, f)][1]["signal_wait_s"] / 60 for f in fs], "o-",
                       label=f"{supply}: signal waits [min]")
            ax[1].plot(fs, [table[(supply, f)][1]["mean_delay_s"] for f in fs], "s--",
                       label=f"{supply}: mean delay [s]")
        if ("network", 1) in table:
            ax[0].plot(factors, [3 * table[("network", 1)][0] * f / 3 for f in factors], ":", color="grey",
                       label="linear in trips from 1x (network)")
        ax[0].set_xlabel("weekday trips (x the bundled 2022 timetable)")
        ax[0].set_ylabel("wall time of the day [s]")
        ax[1].set_xlabel("weekday trips (x the bundled 2022 timetable)")
        for a in ax:
            a.set_xticks(factors)
            a.grid(True, alpha=0.3)
            a.legend(fontsize=8)
        fig.suptitle("Dense service on the Babylon line: copies of every weekday trip at +4, +8 min")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
