"""Benchmark of the TPS kernel (issues #2, #15): steps per second of the compiled kernel and of
the Python reference (netsim.tps.KERNEL), the first call's cost (numba's cache or a compile),
and one Jamaica - East New York profile at the default tick and at 0.01 s.
Run: python bench/bench_tps.py"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import netsim.tps as tps  # noqa: E402
from netsim.driving import DEFAULT_DT_S, run_profile  # noqa: E402
from netsim.line import load_line  # noqa: E402
from netsim.tps import DrivingPlan, PathCurves, SegmentRun  # noqa: E402
from netsim.vehicle import load_vehicle, train_params  # noqa: E402


def best_of(fn, n=5):
    best = float("inf")
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    tp = train_params(load_vehicle("data/vehicles/m7_10car.yaml"), "peak")
    path = load_line("data/lines/jamaica_eny.yaml").path("JAM", "ENY")
    plan = DrivingPlan(regen=True)
    t_curves, curves = best_of(lambda: PathCurves(tp, path, v_cap=tp.max_speed_m_per_s))
    print(f"braking envelope of the path (one-off, cacheable): {t_curves * 1e3:.2f} ms")
    t0 = time.perf_counter()
    SegmentRun(tp, path, plan, curves=curves).advance(1.0)
    print(f"first compiled run (numba import and its cache, or a compile): {time.perf_counter() - t0:.2f} s")
    for kernel in ("compiled", "python"):
        tps.KERNEL = kernel
        for dt in (DEFAULT_DT_S, 1.0, 0.01):
            def one():
                run = SegmentRun(tp, path, plan, curves=curves)
                n = 0
                while not run.arrived:
                    run.advance(dt)
                    n += 1
                return run, n
            t, (run, n) = best_of(one, 3 if dt < 0.1 else 7)
            print(f"{kernel:8s} JAM-ENY at dt={dt:5.2f} s: {t * 1e3:8.2f} ms for {n:6d} ticks "
                  f"({n / t:,.0f} ticks/s, {t / n * 1e6:.1f} us/tick), running time {run.t:.2f} s")
    tps.KERNEL = "compiled"
    t, res = best_of(lambda: run_profile(tp, path, plan, DEFAULT_DT_S), 5)
    print(f"run_profile (recorded, envelope included) at {DEFAULT_DT_S} s: {t * 1e3:.2f} ms")
    # fidelity (issue #13): the peak power over any step against the rating, and the tick error
    peak = max(r.e_trac_j / r.dt for r in res.run.records if r.dt > 0) / tp.max_power_w
    fine = run_profile(tp, path, plan, 0.01, record=False)
    print(f"peak step traction power / rating: {peak:.6f}; running time at {DEFAULT_DT_S} s vs 0.01 s: "
          f"{(res.running_time_s / fine.running_time_s - 1) * 100:+.4f} %, net energy "
          f"{(res.net_energy_kwh / fine.net_energy_kwh - 1) * 100:+.4f} %")


if __name__ == "__main__":
    main()
