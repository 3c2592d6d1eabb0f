"""Benchmark: a day on a railway network with its meshed supply (issue #16; ``netsim run
--railway``): a service day of a timetable on the bundled LIRR network around Jamaica, every
tick solved by ``power.mesh`` (warm-started), against the same trips on the Babylon line's chain
supply. Reports the wall time of a warm day (plans cached), the mesh solves and their share, the
warm starts, and the day's ledger on both supplies (the railway's supply adds the branch
substations, so the two differ a little by design).

Run from the repository root:
    python bench/bench_railway_day.py [--timetable timetables/babylon_2022.csv] [--service weekday]
        [--plans coasting|optimal]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import power.mesh as pm  # noqa: E402
from netsim.runner import RunConfig, VehicleBook, load_railway, make_planner, make_supply  # noqa: E402
from netsim.simulation import DaySimulation, SimOptions  # noqa: E402
from netsim.timetable import load_timetable  # noqa: E402
from netsim.line import load_line  # noqa: E402

KEYS = ("net_energy_kwh", "substation_energy_kwh", "line_loss_kwh", "regen_reused_by_trains_kwh",
        "regen_burnt_kwh", "min_train_voltage_v", "mean_delay_s", "network_solves",
        "mean_solver_iterations")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--timetable", default="timetables/babylon_2022.csv")
    ap.add_argument("--service", default="weekday")
    ap.add_argument("--plans", default="coasting", choices=("coasting", "optimal"))
    args = ap.parse_args()
    book = VehicleBook("m7_10car")
    railway = load_railway("lirr_jamaica")
    line = load_line("data/lines/babylon.yaml")
    cache = tempfile.mkdtemp()
    timing = {"solves": 0, "solve_s": 0.0}
    solve = pm.MeshNetwork.solve

    def timed(self, *a, **k):
        t0 = time.perf_counter()
        try:
            return solve(self, *a, **k)
        finally:
            timing["solves"] += 1
            timing["solve_s"] += time.perf_counter() - t0
    pm.MeshNetwork.solve = timed
    out = {}
    for name, net in (("railway (mesh)", railway), ("line (chain)", None)):
        cfg = RunConfig(timetable=args.timetable, supply="network", plans=args.plans,
                        plan_cache_dir=cache, railway="lirr_jamaica" if net is not None else None)
        trips = list(load_timetable(args.timetable, net or line).by_service(args.service))
        planner = make_planner(cfg, line, None if net is None else net.name)

        def day():
            sim = DaySimulation(None if net is not None else line, trips,
                                lambda t: book.get(t.vehicle, t.load), SimOptions(),
                                supply=make_supply(cfg, line, net), planner=planner,
                                service_id=args.service, railway=net)
            return sim.run()
        day()                                          # plans, compiles, caches
        timing.update(solves=0, solve_s=0.0)
        t0 = time.perf_counter()
        res = day()
        wall = time.perf_counter() - t0
        out[name] = res.summary
        mesh = (f"; mesh solves {timing['solves']:,} taking {timing['solve_s']:.1f} s "
                f"({1e6 * timing['solve_s'] / max(timing['solves'], 1):.0f} us each)"
                if net is not None else "")
        print(f"{name}: {len(trips)} trips, warm day {wall:.1f} s{mesh}", flush=True)
    print(f"{'':30s}" + "".join(f"{n:>18s}" for n in out))
    for k in KEYS:
        print(f"{k:30s}" + "".join(f"{s.get(k, float('nan')):>18,.3f}" for s in out.values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
