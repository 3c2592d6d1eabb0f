"""Benchmark: energy-optimal speed profile of one Babylon segment (issue #3).

Run from the repository root: python bench/bench_profiles.py
Target: one segment optimised in at most 2 s at the default resolution (20 m x 0.1 m/s) on
the 2-core machine; the GA baseline's time is reported beside it. Running time: flat-out
+ 10 % (a typical timetable margin), receptivity 1 and 0, M7 10-car peak.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from netsim.driving import flat_out_run  # noqa: E402
from netsim.line import load_line  # noqa: E402
from netsim.foundation.paths import bundled_file  # noqa: E402
from netsim.vehicle import load_vehicle, train_params  # noqa: E402
from optimise.profiles import optimise_dp, optimise_ga  # noqa: E402


def timed(fn, n=3):
    best, out = None, None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    return best, out


def main() -> None:
    line = load_line(bundled_file("lines", "babylon.yaml"))
    tp = train_params(load_vehicle(bundled_file("vehicles", "m7_10car.yaml")), "peak")
    segs = [("RVC", "BWN"), ("SAB", "VSM"), ("JAM", "SAB"), ("WGH", "SFD")]
    print(f"{'segment':9} {'km':>5} {'T [s]':>6} {'rec':>4} | {'DP [s]':>6} {'E_dp kWh':>9} {'t_dp':>6} "
          f"{'runs':>5} | {'GA [s]':>6} {'E_ga kWh':>9} {'t_ga':>6} | {'DP gain':>7}")
    worst = 0.0
    for a, b in segs:
        path = line.path(a, b)
        T = round(1.10 * flat_out_run(tp, path).running_time_s, 1)
        for rec in (1.0, 0.0):
            t_dp, dp = timed(lambda: optimise_dp(tp, path, T, rec))
            t_ga, ga = timed(lambda: optimise_ga(tp, path, T, rec), n=1)
            worst = max(worst, t_dp)
            gain = 100 * (1 - dp.net_energy_kwh / ga.net_energy_kwh)
            print(f"{a}-{b:5} {path.length_m / 1000:5.2f} {T:6.1f} {rec:4.1f} | {t_dp:6.2f} {dp.net_energy_kwh:9.2f} "
                  f"{dp.running_time_s:6.1f} {dp.info['kernel_runs']:5d} | {t_ga:6.2f} {ga.net_energy_kwh:9.2f} "
                  f"{ga.running_time_s:6.1f} | {gain:6.1f}%")
    print(f"slowest DP segment: {worst:.2f} s (target <= 2 s)")
    long_section(tp)
    print(f"load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


def long_section(tp) -> None:
    """Issue #14: a 50 km section (level, 120 km/h with an 80 km/h zone from 22 to 32 km) at
    the default resolution, target <= 2 s; the time split into the DP (build + lambda search)
    and the kernel runs of the export (fit and polish)."""
    from netsim.line import Line, LineFile
    line = Line(LineFile.model_validate({
        "schema_version": 1, "name": "50 km section", "stations": [
            {"code": "A", "name": "A", "chainage_m": 0.0}, {"code": "B", "name": "B", "chainage_m": 50000.0}],
        "gradients": [{"start_m": 0.0, "grade_permille": 0.0}],
        "speed_limits": [{"start_m": 0.0, "limit_kmh": 120.0}, {"start_m": 22000.0, "limit_kmh": 80.0},
                         {"start_m": 32000.0, "limit_kmh": 120.0}]}))
    path = line.path("A", "B")
    T = round(1.06 * flat_out_run(tp, path).running_time_s, 1)
    for rec in (1.0, 0.0):
        t0 = time.perf_counter()
        o = optimise_dp(tp, path, T, rec)
        wall = time.perf_counter() - t0
        i = o.info
        print(f"50 km, T {T:.1f} s, rec {rec:g}: {wall:.1f} s in all (target <= 2 s): build "
              f"{i['build_time_s']:.2f} s, {i['lambda_iterations']} DP solves {i['lambda_search_time_s']:.1f} s, "
              f"{i['kernel_runs']} kernel runs {wall - i['build_time_s'] - i['lambda_search_time_s']:.1f} s; "
              f"{o.net_energy_kwh:.2f} kWh in {o.running_time_s:.1f} s [{o.status}, {i['braking']} braking]")


if __name__ == "__main__":
    main()
