"""Benchmark of the TPS kernel (issues #2, #15): steps per second of the compiled kernel and of
the Python reference (netsim.tps.KERNEL), the first call's cost (numba's cache or a compile),
and one Jamaica - East New York profile at the default tick and at 0.01 s; with --replans, the
re-plans of a network weekday (their states captured in the day, then each re-planned again):
the compiled search (netsim._tps_kernel.replan_search) against the run-by-run search, which
must choose the same.
Run: python bench/bench_tps.py [--replans]"""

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


def replans(repeat: int = 5) -> None:
    """The weekday's re-plans on the network (issue #15), timed outside the day."""
    import math
    import tempfile

    from netsim import driving, simulation
    from netsim.runner import RunConfig, VehicleBook, make_planner, make_supply
    from netsim.simulation import DaySimulation, SimOptions
    from netsim.timetable import load_timetable
    line = load_line("data/lines/babylon.yaml")
    trips = list(load_timetable("timetables/babylon_2022.csv", line).by_service("weekday"))
    book = VehicleBook("data/vehicles/m7_10car.yaml")
    cfg = RunConfig(timetable="timetables/babylon_2022.csv", supply="network", tick_s=1.0, plans="optimal",
                    plan_cache_dir=tempfile.mkdtemp())
    cases = []
    real = driving.replan_rest

    def capture(state, left, dt, keep=False):
        cases.append((state.tp, state.path, state.plan, state.curves, state.snapshot(), left, dt, keep))
        return real(state, left, dt, keep=keep)
    simulation.replan_rest = capture
    try:
        sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load), SimOptions(tick_s=1.0),
                            supply=make_supply(cfg, line), planner=make_planner(cfg, line), service_id="weekday")
        sim.run()
    finally:
        simulation.replan_rest = real

    def states():
        out = []
        for tp, path, plan, curves, snap, *_ in cases:
            r = SegmentRun(tp, path, plan, curves=curves)
            r.restore(snap)
            r._pack()                  # (in the day the run's kernel state is current)
            out.append(r)
        return out

    def search(fn):
        runs = states()
        t0 = time.perf_counter()
        got = [fn(r, driving._FLAT[bool(r.plan.regen)], c[5], c[6], c[7], max(c[5], 0.0) * 2.0 + 600.0)
               for r, c in zip(runs, cases)]
        return time.perf_counter() - t0, got
    t_c = min(search(driving._replan_compiled)[0] for _ in range(repeat))
    t_r = min(search(driving._replan_runs)[0] for _ in range(max(1, repeat // 2)))
    a, b = search(driving._replan_compiled)[1], search(driving._replan_runs)[1]
    same = all((x.plan, x.kind, x.runs) == (y.plan, y.kind, y.runs)
               and (x.predicted_s == y.predicted_s or (math.isnan(x.predicted_s) and math.isnan(y.predicted_s)))
               for x, y in zip(a, b))
    kinds = {k: sum(1 for x in a if x.kind == k) for k in ("kept", "coasting", "flat-out")}
    n = len(cases)
    print(f"weekday re-plans: {n} ({kinds}), {sum(x.runs for x in a)} runs")
    print(f"  compiled search: {t_c:.4f} s ({t_c / n * 1e6:.1f} us a re-plan)")
    print(f"  run-by-run search (CoastTrials): {t_r:.4f} s ({t_r / n * 1e6:.1f} us a re-plan)")
    print(f"  the same re-plans: {same}")
    if not same:
        raise SystemExit(1)


def main() -> None:
    if "--replans" in sys.argv[1:]:
        replans()
        return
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
