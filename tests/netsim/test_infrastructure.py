"""Infrastructure as a graph (netsim.infrastructure): routes flatten to today's Line exactly,
a line file is a network with one route, and bad network files are exit-2 errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from netsim.driving import flat_out_run
from netsim.foundation.errors import InputError
from netsim.infrastructure import NetworkFile, Network, load_infrastructure
from netsim.line import load_line

NET = "data/railways/lirr_jamaica.yaml"


def _same_profile(p, q):
    assert p.length_m == pytest.approx(q.length_m, abs=1e-9)
    for a, b in (("grade_s", "grade"), ("limit_s", "limit_m_per_s"), ("curve_s", "curvature_deg")):
        assert getattr(p, a) == pytest.approx(getattr(q, a), abs=1e-9)
        assert getattr(p, b) == pytest.approx(getattr(q, b), abs=1e-12)
    assert [c for c, _ in p.intermediate] == [c for c, _ in q.intermediate]


@pytest.mark.parametrize("line_file", sorted(str(p) for p in Path("data/lines").glob("*.yaml")
                                             ))
def test_a_line_file_is_a_network_with_one_route(line_file):
    line = load_line(line_file)
    net = load_infrastructure(line_file)
    assert list(net.routes) == ["main"]
    flat = net.route("main").line
    assert [(s.code, s.chainage_m) for s in flat.stations] == \
        [(s.code, s.chainage_m) for s in line.stations]
    for a in line.codes:
        for b in line.codes:
            if a != b:
                assert flat.path(a, b) == line.path(a, b)     # exactly the same Path
    if line.spec.signalling is None or line.spec.signalling.block_boundaries_m is None:
        assert flat.block_boundaries_m() == pytest.approx(line.block_boundaries_m())


def test_babylon_route_of_the_network_is_the_babylon_line():
    net = load_infrastructure(NET)
    flat = net.route("babylon").line
    line = load_line("data/lines/babylon.yaml")
    assert flat.codes == line.codes
    for a in line.codes:
        for b in line.codes:
            if a != b:
                assert flat.path(a, b) == line.path(a, b)
    # the junction east of Lynbrook is a signal of the flattened line
    (jid, jx), = net.route("babylon").junctions
    assert jid == "LBJ" and jx in flat.block_boundaries_m()


def test_atlantic_route_runs_the_case_study_1_profile_backwards_consistently():
    """The Atlantic route is oriented East New York -> Jamaica over a section given from
    Jamaica: the flattened line reproduces jamaica_eny.yaml's profile in both travel
    directions (only the chainage orientation differs)."""
    net = load_infrastructure(NET)
    flat = net.route("atlantic").line
    line = load_line("data/lines/jamaica_eny.yaml")
    for a, b in (("JAM", "ENY"), ("ENY", "JAM")):
        _same_profile(flat.path(a, b), line.path(a, b))


def test_flattened_route_runs_the_tps_unchanged(m7):
    net = load_infrastructure(NET)
    line = load_line("data/lines/jamaica_eny.yaml")
    r1 = flat_out_run(m7, line.path("JAM", "ENY"), dt_s=0.5)
    r2 = flat_out_run(m7, net.route("atlantic").line.path("JAM", "ENY"), dt_s=0.5)
    assert r2.run.t == pytest.approx(r1.run.t, rel=1e-9)
    assert r2.run.totals.traction_elec_j == pytest.approx(r1.run.totals.traction_elec_j, rel=1e-9)


def test_long_beach_route_shares_the_trunk_and_leaves_at_the_junction():
    net = load_infrastructure(NET)
    lb = net.route("long_beach")
    assert net.shared_sections("babylon", "long_beach") == ["JAM-SAB", "SAB-VSM", "VSM-LYN",
                                                            "LYN-LBJ"]
    assert lb.stations[-1] == "LBH"
    # Long Beach 7.0 mi from Valley Stream (public), VSM at 11426.3 m on the route
    assert lb.node_chainage_m["LBH"] - lb.node_chainage_m["VSM"] == pytest.approx(
        7.0 * 1609.344, abs=5.0)
    # the turnout limit applies just after the junction, in the direction of travel
    p = lb.line.path("LYN", "CAV")
    assert p.limit_at(350.0) < p.limit_at(10.0)
    sec, off = lb.section_at(lb.node_chainage_m["LBJ"] + 100.0)
    assert sec.section == "LBJ-CAV" and off == pytest.approx(100.0)


def test_section_traversed_backwards_flips_grade_and_reverses_pieces():
    spec = yaml.safe_load(Path(NET).read_text())
    # the branch given from Long Beach towards the junction, with a rise towards Long Beach
    for s in spec["sections"]:
        if s["id"] == "IPK-LBH":
            s["from"], s["to"] = "LBH", "IPK"
            s["gradients"] = [{"start_m": 0.0, "grade_permille": -4.0},
                              {"start_m": 600.0, "grade_permille": 2.0}]
    net = Network(NetworkFile.model_validate(spec))
    p = net.route("long_beach").line.path("IPK", "LBH")
    # from IPK: 1009 m at -2 (the far piece, reversed), then the 600 m piece at +4
    assert p.grade == pytest.approx((-0.002, 0.004))
    assert p.grade_s == pytest.approx((0.0, 1609.0 - 600.0))


def _broken(tmp_path, mutate):
    spec = yaml.safe_load(Path(NET).read_text())
    mutate(spec)
    f = tmp_path / "net.yaml"
    f.write_text(yaml.safe_dump(spec))
    return f


@pytest.mark.parametrize("mutate,expect", [
    (lambda s: s["nodes"][0].update(colour="red"), "colour"),
    (lambda s: s["routes"][0]["nodes"].remove("LYN"), "no section joins VSM and LBJ"),
    (lambda s: s["routes"][2]["nodes"].append("ENY"), "visits a node twice"),
    (lambda s: s["sections"][1].update(to="NOWHERE"), "NOWHERE"),
    (lambda s: s["sections"].append(dict(s["sections"][1], id="dup")), "already joined"),
    (lambda s: s["sections"][2]["gradients"].append({"start_m": 1e6, "grade_permille": 1}),
     "inside the section"),
    (lambda s: s["routes"].append({"id": "x", "nodes": ["LYN", "LBJ"]}), "two stations"),
])
def test_bad_network_files_are_input_errors(tmp_path, mutate, expect):
    f = _broken(tmp_path, mutate)
    with pytest.raises(InputError, match=expect) as e:
        load_infrastructure(f)
    assert str(f) in str(e.value)


def test_routes_from_stations_and_the_ambiguous_case():
    net = load_infrastructure(NET)
    assert net.resolve_route(None, ["LYN", "RVC", "SFD"]) == ("babylon", "")
    assert net.resolve_route(None, ["LBH", "LYN", "JAM"]) == ("long_beach", "")
    rid, why = net.resolve_route(None, ["JAM", "LYN"])
    assert rid is None and "several routes" in why and "route" in why
    rid, why = net.resolve_route(None, ["RVC", "ODE"])
    assert rid is None and "no route" in why
    assert net.resolve_route("babylon", ["JAM", "LYN"]) == ("babylon", "")
    rid, why = net.resolve_route("babylon", ["JAM", "LBH"])
    assert rid is None and "does not pass LBH" in why
