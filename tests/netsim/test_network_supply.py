"""The electrified railway network (netsim.network_supply): sites, route placement, generated
snapshots of the branched network that converge and close their own checks."""

from __future__ import annotations

import numpy as np
import pytest

from netsim.foundation.errors import InputError
from netsim.infrastructure import load_infrastructure
from netsim.network_supply import RailwaySupplyFile, RailwaySupply, load_railway_supply

NET = "data/railways/lirr_jamaica.yaml"
SUPPLY = "data/railways/lirr_jamaica_supply.yaml"


@pytest.fixture(scope="module")
def supply():
    net = load_infrastructure(NET)
    return net, load_railway_supply(SUPPLY, net)


def test_jamaica_busbar_feeds_both_lines(supply):
    net, sup = supply
    assert sup.site_node["Jamaica"] == "JAM"
    # the JAM node joins the Babylon and the Atlantic sections and is a busbar
    mesh = sup.mesh
    ends = [e for e in mesh.section_ends if "JAM" in e]
    assert {sup.mesh.section_names[mesh.section_ends.index(e)].split("#")[0] for e in ends} == \
        {"JAM-SAB", "JAM-ENY"}
    assert mesh.graph.nodes["JAM"]["paralleled"] and not mesh.graph.nodes["LBJ"]["paralleled"]


def test_route_placement_maps_backward_sections_to_the_other_track(supply):
    net, sup = supply
    # an Atlantic train eastbound (towards Jamaica) runs the JAM-ENY section backwards
    sec, tr, off = sup.locate(["atlantic", "babylon"], [0, 0], [-1000.0, 1000.0])
    names = [sup.mesh.section_names[s] for s in sec]
    assert names[0].startswith("JAM-ENY#") and tr[0] == 1
    assert names[1] == "JAM-SAB#0" and tr[1] == 0 and off[1] == pytest.approx(1000.0)
    # 1000 m before Jamaica is 1000 m from JAM on the section's first piece
    assert names[0] == "JAM-ENY#0" and off[0] == pytest.approx(1000.0)


def test_locate_compiled_matches_its_python_form_at_boundaries_and_route_ends(supply):
    """The compiled locate against the same function in Python, trains also exactly on
    section ends and at the routes' ends; names and route indices alike; every offset inside
    its section; a train off its route named."""
    from netsim.network_supply import _locate_on_routes
    net, sup = supply
    rng = np.random.default_rng(11)
    routes = list(net.routes)
    for _ in range(30):
        n = int(rng.integers(1, 40))
        rr = [routes[i] for i in rng.integers(0, len(routes), n)]
        x = np.array([rng.uniform(net.route(r).sections[0].start_m,
                                  net.route(r).sections[-1].end_m) for r in rr])
        for k in np.flatnonzero(rng.random(n) < 0.4):
            secs = net.route(rr[k]).sections
            s = secs[int(rng.integers(len(secs)))]
            x[k] = s.start_m if rng.random() < 0.5 else s.end_m
        tr = rng.integers(0, 2, n)
        a = sup.locate(rr, tr, x)
        ri = np.array([sup.route_index(r) for r in rr])
        b = sup.locate(ri, tr, x)
        c = _locate_on_routes(ri, tr, x, *sup._table)[1:]
        for u, v, w in zip(a, b, c):
            np.testing.assert_array_equal(u, v)
            np.testing.assert_array_equal(u, w)
        assert (a[2] >= 0).all() and (a[2] <= sup.mesh.section_length_m[a[0]]).all()
    with pytest.raises(ValueError, match="train 1: chainage .* off route babylon"):
        sup.locate(["atlantic", "babylon"], [0, 0], [-10.0, 1e7])
    with pytest.raises(ValueError, match="no route 'nowhere'"):
        sup.locate(["nowhere"], [0], [0.0])


