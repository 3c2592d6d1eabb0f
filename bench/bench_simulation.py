"""Benchmark of the multi-train simulation (issue #4): a full weekday of babylon_2022.csv
with the ideal supply at a 1 s tick (target: at most 3 s wall), and its memory.
Run: python bench/bench_simulation.py [--supply network]"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from netsim.line import load_line  # noqa: E402
from netsim.runner import RunConfig, VehicleBook, make_planner, make_supply  # noqa: E402
from netsim.simulation import DaySimulation, SimOptions  # noqa: E402
from netsim.timetable import load_timetable  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--supply", default="ideal", choices=("ideal", "network"))
    ap.add_argument("--service", default="weekday")
    ap.add_argument("--tick", type=float, default=1.0)
    ap.add_argument("--plans", default="optimal", choices=("optimal", "coasting"),
                    help="optimal: the DP plans (bundled cache in data/plans); coasting: the kernel's")
    args = ap.parse_args()
    line = load_line("data/lines/babylon.yaml")
    tt = load_timetable("timetables/babylon_2022.csv", line)
    trips = list(tt.by_service(args.service))
    book = VehicleBook("data/vehicles/m7_10car.yaml")
    import tempfile
    cfg = RunConfig(timetable="timetables/babylon_2022.csv", supply=args.supply, tick_s=args.tick,
                    plans=args.plans, plan_cache_dir=tempfile.mkdtemp())

    def once(planner, series=True):
        sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                            SimOptions(tick_s=args.tick, record_series=series),
                            supply=make_supply(cfg, line), planner=planner, service_id=args.service)
        t0 = time.perf_counter()
        res = sim.run()
        return time.perf_counter() - t0, res, sim

    planner = make_planner(cfg, line)
    cold, res, sim = once(planner)
    n_plans = getattr(planner, "computed", len(getattr(planner, "_cache", {})))
    warm, res, sim = once(planner)
    tracemalloc.start()
    once(planner)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    train_ticks = len(res.series["time_s"])
    print(f"{args.service}, {args.supply} supply, tick {args.tick:g} s: {len(trips)} trips, "
          f"{sim.ticks} clock ticks, {train_ticks:,} train-ticks")
    print(f"  cold ({args.plans} plans, {n_plans} computed, the rest from data/plans): {cold:.2f} s wall")
    print(f"  warm (plans cached):            {warm:.2f} s wall "
          f"({warm / max(train_ticks, 1) * 1e6:.1f} us per train-tick)")
    print(f"  peak traced memory of one day:  {peak / 2**20:.1f} MiB; process max RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    s = res.summary
    print(f"  net energy {s['net_energy_kwh']:,.0f} kWh, energy check {s.get('energy_balance_error', 0):.2e}")


if __name__ == "__main__":
    main()
