"""Stress generator for the power-flow solver: WESS designs near the Babylon stations and
snapshots of braking and motoring trains around them (the failure modes of the coupled
runs: a regenerating train metres from a store, stores at their thresholds, power- and
energy-limited stores, SoC at either end of the window, islands, with and without the
train rating).

``python -m tests.power.stress [N_DESIGNS] [SNAPSHOTS_PER_DESIGN] [SEED]`` runs it on
both backends and prints every failure (``tests/power/test_power_stress.py`` runs a few
hundred snapshots of it).
"""

from __future__ import annotations

import sys

import numpy as np

from tests.power.conftest import babylon_recorded
from power import WessConfig, build_network, check_invariants, with_wess

# station chainages [m] of the Babylon branch (data/lines/babylon.yaml)
STATIONS_M = np.array([0.0, 4506.2, 11426.3, 14001.3, 16576.2, 19794.9, 21887.1, 24623.0,
                       26393.2, 28163.5, 30094.7])
LINE_END_M = 30095.0
DROOP = 1e-6     # power.solver.CLAMP_DROOP_OHM
RTOL = 1e-6      # invariants: 0.2 m branches (micro-ohms) amplify round-off to ~1e-7


def random_design(rng, n_wess=None):
    """1-10 WESS near distinct stations (0-30 m off), sizes 5-60 kWh, 0.5-3.5 MW."""
    n = int(rng.integers(1, 11)) if n_wess is None else n_wess
    sites = rng.choice(STATIONS_M.size, size=min(n, STATIONS_M.size), replace=False)
    out = []
    for q, s in enumerate(sites):
        off = float(rng.choice([0.0, 0.2, 20.0, -20.0, rng.uniform(-30, 30)]))
        x = float(np.clip(STATIONS_M[s] + off, 1.0, LINE_END_M - 1.0))
        vd = float(rng.choice([780.0, 760.0, 800.0]))
        vc = float(rng.choice([860.0, 840.0, 880.0]))
        out.append(WessConfig(
            name=f"W{q}", chainage_m=x, energy_kwh=float(rng.uniform(5, 60)),
            power_kw=float(rng.uniform(500, 3500)), charge_efficiency=0.95,
            discharge_efficiency=0.95, soc_min=0.1, soc_max=0.9, soc_initial=0.5,
            charge_threshold_v=vc, discharge_threshold_v=vd))
    return out


def random_snapshot(rng, wess):
    """Trains clustered near the stores (1 m - 1 km) and elsewhere, mixed braking and
    motoring; SoC anywhere, or at either end of the window; dt 1 s (or 0.5-5 s)."""
    n = int(rng.integers(1, 16))
    xs = np.array([w.chainage_m for w in wess])
    x = np.empty(n)
    for k in range(n):
        if rng.random() < 0.7:
            d = float(rng.choice([1.0, 5.0, 20.0, rng.uniform(0, 300), rng.uniform(0, 1500)]))
            x[k] = rng.choice(xs) + rng.choice([-1, 1]) * d
        else:
            x[k] = rng.uniform(0, LINE_END_M)
    x = np.clip(x, 0.0, LINE_END_M)
    track = rng.integers(0, 2, n)
    # trains on one track at least 1 m apart (a train is ~260 m long; closer points make
    # branches of micro-ohms, where the invariant check itself loses digits)
    keep = np.ones(n, bool)
    for k in range(n):
        near = (track[:k] == track[k]) & (np.abs(x[:k] - x[k]) < 1.0) & keep[:k]
        keep[k] = not near.any()
    x, track = x[keep], track[keep]
    n = x.size
    brake = rng.random(n) < float(rng.choice([0.3, 0.6, 1.0]))
    p = np.where(brake, -rng.uniform(0.2e6, 5e6, n), rng.uniform(0.0, 6.5e6, n))
    mode = rng.integers(0, 4)
    nw = len(wess)
    soc = (rng.uniform(0.1, 0.9, nw) if mode == 0 else
           np.full(nw, 0.1) if mode == 1 else np.full(nw, 0.9) if mode == 2 else
           rng.choice([0.1, 0.1000001, 0.5, 0.8999999, 0.9], nw))
    dt = 1.0 if rng.random() < 0.8 else float(rng.uniform(0.5, 5.0))
    rating = None if rng.random() < 0.4 else np.maximum(np.full(n, 8204419.0), p)
    return dict(track=track, x=x, p=p, state=soc, dt_s=dt, rating_w=rating)


