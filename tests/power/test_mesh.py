"""The general sparse nodal supply solve (power.mesh): a meshed closed form, agreement with the
trusted chain solver on chains, and a branched network against an independent nodal solve."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from power import build_network, load_network
from power.mesh import Limits, MeshNetwork, Rectifier, mesh_from_chain
from power.solver import CLAMP_DROOP_OHM
from tests.power.conftest import make_cfg

LIM = Limits(900.0, 600.0, 500.0)


def closed_form_v(e, p, r):
    """V = (E + sqrt(E^2 - 4 P R)) / 2: a constant-power load P behind (E, R)."""
    return (e + math.sqrt(e * e - 4.0 * p * r)) / 2.0


def _section(g, a, b, length, tracks=1, r3=0.014, rr=0.0075, bonded=False, name=None):
    g.add_edge(a, b, name=name or f"{a}{b}", length_m=length, tracks=tracks,
               third_rail_ohm_per_km=r3, return_ohm_per_km=rr, return_cross_bonded=bonded)


# ---------------------------------------------------------------- meshed closed form
@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("d_frac", [0.25, 0.5, 0.8])
def test_ring_of_three_substations_two_trains_matches_closed_form(d_frac, backend):
    """Ring A-B-C-A (sides L, one track), trains of equal power at distance d from A on AB and
    on AC. By symmetry V_B = V_C (BC carries nothing) and each train is fed through
    (2 R_s + r d) from half of A and (R_s + r (L - d)) from B (resp. C): a Thevenin source
    E_th behind R_th, and V = (E_th + sqrt(E_th^2 - 4 P R_th)) / 2."""
    length, rs, p = 3000.0, 0.025, 2.0e6
    ea, eb = 830.0, 815.0
    r = (0.014 + 0.0075) / 1000.0
    d = d_frac * length
    g = nx.Graph()
    for nd in "ABC":
        g.add_node(nd, paralleled=True)
    _section(g, "A", "B", length)
    _section(g, "B", "C", length)
    _section(g, "A", "C", length)
    rect = [Rectifier("A", "A", ea, rs, rs), Rectifier("B", "B", eb, rs, rs),
            Rectifier("C", "C", eb, rs, rs)]
    net = MeshNetwork(g, rect, LIM, tol_v=1e-10, backend=backend)
    res = net.solve([net.section_index("AB"), net.section_index("AC")], [0, 0], [d, d], [p, p])
    res.assert_ok()
    r1, r2 = 2 * rs + r * d, rs + r * (length - d)
    e_th = (ea / r1 + eb / r2) / (1 / r1 + 1 / r2)
    r_th = r1 * r2 / (r1 + r2)
    v = closed_form_v(e_th, p, r_th)
    assert res.train_voltage_v == pytest.approx([v, v], abs=1e-6)
    # the ring's far side carries nothing, and the ring is really meshed: B and C share A's load
    assert res.substation_current_a[1] == pytest.approx(res.substation_current_a[2], abs=1e-6)
    assert res.substation_current_a.sum() == pytest.approx(2 * p / v, rel=1e-9)


# ---------------------------------------------------------------- against the chain solver
def _chain_case(rng, cfg, n, regen):
    x = rng.uniform(cfg.line_start_m, cfg.line_end_m, n)
    tr = rng.integers(0, cfg.tracks, n)
    p = rng.uniform(-2.5e6 if regen else 0.2e6, 4.0e6, n)
    return tr, x, p


CHAINS = {
    "babylon (cross-bonded, 13 subs)": lambda: load_network("data/networks/babylon.yaml"),
    "stubs + unequal E, reversible": lambda: make_cfg(
        [(800.0, 830.0, 0.03, False), (2500.0, 815.0, 0.02, True), (5200.0, 825.0, 0.025, False)],
        tracks=2, line=(0.0, 6000.0), loss=0.01, feeder=0.002),
    "single track, paralleling hut": lambda: make_cfg(
        [(0.0, 820.0, 0.025, False), (4000.0, 820.0, 0.025, False)], tracks=1, tph=(2000.0,)),
}


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("case", list(CHAINS))
def test_mesh_agrees_with_chain_solver_on_chains(case, backend):
    cfg = CHAINS[case]()
    chain = build_network(cfg, backend=backend)
    mesh, locate = mesh_from_chain(cfg, backend=backend)     # each backend against the other's
    rng = np.random.default_rng(16)
    for trial in range(12):
        regen = trial % 2 == 1
        tr, x, p = _chain_case(rng, cfg, int(rng.integers(1, 31)), regen)
        rating = np.maximum(p, 0.0) * rng.uniform(1.0, 1.5, p.size)
        a = chain.solve(tr, x, p, rating_w=rating)
        sec, off = locate(x)
        b = mesh.solve(sec, tr, off, p, rating_w=rating)
        b.assert_ok()
        # the chain solver holds clamped trains at V_max + r_d I (a 1 uOhm droop)
        tol = 1e-7 + CLAMP_DROOP_OHM * float(np.abs(a.train_current_a).max()) * 2
        np.testing.assert_allclose(b.train_voltage_v, a.train_voltage_v, rtol=0, atol=tol)
        # the droop moves clamped trains' voltages apart by ~r_d I (mV), which moves their
        # split of the accepted power (not its total) by ~r_d I / R between them
        free = ~a.regen_clamped
        np.testing.assert_allclose(b.granted_power_w[free], a.granted_power_w[free], rtol=1e-7,
                                   atol=1.0)
        if not free.all():
            pc = a.granted_power_w[~free]
            np.testing.assert_allclose(b.granted_power_w[~free], pc, rtol=0,
                                       atol=1e-3 * np.abs(pc).max())
            assert b.granted_power_w[~free].sum() == pytest.approx(pc.sum(), rel=1e-4)
        np.testing.assert_array_equal(b.regen_clamped, a.regen_clamped)
        np.testing.assert_array_equal(b.substation_conducting, a.substation_conducting)
        np.testing.assert_allclose(b.substation_power_w, a.substation_power_w, rtol=1e-4,
                                   atol=1.0 if free.all() else 500.0)


def test_chain_with_low_voltage_curtailment_and_current_limits_agrees():
    cfg = make_cfg([(0.0, 820.0, 0.025, False), (9000.0, 820.0, 0.025, False)], tracks=2,
                   line=(0.0, 9000.0))
    chain = build_network(cfg)
    mesh, locate = mesh_from_chain(cfg)
    x = np.array([3000.0, 4500.0, 4600.0, 6000.0])
    tr = np.array([0, 0, 1, 1])
    p = np.full(4, 3.5e6)
    imax = np.array([np.inf, 5000.0, 4000.0, np.inf])
    cut = np.array([np.nan, 450.0, np.nan, 520.0])
    a = chain.solve(tr, x, p, rating_w=p * 1.2, max_current_a=imax, cutout_v=cut)
    sec, off = locate(x)
    b = mesh.solve(sec, tr, off, p, rating_w=p * 1.2, max_current_a=imax, cutout_v=cut)
    b.assert_ok()
    assert (a.curtailed_w > 1e3).any()           # the case does reach the limits
    np.testing.assert_allclose(b.train_voltage_v, a.train_voltage_v, atol=1e-7)


# ---------------------------------------------------------------- branched, independent solve
def _independent_nodal(nodes, subs, branches, loads):
    """A direct sparse nodal solve (single layer, loop resistances): nodes by name,
    ``subs`` {node: (E, R)}, ``branches`` [(a, b, R)], ``loads`` {node: P} constant power.
    Newton on Y V - J + P/V = 0 with every rectifier conducting."""
    idx = {nd: k for k, nd in enumerate(nodes)}
    m = len(nodes)
    rows, cols, vals = [], [], []
    for a, b, r in branches:
        ia, ib, gk = idx[a], idx[b], 1.0 / r
        rows += [ia, ib, ia, ib]
        cols += [ia, ib, ib, ia]
        vals += [gk, gk, -gk, -gk]
    j = np.zeros(m)
    for nd, (e, r) in subs.items():
        rows.append(idx[nd])
        cols.append(idx[nd])
        vals.append(1.0 / r)
        j[idx[nd]] += e / r
    y = sp.csr_matrix((vals, (rows, cols)), shape=(m, m))
    pl = np.zeros(m)
    for nd, pw in loads.items():
        pl[idx[nd]] = pw
    v = np.full(m, 820.0)
    for _ in range(50):
        f = y @ v - j + pl / v
        if np.abs(f).max() < 1e-10:
            break
        jac = y + sp.diags(-pl / v ** 2)
        v = v - spsolve(jac.tocsc(), f)
    return {nd: v[idx[nd]] for nd in nodes}


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_branched_network_matches_independent_sparse_nodal_solve(backend):
    """A main line M0 - M1 - J - M2 with a branch J - B1 - B2 leaving at the junction J (not a
    busbar), single track, substations at M0, M2, B2 and M1; five trains on the main, the
    branch and both sides of the junction."""
    r3, rr = 0.014, 0.0075
    rpm = (r3 + rr) / 1000.0
    g = nx.Graph()
    for nd, par in [("M0", True), ("M1", True), ("J", False), ("M2", True), ("B1", False),
                    ("B2", True)]:
        g.add_node(nd, paralleled=par)
    lengths = {("M0", "M1"): 2500.0, ("M1", "J"): 1800.0, ("J", "M2"): 2600.0,
               ("J", "B1"): 1500.0, ("B1", "B2"): 2200.0}
    for (a, b), length in lengths.items():
        _section(g, a, b, length, r3=r3, rr=rr)
    es = {"M0": (825.0, 0.025), "M1": (820.0, 0.03), "M2": (818.0, 0.02), "B2": (822.0, 0.028)}
    rect = [Rectifier(nd, nd, e, r, r * 0.3) for nd, (e, r) in es.items()]
    net = MeshNetwork(g, rect, LIM, tol_v=1e-10, backend=backend)
    trains = [("M0M1", 700.0, 1.0e6), ("M1J", 1200.0, 1.5e6), ("JM2", 300.0, 1.2e6),
              ("JB1", 900.0, 1.4e6), ("B1B2", 2000.0, 0.6e6)]
    res = net.solve([net.section_index(s) for s, _, _ in trains], [0] * 5,
                    [o for _, o, _ in trains], [pw for _, _, pw in trains])
    res.assert_ok()
    # the independent model: every train a node splitting its section
    nodes = list(g.nodes())
    branches, loads = [], {}
    for (a, b), length in lengths.items():
        on = sorted([(o, k) for k, (s, o, _) in enumerate(trains) if s == f"{a}{b}"])
        prev, px = a, 0.0
        for o, k in on:
            nm = f"T{k}"
            nodes.append(nm)
            loads[nm] = trains[k][2]
            branches.append((prev, nm, rpm * (o - px)))
            prev, px = nm, o
        branches.append((prev, b, rpm * (length - px)))
    v = _independent_nodal(nodes, es, branches, loads)
    expect = [v[f"T{k}"] for k in range(5)]
    assert min(expect) > LIM.current_limit_start_v      # constant power: no curtailment
    np.testing.assert_allclose(res.train_voltage_v, expect, rtol=0, atol=1e-6)
    assert res.substation_conducting.all()
    # the junction is really a branch point: the branch's substation feeds main-line trains
    assert res.substation_current_a[3] > 0.6e6 / 820.0


def test_disconnected_components_are_islands_and_unfed_one_is_dead():
    g = nx.Graph()
    for nd in ("A", "B", "C", "D"):
        g.add_node(nd, paralleled=True)
    _section(g, "A", "B", 3000.0)
    _section(g, "C", "D", 3000.0)            # no substation: a dead island
    net = MeshNetwork(g, [Rectifier("A", "A", 820.0, 0.025, 0.025)], LIM)
    res = net.solve([0, 1, 1], [0, 0, 0], [1500.0, 100.0, 2000.0], [1.0e6, 2.0e6, -1.0e6])
    res.assert_ok()
    assert list(res.train_component) == [0, 1, 1]
    assert res.granted_power_w[1:] == pytest.approx([0.0, 0.0])
    assert res.curtailed_w[1] == pytest.approx(2.0e6)
    assert res.burnt_w[2] == pytest.approx(1.0e6)
    assert res.granted_power_w[0] == pytest.approx(1.0e6)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_regeneration_surplus_makes_a_floating_island_with_kcl(backend):
    """Every diode blocks (a braking train feeding a smaller load): the island floats, the
    braking train clamps at V_max and KCL holds."""
    cfg = make_cfg([(0.0, 820.0, 0.025, False), (3000.0, 820.0, 0.025, False)], tracks=1,
                   line=(0.0, 3000.0))
    mesh, locate = mesh_from_chain(cfg, backend=backend)
    chain = build_network(cfg)
    x, tr, p = np.array([1000.0, 2000.0]), np.array([0, 0]), np.array([-3.0e6, 0.5e6])
    sec, off = locate(x)
    b = mesh.solve(sec, tr, off, p)
    b.assert_ok()
    a = chain.solve(tr, x, p)
    assert not b.substation_conducting.any()
    assert b.regen_clamped[0]
    np.testing.assert_allclose(b.train_voltage_v, a.train_voltage_v, atol=1e-2)
    np.testing.assert_allclose(b.granted_power_w, a.granted_power_w, rtol=1e-5)


def test_bad_positions_are_named():
    cfg = make_cfg([(0.0, 820.0, 0.025, False), (3000.0, 820.0, 0.025, False)])
    mesh, _ = mesh_from_chain(cfg)
    with pytest.raises(ValueError, match="offset_m"):
        mesh.solve([0], [0], [5000.0], [1e6])
    with pytest.raises(ValueError, match="track 3"):
        mesh.solve([0], [3], [50.0], [1e6])


def test_backends_agree_on_generated_branched_snapshots():
    """The compiled Newton and the numpy reference give the same snapshot."""
    from netsim.infrastructure import load_infrastructure
    from netsim.network_supply import RailwaySupply, load_railway_supply
    net = load_infrastructure("data/railways/lirr_jamaica.yaml")
    a = load_railway_supply("data/railways/lirr_jamaica_supply.yaml", net)
    b = RailwaySupply(net, a.cfg)
    b.mesh = MeshNetwork(a.mesh.graph, a.mesh.rectifiers, a.mesh.limits,
                         edge_order=a.mesh.section_ends, backend="numpy")
    assert a.mesh.backend == "numba"
    rng = np.random.default_rng(7)
    routes = list(net.routes)
    for _ in range(15):
        n = int(rng.integers(1, 30))
        rr = [routes[i] for i in rng.integers(0, 3, n)]
        x = [rng.uniform(net.route(r).sections[0].start_m, net.route(r).sections[-1].end_m)
             for r in rr]
        tr, p = rng.integers(0, 2, n), rng.uniform(-6e6, 7e6, n)
        sa, sb = a.solve(rr, tr, x, p), b.solve(rr, tr, x, p)
        np.testing.assert_allclose(sa.train_voltage_v, sb.train_voltage_v, atol=1e-7)
        np.testing.assert_array_equal(sa.substation_conducting, sb.substation_conducting)


def test_backends_agree_with_braking_trains_next_to_nodes():
    """Trains 1 mm - 1 m from busbars and junctions, most of them braking (clamped next to a
    busbar: a near-singular block of the compiled step's Woodbury form, which then falls back
    to the dense step): the compiled path and the numpy reference give the same snapshot."""
    from netsim.infrastructure import load_infrastructure
    from netsim.network_supply import load_railway_supply
    net = load_infrastructure("data/railways/lirr_jamaica.yaml")
    a = load_railway_supply("data/railways/lirr_jamaica_supply.yaml", net).mesh
    b = MeshNetwork(a.graph, a.rectifiers, a.limits, edge_order=a.section_ends,
                    backend="numpy")
    rng = np.random.default_rng(5)
    ns = len(a.section_names)
    clamped = 0
    for _ in range(40):
        n = int(rng.integers(1, 40))
        sec, tr = rng.integers(0, ns, n), rng.integers(0, 2, n)
        length = a.section_length_m[sec]
        near = 10.0 ** rng.uniform(-3.0, 0.0, n)
        off = np.where(rng.random(n) < 0.5, np.where(rng.random(n) < 0.5, near, length - near),
                       rng.uniform(0.0, 1.0, n) * length)
        p = np.where(rng.random(n) < 0.6, -rng.uniform(1e6, 8e6, n), rng.uniform(0.1e6, 8e6, n))
        sa, sb = a.solve(sec, tr, off, p), b.solve(sec, tr, off, p)
        np.testing.assert_allclose(sa.train_voltage_v, sb.train_voltage_v, rtol=0, atol=1e-7)
        np.testing.assert_array_equal(sa.substation_conducting, sb.substation_conducting)
        # (a train exactly at V_max injecting all it offers is "clamped" in one and "free" in
        # the other: the same voltage and current)
        np.testing.assert_allclose(sa.granted_power_w, sb.granted_power_w, rtol=1e-7, atol=1e-3)
        clamped += int(sa.regen_clamped.sum())
    assert clamped > 20
