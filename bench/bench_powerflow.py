"""Benchmark: one power-flow snapshot of the Babylon network (issue 5 target: <= 100 us
with 20 trains, mixed traction and regeneration; issue 15: <= 60 us with 30 trains, run with
``--trains 30``, and 20 trains ~38 us or better).

    python bench/bench_powerflow.py [--wess] [--snapshots 200] [--repeat 50]
    python bench/bench_powerflow.py --replay-day [40000]

Prints the median time per snapshot over many different random snapshots, the Newton
iterations they needed, a breakdown (argument checks, compiled kernel, result object,
ledger), the cost by number of trains, the warm start (each snapshot solved again one tick
later, warm-started from the first: trains 20 m on, powers within 5 %), and the numpy
reference backend for comparison.

``--replay-day N``: the first N solves of a coupled Babylon weekday (optimal plans, 1 s tick)
recorded from the per-tick path and replayed in order in one compiled loop through
``power._kernel.tick_solve`` with one work area, as the coupled loop calls it: the time per
solve without any Python (issue #15: the solve's fixed set-up).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import power  # noqa: E402
from power._kernel import solve_kernel  # noqa: E402

NET = Path(__file__).resolve().parents[1] / "data" / "networks" / "babylon.yaml"
WESS = NET.parent / "babylon_wess_example.yaml"


def snapshots(rng, count, n, line_end):
    """Random but plausible snapshots: ~2/3 of trains motoring (0.3-6 MW, the upper end
    a 10-car M7 at full power), ~1/3 braking (0.3-4 MW offered)."""
    out = []
    for _ in range(count):
        tr = rng.integers(0, 2, n).astype(np.int64)
        x = rng.uniform(0.0, line_end, n)
        regen = rng.random(n) < 1 / 3
        p = np.where(regen, -rng.uniform(0.3e6, 4e6, n), rng.uniform(0.3e6, 6e6, n))
        out.append((tr, x, p))
    return out


def per_call(fn, repeat):
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat


def median_us(net, snaps, repeat, soc, detail=False):
    times = []
    for tr, x, p in snaps:
        times.append(per_call(lambda: net.solve(tr, x, p, soc, 1.0), repeat))
    if not detail:
        return 1e6 * statistics.median(times), 1e6 * max(times)
    t = np.array(times) * 1e6
    k = int(t.argmax())
    tr, x, p = snaps[k]
    again = 1e6 * min(per_call(lambda: net.solve(tr, x, p, soc, 1.0), repeat) for _ in range(5))
    return float(np.median(t)), float(np.percentile(t, 95)), float(t.max()), again, k


def replay_day(count: int, runs: int = 7) -> None:
    """See the module's docstring (``--replay-day``)."""
    import tempfile
    from numba import njit
    from netsim.line import load_line
    from netsim.runner import RunConfig, VehicleBook, make_planner, make_supply
    import netsim.simulation as sim_mod
    from netsim.timetable import load_timetable
    from power import _kernel
    root = Path(__file__).resolve().parents[1]
    sim_mod.COUPLED_LOOP = False          # (the per-tick path calls tick_solve from Python)
    line = load_line(root / "data/lines/babylon.yaml")
    tt = load_timetable(root / "timetables/babylon_2022.csv", line)
    trips = list(tt.by_service("weekday"))
    book = VehicleBook(root / "data/vehicles/m7_10car.yaml")
    cfg = RunConfig(timetable=str(root / "timetables/babylon_2022.csv"), supply="network",
                    tick_s=1.0, plans="optimal", plan_cache_dir=tempfile.mkdtemp())
    rec, first = [], []
    real = _kernel.tick_solve
    fill, O_ELEM = _kernel.bus_fill, _kernel.O_ELEM

    def recording(*a):
        if not first:
            first.append(a)
        r = tuple(np.array(x) if isinstance(x, np.ndarray) else x for x in a[3:17])
        c = real(*a)
        if len(rec) < count and c & 7 != 7:     # (7: filled and called again, kept then)
            rec.append(r)
        return c
    _kernel.tick_solve = recording
    try:
        sim_mod.DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                              sim_mod.SimOptions(tick_s=1.0, record_series=False),
                              supply=make_supply(cfg, line), planner=make_planner(cfg, line),
                              service_id="weekday").run()
    finally:
        _kernel.tick_solve = real
    a0 = first[0]
    off = np.concatenate([[0], np.cumsum([len(r[1]) for r in rec])])

    def cat(k, dt=float):
        return np.concatenate([np.asarray(r[k], dt)[:len(r[1])] for r in rec])
    data = (cat(0, np.int64), cat(1), cat(2), cat(3), cat(4), cat(5), cat(6), cat(7, bool),
            np.stack([np.asarray(r[8], float) for r in rec]),
            np.array([[r[9], r[10], float(r[11]), float(r[12]), r[13]] for r in rec]), off)

    @njit
    def loop(cf, ci, mats, tr, x, p, rate, imax, vcut, aux, ok, soc, sc, off, wf, wi, wb, out,
             vout, ckey, czb, cv0b, sf, si, sb):
        s = 0
        for q in range(off.shape[0] - 1):
            a, b = off[q], off[q + 1]
            while True:
                c = real(cf, ci, mats, tr[a:b], x[a:b], p[a:b], rate[a:b], imax[a:b],
                         vcut[a:b], aux[a:b], ok[a:b], soc[q], sc[q, 0], sc[q, 1],
                         sc[q, 2] != 0.0, sc[q, 3] != 0.0, sc[q, 4], wf, wi, wb, out, vout,
                         ckey, czb, cv0b, sf, si, sb)
                if c & 7 != 7:
                    break
                # (a rectifier pattern not in the cache: filled, the solve again)
                fill(cf, ci, mats, sb, int(out[O_ELEM]), ckey, czb, cv0b)
            s += c
        return s

    def work():
        m = 64
        out = np.zeros(a0[20].shape[0])
        out[_kernel.O_N] = -1.0
        ckey = np.full(a0[22].shape[0], -1, np.int64)
        ckey[-2:] = 0
        nf, ni, nb = _kernel.tick_scratch_sizes(a0[1], m)
        return (np.zeros((5, m)), np.zeros((2, m), np.int64), np.zeros((2, m), bool), out,
                np.empty(m), ckey, a0[23].copy(), a0[24].copy(), np.empty(nf),
                np.empty(ni, np.int64), np.empty(nb, bool))
    loop(*a0[:3], *data, *work())
    best = np.inf
    for _ in range(runs):
        w = work()
        t0 = time.perf_counter()
        loop(*a0[:3], *data, *w)
        best = min(best, time.perf_counter() - t0)
    n = len(rec)
    print(f"replay of a weekday's first {n} solves (mean {off[-1] / n:.1f} trains) in one compiled "
          f"loop, best of {runs}: {best / n * 1e6:.2f} us a solve")