def borderline_snapshot(rng, net, wess):
    """Few trains, light traction, one braking train 0-30 m from a store offering about
    what that store and the traction can take (an island near the WESS limit, where the
    line losses decide: the failure of the coupled runs)."""
    nw = len(wess)
    soc = rng.uniform(0.1, 0.9, nw)
    if rng.random() < 0.3:
        soc = rng.choice([0.1, 0.9, rng.uniform(0.1, 0.9)], nw)
    dt = 1.0
    pc, _ = net.wess_available(soc, dt)
    q = int(rng.integers(nw))
    n_mot = int(rng.integers(0, 4))
    x = [float(np.clip(wess[q].chainage_m + rng.choice([-1, 1]) * rng.choice(
        [1.0, 6.0, rng.uniform(0, 30)]), 0, LINE_END_M))]
    x += list(rng.uniform(0, LINE_END_M, n_mot))
    pm = rng.uniform(0.05e6, 0.6e6, n_mot)
    others = pc.sum() - pc[q] if rng.random() < 0.3 else 0.0
    target = pc[q] + pm.sum() + rng.choice([0.0, others]) + rng.uniform(-0.03, 0.03) * pc[q]
    p = np.concatenate([[-float(np.clip(target, 1e5, 7e6))], pm])     # <= 7 MW (a 10-car M7)
    track = rng.integers(0, 2, p.size)
    rating = None if rng.random() < 0.4 else np.full(p.size, 8204419.0)
    return dict(track=track, x=np.array(x), p=p, state=soc, dt_s=dt, rating_w=rating)


def check(net, res, soc, dt):
    """Kirchhoff, the train limits and every WESS law of a solved snapshot."""
    check_invariants(res).assert_ok(RTOL)
    v = res.train_voltage_v
    assert (v <= net.v_max + 1e-7).all(), "train above max voltage"
    assert (res.burnt_w >= -1e-6).all() and (res.curtailed_w >= -1e-6).all()
    pc, pd = net.wess_available(np.asarray(soc, float), dt)
    tol = 1e-3
    iw = res.current_a[v.size:]
    for q in range(net.n_wess):
        pw, vw = res.wess_power_w[q], res.wess_voltage_v[q]
        dv = 1e-6 + DROOP * abs(iw[q])        # the clamp's droop, r_d I
        vc, vd = net.wess_v_charge[q], net.wess_v_discharge[q]
        assert -pd[q] - tol <= pw <= pc[q] + tol, f"WESS {q} power {pw} outside limits"
        if pw > tol:
            assert vw >= vc - dv, f"WESS {q} charging at {vw} V"
        elif pw < -tol:
            assert vw <= vd + dv, f"WESS {q} discharging at {vw} V"
        else:
            assert (vd - dv if pd[q] > tol else -np.inf) <= vw <= (
                vc + dv if pc[q] > tol else np.inf), f"WESS {q} idle at {vw} V"
        if tol < pw < pc[q] - tol:
            assert abs(vw - vc) < dv, f"WESS {q} below its limit off its threshold"
        if -pd[q] + tol < pw < -tol:
            assert abs(vw - vd) < dv, f"WESS {q} below its limit off its threshold"
        assert net.wess_soc_min[q] - 1e-12 <= res.soc[q] <= net.wess_soc_max[q] + 1e-12


def run(n_designs=50, per_design=40, seed=0, backends=("numba", "numpy"), verbose=True):
    """Solve ``n_designs * per_design`` snapshots on each backend; returns the failures
    as ``(design, snapshot, backend, message)`` and the total Newton iterations."""
    rng = np.random.default_rng(seed)
    base = babylon_recorded()
    fails = []
    iters = 0
    for _ in range(n_designs):
        wess = random_design(rng)
        cfg = with_wess(base, wess)
        nets = {b: build_network(cfg, backend=b) for b in backends}
        for k in range(per_design):
            d = (random_snapshot(rng, wess) if k % 2 == 0 else
                 borderline_snapshot(rng, nets[backends[0]], wess))
            volts = []
            for b, net in nets.items():
                try:
                    res = net.solve(d["track"], d["x"], d["p"], d["state"], d["dt_s"],
                                    rating_w=d["rating_w"])
                    check(net, res, d["state"], d["dt_s"])
                    iters += res.iterations
                    volts.append(res.train_voltage_v)
                except Exception as e:  # noqa: BLE001 - collected and reported
                    fails.append((wess, d, b, f"{type(e).__name__}: {e}"))
                    if verbose:
                        print(b, type(e).__name__, str(e)[:200])
            if len(volts) == 2:
                dv = float(np.abs(volts[0] - volts[1]).max()) if volts[0].size else 0.0
                if dv > 1e-6:
                    fails.append((wess, d, "both", f"backends differ by {dv} V"))
                    if verbose:
                        print("backends differ", dv)
    return fails, iters


if __name__ == "__main__":
    a = [int(s) for s in sys.argv[1:]]
    nd, per, seed = (a + [50, 40, 0][len(a):])[:3]
    f, its = run(nd, per, seed)
    if f:
        import os
        import pickle
        import tempfile
        pickle.dump([(([w.model_dump() for w in wess]), d, b, m) for wess, d, b, m in f],
                    open(os.path.join(tempfile.gettempdir(), "stress_fails.pkl"), "wb"))
    print(f"{len(f)} failures of {nd * per} snapshots x 2 backends; {its} iterations")