def test_generated_snapshots_of_the_branched_network_converge_and_close(supply):
    net, sup = supply
    rng = np.random.default_rng(2026)
    routes = list(net.routes)
    for _ in range(60):
        n = int(rng.integers(1, 35))
        rr = [routes[i] for i in rng.integers(0, len(routes), n)]
        x = [rng.uniform(net.route(r).sections[0].start_m, net.route(r).sections[-1].end_m)
             for r in rr]
        p = rng.uniform(-8e6, 8.5e6, n) * rng.choice([0.3, 1.0], n)
        snap = sup.solve(rr, rng.integers(0, 2, n), x, p, rating_w=np.maximum(p, 0) * 1.1)
        snap.assert_ok()
        assert (snap.curtailed_w >= 0).all() and (snap.burnt_w >= 0).all()
        assert (snap.substation_current_a[~snap.substation_conducting] == 0).all()
        # a diode never feeds back
        assert (snap.substation_current_a >= -1e-9).all()


def test_warm_start_from_the_last_tick_gives_the_cold_solution_in_fewer_iterations(supply):
    """30 trains moving for 40 one-second ticks, their powers drifting (some braking trains
    clamped, some rectifiers blocked): each snapshot warm-started from the last one is the
    cold solve's, in fewer Newton iterations; a warm start from other trains is ignored, and
    one from the same trains with every power reversed still ends at the cold solution."""
    net, sup = supply
    rng = np.random.default_rng(16)
    n = 30
    routes = list(net.routes)
    rr = [routes[i] for i in rng.choice(len(routes), n, p=[0.6, 0.25, 0.15])]
    lo = np.array([net.route(r).sections[0].start_m for r in rr])
    hi = np.array([net.route(r).sections[-1].end_m for r in rr])
    x = rng.uniform(lo, hi)
    tr = rng.integers(0, 2, n)
    speed = rng.uniform(5.0, 30.0, n) * np.where(tr == 0, 1.0, -1.0)
    p = np.where(rng.random(n) < 1 / 3, -rng.uniform(0.3e6, 4e6, n), rng.uniform(0.3e6, 6e6, n))
    prev, its_cold, its_warm, clamped, blocked = None, 0, 0, 0, 0
    for _ in range(40):
        x = np.clip(x + speed, lo, hi)
        p = np.clip(p + rng.normal(0.0, 2e5, n), -4e6, 6e6)
        cold = sup.solve(rr, tr, x, p)
        warm = sup.solve(rr, tr, x, p, warm=prev)
        warm.assert_ok()
        np.testing.assert_allclose(warm.train_voltage_v, cold.train_voltage_v, rtol=0,
                                   atol=1e-7)
        np.testing.assert_allclose(warm.substation_current_a, cold.substation_current_a,
                                   rtol=0, atol=1e-6)
        np.testing.assert_array_equal(warm.substation_conducting, cold.substation_conducting)
        np.testing.assert_array_equal(warm.regen_clamped, cold.regen_clamped)
        its_cold += cold.iterations
        its_warm += warm.iterations
        clamped += int(cold.regen_clamped.sum())
        blocked += int((~cold.substation_conducting).sum())
        prev = warm
    assert clamped > 0 and blocked > 0          # the active sets are exercised
    assert its_warm < 0.7 * its_cold
    other = sup.solve(rr[:5], tr[:5], x[:5], p[:5])
    again = sup.solve(rr, tr, x, p, warm=other)
    assert again.iterations == cold.iterations
    reversed_ = sup.solve(rr, tr, x, -p)
    hostile = sup.solve(rr, tr, x, p, warm=reversed_)
    hostile.assert_ok()
    np.testing.assert_allclose(hostile.train_voltage_v, cold.train_voltage_v, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(hostile.substation_conducting, cold.substation_conducting)


@pytest.mark.parametrize("mutate,expect", [
    (lambda d: d["substations"][0].update(node="NOWHERE"), "node 'NOWHERE'"),
    (lambda d: d["substations"][1].update(offset_m=99999.0), "beyond the section"),
    (lambda d: d["substations"][1].update(section="JAM-XXX"), "section 'JAM-XXX'"),
    (lambda d: d["substations"][2].update(name="Jamaica"), "used twice"),
])
def test_bad_sites_are_input_errors(supply, mutate, expect):
    import yaml
    net, _ = supply
    data = yaml.safe_load(open(SUPPLY))
    mutate(data)
    with pytest.raises(InputError, match=expect):
        RailwaySupply(net, RailwaySupplyFile.model_validate(data), file="s.yaml")
