"""Benchmark: a 30-train snapshot of the branched LIRR network (Babylon + Long Beach branch +
Jamaica - East New York, data/railways) by the general nodal solve (power.mesh), against
today's chain solver (power.network, Babylon) with the same trains (issue 16 target: within
2x).

    python bench/bench_networks.py [--trains 30] [--snapshots 100] [--repeat 20] [--ticks 200]

The same trains: each snapshot draws trains on the network's routes (60 % Babylon, 25 % Long
Beach, 15 % Atlantic; 2/3 motoring 0.3-6 MW, 1/3 braking 0.3-4 MW); the chain solver gets the
same powers and tracks at the same distances from Jamaica along the Babylon line. Also timed:
the mesh solve of the Babylon chain itself (same topology as the chain solver: the cost of the
general method alone), and the numpy reference backend. Each time is the best of three runs;
prints the machine load (uptime).

A day solves a sequence: ``--ticks`` one-second ticks of the same trains moving (5-30 m/s)
with drifting powers, each tick solved cold and warm-started from the last tick's snapshot,
by the mesh solve on the branched network and by the chain solver on Babylon (median per
tick, and the Newton iterations).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from netsim.infrastructure import load_infrastructure  # noqa: E402
from netsim.network_supply import RailwaySupply, load_railway_supply  # noqa: E402
from power import build_network, load_network  # noqa: E402
from power.mesh import MeshNetwork, mesh_from_chain  # noqa: E402


def draw(rng, net, n):
    routes = list(net.routes)
    rr = [routes[i] for i in rng.choice(len(routes), n, p=[0.6, 0.25, 0.15])]
    x = np.array([rng.uniform(net.route(r).sections[0].start_m, net.route(r).sections[-1].end_m)
                  for r in rr])
    tr = rng.integers(0, 2, n)
    regen = rng.random(n) < 1 / 3
    p = np.where(regen, -rng.uniform(0.3e6, 4e6, n), rng.uniform(0.3e6, 6e6, n))
    return rr, tr, x, p


def timed(fn, repeat, best_of=3):
    """Per call [s]: the best of ``best_of`` runs of ``repeat`` calls (a shared, loaded
    machine: the best run is the one least disturbed)."""
    fn()
    best = float("inf")
    for _ in range(best_of):
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        best = min(best, (time.perf_counter() - t0) / repeat)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trains", type=int, default=30)
    ap.add_argument("--snapshots", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--ticks", type=int, default=200)
    a = ap.parse_args()
    print("load:", os.popen("uptime").read().strip())
    net = load_infrastructure(ROOT / "data/railways/lirr_jamaica.yaml")
    sup = load_railway_supply(ROOT / "data/railways/lirr_jamaica_supply.yaml", net)
    ref = RailwaySupply(net, sup.cfg)
    ref.mesh = MeshNetwork(sup.mesh.graph, sup.mesh.rectifiers, sup.mesh.limits,
                           edge_order=sup.mesh.section_ends, backend="numpy")
    cfg = load_network(ROOT / "data/networks/babylon.yaml")
    chain = build_network(cfg)
    chain_mesh, locate = mesh_from_chain(cfg)
    rng = np.random.default_rng(16)
    t_mesh, t_chain, t_cmesh, t_ref, its = [], [], [], [], []
    for k in range(a.snapshots):
        rr, tr, x, p = draw(rng, net, a.trains)
        sec, etr, off = sup.locate(rr, tr, x)
        snap = sup.mesh.solve(sec, etr, off, p)
        snap.assert_ok()
        its.append(snap.iterations)
        t_mesh.append(timed(lambda: sup.mesh.solve(sec, etr, off, p), a.repeat))
        # the same trains on the chain: distance from Jamaica, within the Babylon line
        xc = np.clip(np.abs(x), cfg.line_start_m, cfg.line_end_m)
        t_chain.append(timed(lambda: chain.solve(tr, xc, p), a.repeat))
        cs, co = locate(xc)
        t_cmesh.append(timed(lambda: chain_mesh.solve(cs, tr, co, p), a.repeat))
        if k < 10:
            t_ref.append(timed(lambda: ref.mesh.solve(sec, etr, off, p), max(2, a.repeat // 5)))
    med = {k: statistics.median(v) * 1e6 for k, v in
           (("mesh", t_mesh), ("chain", t_chain), ("cmesh", t_cmesh), ("ref", t_ref))}
    print(f"{a.trains} trains, {a.snapshots} snapshots (median per snapshot):")
    print(f"  branched network, mesh solve (numba)   {med['mesh']:8.1f} us   "
          f"({statistics.median(its):.0f} Newton iterations)")
    print(f"  Babylon chain, chain solver (numba)    {med['chain']:8.1f} us")
    print(f"  Babylon chain, mesh solve (numba)      {med['cmesh']:8.1f} us")
    print(f"  branched network, mesh solve (numpy)   {med['ref']:8.1f} us   (first 10)")
    print(f"  ratio branched mesh / chain solver     {med['mesh'] / med['chain']:8.2f}  "
          "(target <= 2)")
    sequence(net, sup, cfg, chain, a)


def sequence(net, sup, cfg, chain, a) -> None:
    """Ticks of the same trains: cold against warm-started solves, mesh and chain."""
    rng = np.random.default_rng(1616)
    rr, tr, x, p = draw(rng, net, a.trains)
    lo = np.array([net.route(r).sections[0].start_m for r in rr])
    hi = np.array([net.route(r).sections[-1].end_m for r in rr])
    speed = rng.uniform(5.0, 30.0, a.trains) * np.where(tr == 0, 1.0, -1.0)
    t = {k: [] for k in ("mc", "mw", "cc", "cw")}
    its = {k: [] for k in t}
    prev_m = prev_c = None
    reps = max(2, a.repeat // 4)
    for _ in range(a.ticks):
        x = np.clip(x + speed, lo, hi)
        p = np.clip(p + rng.normal(0.0, 2e5, a.trains), -4e6, 6e6)
        sec, etr, off = sup.locate(rr, tr, x)
        xc = np.clip(np.abs(x), cfg.line_start_m, cfg.line_end_m)
        runs = {"mc": lambda: sup.mesh.solve(sec, etr, off, p),
                "mw": lambda: sup.mesh.solve(sec, etr, off, p, warm=prev_m),
                "cc": lambda: chain.solve(tr, xc, p),
                "cw": lambda: chain.solve(tr, xc, p, warm=prev_c)}
        for k, fn in runs.items():
            t[k].append(timed(fn, reps))
            its[k].append(fn().iterations)
        prev_m, prev_c = runs["mw"](), runs["cw"]()
    med = {k: statistics.median(v) * 1e6 for k, v in t.items()}
    mit = {k: statistics.mean(v) for k, v in its.items()}
    print(f"{a.ticks} one-second ticks of the same {a.trains} trains (median per tick, "
          "mean Newton iterations):")
    print(f"  branched network, mesh solve, cold     {med['mc']:8.1f} us   ({mit['mc']:.1f})")
    print(f"  branched network, mesh solve, warm     {med['mw']:8.1f} us   ({mit['mw']:.1f})")
    print(f"  Babylon chain, chain solver, cold      {med['cc']:8.1f} us   ({mit['cc']:.1f})")
    print(f"  Babylon chain, chain solver, warm      {med['cw']:8.1f} us   ({mit['cw']:.1f})")
    print(f"  ratio warm mesh / warm chain solver    {med['mw'] / med['cw']:8.2f}")


if __name__ == "__main__":
    main()
