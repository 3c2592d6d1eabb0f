"""Benchmark of the multi-train simulation (issues #4, #15): a full weekday of babylon_2022.csv
at a 1 s tick, ideal or network supply: wall and CPU time of a warm day (the best of
``--repeat`` runs: CPU time is the steadier figure on a shared machine), the peak memory
of a day with its per-tick series, and with ``--profile`` where the time goes (kernel,
re-plans, supply, the simulation's own per-tick work; on the network the compiled coupled
loop, netsim._coupled_kernel, steps the trains and solves the network in one call for many
ticks: it is a part of its own).
Targets (#15): ideal at most 0.7 s, network at most 2.0 s wall, memory at most 150 MiB,
network / ideal at most 2.5 (``--ratio``: both supplies in one process, their warm runs taken
in turn, so that both see the same machine).
Run: python bench/bench_simulation.py [--supply network] [--repeat 3] [--profile] [--ratio]"""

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


PARTS = (("coupled loop (compiled: trains + network)", ("netsim._coupled_kernel.",)),
         ("kernel (tps, physics, line)", ("netsim/tps.py", "netsim/physics.py", "netsim/line.py",
                                         "netsim._tps_kernel.")),
         ("re-plans (driving)", ("netsim/driving.py",)),
         ("supply (power, coupling, supply)", ("power/", "netsim/coupling.py", "netsim/supply.py",
                                               "power._kernel.")),
         ("simulation (own per-tick work)", ("netsim/simulation.py",)),
         ("SimPy", ("simpy/",)))


def profile(run) -> None:
    """Own time (cProfile tottime) by part of the code; builtins and numpy calls count to the
    part that calls them."""
    import cProfile
    import pstats
    pr = cProfile.Profile()
    pr.enable()
    run()
    pr.disable()
    st = pstats.Stats(pr).stats
    own: dict[str, float] = {}
    for (file, _, func), (_, _, tt, _, callers) in st.items():
        # (a compiled kernel's call is a builtin named after its module)
        part = next((name for name, keys in PARTS if any(k in file or k in func for k in keys)), None)
        if part is None and callers:       # a builtin: to its heaviest caller's part
            cf = max(callers.items(), key=lambda kv: kv[1][2])[0][0]
            part = next((name for name, keys in PARTS if any(k in cf for k in keys)), "other")
        own[part or "other"] = own.get(part or "other", 0.0) + tt
    total = sum(own.values())
    print(f"  profile (cProfile, {total:.1f} s with its overhead):")
    for name, t in sorted(own.items(), key=lambda kv: -kv[1]):
        print(f"    {name:36s} {t:6.2f} s  {100 * t / total:5.1f} %")