def main() -> int:
    if "--replay-day" in sys.argv:
        i = sys.argv.index("--replay-day")
        replay_day(int(sys.argv[i + 1]) if len(sys.argv) > i + 1 else 40000)
        return 0
    ap = argparse.ArgumentParser()
    ap.add_argument("--wess", action="store_true", help="add the example WESS (3 sites)")
    ap.add_argument("--snapshots", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--trains", type=int, default=20)
    a = ap.parse_args()
    cfg = power.load_network_with_wess(NET, WESS if a.wess else None)
    net = power.build_network(cfg)
    soc = net.initial_state()
    rng = np.random.default_rng(2026)
    snaps = snapshots(rng, a.snapshots, a.trains, cfg.line_end_m)
    for tr, x, p in snaps[:3]:          # compile / warm up
        net.solve(tr, x, p, soc, 1.0)
    its = [net.solve(tr, x, p, soc, 1.0).iterations for tr, x, p in snaps]
    med, p95, worst, again, kw = median_us(net, snaps, a.repeat, soc, detail=True)
    print(f"Babylon network ({net.bus_x.size} busbars, {net.n_wess} WESS), {a.trains} trains, "
          f"{a.snapshots} random snapshots x {a.repeat} repeats, backend {net.backend}")
    print(f"  time per snapshot: median {med:.1f} us, 95th percentile {p95:.1f} us, slowest "
          f"{worst:.1f} us (re-timed: {again:.1f} us, {its[kw]} iterations); target <= 100 us")
    print(f"  Newton iterations: median {statistics.median(its):.0f}, max {max(its)}")

    # breakdown on the median-iteration snapshot
    k = int(np.argsort(its)[len(its) // 2])
    tr, x, p = snaps[k]
    pc, pd = net.wess_available(soc, 1.0)
    n = x.shape[0]
    args = (tr, x, p, p, np.full(n, np.inf), np.full(n, net.v_min), n, net.bus_x, net.slot_ia,
            net.slot_ib, net.slot_x0, net.slot_sign, net.slot_inv_len, net.tracks,
            net.r_own_per_m, net.r_common_per_m, net.bus.y_cond,
            net.sub_bus, net.bus.g, net.sub_e, net.sub_reversible, net.wess_bus,
            net.wess_v_discharge, net.wess_v_charge, pc, pd, net.v_max, net.v_cl, net.v_min,
            net.tol_v, net.tol_p, net.max_iter, net.max_outer, net._zb_all, net._v0b_all,
            net.line_start_m, net.line_end_m, *net.island_band, *net._cold_args,
            *net._bus_cache)
    rep = a.repeat * 20
    t_total = per_call(lambda: net.solve(tr, x, p, soc, 1.0), rep)
    t_kernel = per_call(lambda: solve_kernel(*args), rep)
    res = net.solve(tr, x, p, soc, 1.0)
    t_ledger = per_call(lambda: power.Snapshot.ledger(net.solve(tr, x, p, soc, 1.0)), rep) \
        - t_total
    print(f"  breakdown (snapshot with {its[k]} iterations): total {1e6 * t_total:.1f} us = "
          f"kernel {1e6 * t_kernel:.1f} us + checks/arrays/result object "
          f"{1e6 * (t_total - t_kernel):.1f} us; ledger() on top: {1e6 * t_ledger:.1f} us")
    _ = res

    print("  by number of trains (median us over 50 snapshots):")
    for n in (0, 1, 5, 10, 20, 30):
        s = snapshots(rng, 50, n, cfg.line_end_m)
        m, _ = median_us(net, s, a.repeat, soc)
        print(f"    {n:2d} trains: {m:7.1f} us")

    print("  warm start, next tick (median us over 50 snapshots, cold / warm, iterations):")
    for n in (5, 20, 30):
        tc, tw, ic, iw = [], [], [], []
        for tr, x, p in snapshots(rng, 50, n, cfg.line_end_m):
            prev = net.solve(tr, x, p, soc, 1.0)
            x2 = np.minimum(x + 20.0, cfg.line_end_m)
            p2 = p * rng.uniform(0.95, 1.05, n)
            tc.append(per_call(lambda: net.solve(tr, x2, p2, soc, 1.0), a.repeat))
            tw.append(per_call(lambda: net.solve(tr, x2, p2, soc, 1.0, warm=prev), a.repeat))
            ic.append(net.solve(tr, x2, p2, soc, 1.0).iterations)
            iw.append(net.solve(tr, x2, p2, soc, 1.0, warm=prev).iterations)
        print(f"    {n:2d} trains: {1e6 * statistics.median(tc):7.1f} / {1e6 * statistics.median(tw):7.1f} us"
              f"  ({statistics.mean(ic):.1f} / {statistics.mean(iw):.1f} iterations)")

    netp = power.build_network(cfg, backend="numpy")
    mp, _ = median_us(netp, snaps[:40], max(a.repeat // 5, 5), soc)
    print(f"  numpy reference backend, {a.trains} trains: median {mp:.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