def ratio(args, line, trips, book, cfg, planner) -> None:
    """The network and the ideal day, a warm run of each in turn (--repeat of each, the best
    taken): the coupled / ideal ratio of #15 from one machine state."""
    from dataclasses import replace

    def once(c):
        sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                            SimOptions(tick_s=args.tick, record_series=True, batch=not args.no_batch),
                            supply=make_supply(c, line), planner=planner, service_id=args.service)
        t0 = time.perf_counter()
        sim.run()
        return time.perf_counter() - t0
    cfgs = {"network": replace(cfg, supply="network"), "ideal": replace(cfg, supply="ideal")}
    for c in cfgs.values():          # (plans and compiled code loaded)
        once(c)
    best = {k: float("inf") for k in cfgs}
    for _ in range(max(1, args.repeat)):
        for k, c in cfgs.items():
            best[k] = min(best[k], once(c))
    r = best["network"] / best["ideal"]
    print(f"{args.service}, tick {args.tick:g} s, warm, best of {max(1, args.repeat)} each, in turn: "
          f"network {best['network']:.3f} s, ideal {best['ideal']:.3f} s; network / ideal {r:.2f} "
          f"(target 2.5: {'met' if r <= 2.5 else 'not met'})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--supply", default="ideal", choices=("ideal", "network"))
    ap.add_argument("--service", default="weekday")
    ap.add_argument("--tick", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=2, help="warm runs (the best is reported)")
    ap.add_argument("--profile", action="store_true", help="one more run under cProfile: time by part")
    ap.add_argument("--no-batch", action="store_true",
                    help="step the trains one at a time (SimOptions.batch=False, the reference)")
    ap.add_argument("--per-tick", action="store_true",
                    help="network: a compiled call per tick and re-step round from Python "
                         "(simulation.COUPLED_LOOP = False, the coupled loop's reference)")
    ap.add_argument("--plans", default="optimal", choices=("optimal", "coasting"),
                    help="optimal: the DP plans (bundled cache in data/plans); coasting: the kernel's")
    ap.add_argument("--ratio", action="store_true",
                    help="both supplies, warm runs in turn (--repeat each): network / ideal wall")
    args = ap.parse_args()
    if args.per_tick:
        import netsim.simulation
        netsim.simulation.COUPLED_LOOP = False
    line = load_line("data/lines/babylon.yaml")
    tt = load_timetable("timetables/babylon_2022.csv", line)
    trips = list(tt.by_service(args.service))
    book = VehicleBook("data/vehicles/m7_10car.yaml")
    import tempfile
    cfg = RunConfig(timetable="timetables/babylon_2022.csv", supply=args.supply, tick_s=args.tick,
                    plans=args.plans, plan_cache_dir=tempfile.mkdtemp())

    def once(planner, series=True):
        sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                            SimOptions(tick_s=args.tick, record_series=series, batch=not args.no_batch),
                            supply=make_supply(cfg, line), planner=planner, service_id=args.service)
        t0, c0 = time.perf_counter(), time.process_time()
        res = sim.run()
        return (time.perf_counter() - t0, time.process_time() - c0), res, sim

    planner = make_planner(cfg, line)
    if args.ratio:
        ratio(args, line, trips, book, cfg, planner)
        return
    cold, res, sim = once(planner)
    n_plans = getattr(planner, "computed", len(getattr(planner, "_cache", {})))
    runs = [once(planner) for _ in range(max(1, args.repeat))]
    warm = min(r[0][0] for r in runs)
    warm_cpu = min(r[0][1] for r in runs)
    res, sim = runs[-1][1], runs[-1][2]
    tracemalloc.start()
    once(planner)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    train_ticks = len(res.series["time_s"])
    s_replans = res.summary["replans"]
    print(f"{args.service}, {args.supply} supply, tick {args.tick:g} s: {len(trips)} trips, "
          f"{sim.ticks} clock ticks, {train_ticks:,} train-ticks")
    mode = ("one train at a time" if not sim._batching else
            "the compiled coupled loop, many ticks per call" if sim._loop is not None else
            "several quiet ticks per call" if args.supply == "ideal" else
            "one compiled call per tick for all trains")
    print(f"  {mode} (SimOptions.batch, simulation.COUPLED_LOOP); {s_replans} re-plans")
    print(f"  cold ({args.plans} plans, {n_plans} computed, the rest from data/plans): {cold[0]:.2f} s wall")
    print(f"  warm (plans cached, best of {len(runs)}): {warm:.2f} s wall, {warm_cpu:.2f} s CPU "
          f"({warm_cpu / max(train_ticks, 1) * 1e6:.1f} us CPU per train-tick, "
          f"{warm_cpu / max(sim.ticks, 1) * 1e6:.1f} us per clock tick)")
    print(f"  peak traced memory of one day:  {peak / 2**20:.1f} MiB; process max RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")
    if args.profile:
        profile(lambda: once(planner))
    s = res.summary
    print(f"  net energy {s['net_energy_kwh']:,.0f} kWh, energy check {s.get('energy_balance_error', 0):.2e}")


if __name__ == "__main__":
    main()
