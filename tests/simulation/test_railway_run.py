"""A day on a railway network with its meshed supply (issue #16): trains of several routes
share substations, busbars and rails, so regeneration crosses from one line to another in the
day's ledger; ``netsim run --railway`` runs a route-named timetable end to end."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from netsim.cli import run as cli
from netsim.coupling import NetworkSupply, RailwayNetworkSupply
from netsim.infrastructure import load_infrastructure
from netsim.runner import REGEN_TERMS, check_day_balance, regen_closure_error
from netsim.simulation import DaySimulation, SimOptions
from netsim.timetable import parse_timetable
from netsim.vehicle import load_vehicle, train_params

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = str(ROOT / "timetables" / "lirr_jamaica_network_sample.csv")
HEAD = "service_id,trip_id,direction,stop_sequence,station,arrival_time,departure_time,route\n"
# a Long Beach train braking into Lynbrook (from Centre Avenue, over the junction) while a
# Babylon train accelerates out of Lynbrook eastbound: the two routes meet at the Lynbrook
# (Ocean Avenue) busbar and share the trunk's rails
BRANCH_BRAKING = ("weekday,L1,westbound,1,CAV,,08:00:00,long_beach\n"
                  "weekday,L1,westbound,2,LYN,08:02:00,,long_beach\n")
MAIN_STARTING = ("weekday,B1,eastbound,1,LYN,,08:01:50,babylon\n"
                 "weekday,B1,eastbound,2,RVC,08:06:00,,babylon\n")


@pytest.fixture(scope="module")
def railway():
    return load_infrastructure(ROOT / "data" / "railways" / "lirr_jamaica.yaml")


@pytest.fixture(scope="module")
def m7():
    return load_vehicle(ROOT / "data" / "vehicles" / "m7_10car.yaml")


def _day(railway, m7, text):
    tt = parse_timetable(HEAD + text, railway)
    sup = RailwayNetworkSupply.from_files(ROOT / "data" / "railways" / "lirr_jamaica_supply.yaml",
                                          railway)
    sim = DaySimulation(None, list(tt.trips), lambda t: train_params(m7, "peak"), SimOptions(),
                        supply=sup, service_id="weekday", railway=railway)
    return sim.run()


def test_regeneration_crosses_from_the_branch_to_the_main_line_in_a_day(railway, m7):
    both = _day(railway, m7, BRANCH_BRAKING + MAIN_STARTING)
    alone = [_day(railway, m7, t) for t in (BRANCH_BRAKING, MAIN_STARTING)]
    s = both.summary
    # alone, a train has no other train to take its regeneration
    for a in alone:
        assert a.summary["regen_reused_by_trains_kwh"] == 0.0
        assert a.summary["regen_offered_kwh"] > 1.0
    # together, the Babylon train takes part of what the Long Beach train regenerates
    assert s["regen_reused_by_trains_kwh"] > 3.0
    assert s["regen_burnt_kwh"] < sum(a.summary["regen_burnt_kwh"] for a in alone) - 3.0
    # every day's ledger closes: the regeneration identity and the network's balance
    for d in (both, *alone):
        assert abs(regen_closure_error(d.summary)) < 1e-9
        assert check_day_balance(d, 1.0) < 1e-6
        assert abs(d.summary["network_balance_error"]) < 1e-9
    assert [r["route"] for r in both.trip_rows] == ["long_beach", "babylon"]


def test_a_line_supply_is_refused_on_a_railway(railway, m7):
    tt = parse_timetable(HEAD + MAIN_STARTING, railway)
    line_supply = NetworkSupply.from_files(None, None, railway.route("babylon").line)
    with pytest.raises(ValueError, match="railway"):
        DaySimulation(None, list(tt.trips), lambda t: train_params(m7, "peak"),
                      supply=line_supply, railway=railway)


def test_netsim_run_on_a_railway_with_its_meshed_supply(tmp_path, capsys):
    out = tmp_path / "out"
    code = cli(["run", SAMPLE, "--railway", "lirr_jamaica", "--service", "weekday",
                "--plans", "coasting", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["railway"].startswith("LIRR around Jamaica") and "line" not in summary
    assert summary["railway_file"] == "lirr_jamaica"
    assert summary["routes"] == ["atlantic", "babylon", "long_beach"]
    day = summary["service_days"]["weekday"]
    assert day["trips"] == 6 and day["network_solves"] > 1000
    assert sum(day[k] for k in REGEN_TERMS) == pytest.approx(day["regenerated_energy_kwh"], rel=1e-9)
    assert day["energy_check_error"] < 1e-3
    for rid in summary["routes"]:
        assert f"train_graph_{rid}.png" in summary["files"]
        assert f"voltage_heatmap_{rid}.png" in summary["files"]
    assert "substation_power.png" in summary["files"]
    ser = pd.read_parquet(out / "train_series.parquet")
    trips = pd.read_csv(out / "trip_energy.csv")
    assert dict(zip(trips.trip_id, trips.route)) == \
        ser.drop_duplicates("trip_id").set_index("trip_id")["route"].astype(str).to_dict()
    # the Atlantic route runs at negative route chainage (Jamaica is 0): its trains are there
    atl = ser[ser.route == "atlantic"]
    assert len(atl) and atl.chainage_m.min() < -5000.0
    assert "railway" in (out / "report.html").read_text()


@pytest.mark.parametrize("argv,words", [
    ([SAMPLE], ["names routes", "--railway"]),
    ([SAMPLE, "--railway", "nowhere"], ["--railway", "not a file", "lirr_jamaica"]),
    ([SAMPLE, "--railway", "lirr_jamaica", "--wess", "babylon_wess_example"], ["--wess", "no WESS"]),
    ([SAMPLE, "--railway", "lirr_jamaica", "--railway-supply", "missing.yaml"],
     ["--railway-supply", "not found"]),
])
def test_railway_run_bad_input(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    code = cli(["run", *argv, "--service", "weekday", "--plans", "coasting", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err
    for w in words:
        assert w in err
    assert not out.exists()


def test_plans_built_for_a_railway_are_the_ones_its_run_asks_for(tmp_path, capsys):
    """``netsim plans --railway`` files the plans under the railway, by route; the run then
    computes none (the cache folder is unchanged by it)."""
    tt = tmp_path / "one.csv"
    tt.write_text(HEAD + MAIN_STARTING)
    cache = tmp_path / "plans"
    assert cli(["plans", str(tt), "--railway", "lirr_jamaica", "--receptivity", "0.2",
                "--out", str(cache)]) == 0
    assert "1 plans computed" in capsys.readouterr().out
    before = sorted(p.name for p in cache.rglob("*") if p.is_file())
    assert before
    assert cli(["run", str(tt), "--railway", "lirr_jamaica", "--service", "weekday",
                "--plan-cache", str(cache), "--no-series", "--out", str(tmp_path / "out")]) == 0
    assert sorted(p.name for p in cache.rglob("*") if p.is_file()) == before
    trips = pd.read_csv(tmp_path / "out" / "trips.csv")
    assert set(trips.plan.dropna()) == {"optimal"}


def test_the_coasting_planner_tells_apart_paths_between_the_same_stations(m7):
    """On a railway two routes may join the same two stations by different tracks: the
    planner's caches are keyed by the path, not by its stations."""
    from dataclasses import replace

    from netsim.line import load_line
    from netsim.planning import CoastingPlanner
    tp = train_params(m7, "peak")
    direct = load_line(ROOT / "data" / "lines" / "babylon.yaml").path("JAM", "SAB")
    slower = replace(direct, limit_m_per_s=tuple(0.7 * v for v in direct.limit_m_per_s))
    planner = CoastingPlanner(1.0)
    t_direct = planner.flat_out(tp, direct)[0]
    t_slower = planner.flat_out(tp, slower)[0]
    assert t_slower > t_direct + 10.0
    assert planner.curves_for(tp, direct, tp.max_speed_m_per_s) is not \
        planner.curves_for(tp, slower, tp.max_speed_m_per_s)
    assert planner.plan(tp, slower, t_direct + 5.0)[1] == "flat-out"    # too little for it


def test_a_mesh_tick_books_the_same_terms_with_either_ledger_kernel(railway, monkeypatch):
    """The railway supply books a mesh snapshot with the chain's compiled ledger kernel where
    numba is, else with its numpy reference: the same terms, and they close (Tellegen)."""
    import numpy as np

    import netsim.coupling as coupling
    from netsim.network_supply import load_railway_supply
    rs = load_railway_supply(ROOT / "data" / "railways" / "lirr_jamaica_supply.yaml", railway)
    route = ["babylon", "long_beach", "atlantic", "babylon"]
    snap = rs.solve(route, np.array([0, 1, 1, 1]), np.array([3000.0, 16500.0, -4000.0, 20000.0]),
                    np.array([4e6, -2.5e6, 3e6, -1.5e6]), rating_w=np.full(4, 8.2e6))
    compiled = coupling._MeshTick(snap, [0.0] * 4, [0] * 4, route).terms()
    monkeypatch.setattr(coupling, "_ledger_kernel", None)
    reference = coupling._MeshTick(snap, [0.0] * 4, [0] * 4, route).terms()
    np.testing.assert_allclose(np.array(compiled, float), np.array(reference, float), rtol=1e-12,
                               atol=1e-6)
    assert abs(reference.balance_error_w) < 1e-6 * reference.substation_w
    assert reference.regen_offered_w == pytest.approx(4.0e6)


def test_the_railway_supply_warm_starts_and_agrees_with_cold_solves(railway, m7, monkeypatch):
    import netsim.coupling as coupling
    tt = parse_timetable(HEAD + BRANCH_BRAKING + MAIN_STARTING, railway)
    out = {}
    for warm in (True, False):
        monkeypatch.setattr(coupling, "WARM", warm)
        sup = RailwayNetworkSupply.from_files(
            ROOT / "data" / "railways" / "lirr_jamaica_supply.yaml", railway)
        res = DaySimulation(None, list(tt.trips), lambda t: train_params(m7, "peak"), SimOptions(),
                            supply=sup, service_id="weekday", railway=railway).run()
        out[warm] = (res.summary, sup.warm_starts)
    (warm_s, n_warm), (cold_s, n_cold) = out[True], out[False]
    assert n_cold == 0 and n_warm > 0.9 * warm_s["network_solves"]
    assert warm_s["mean_solver_iterations"] < cold_s["mean_solver_iterations"]
    # each solve agrees to the solver's tolerance, but a re-stepped train's cap is what it was
    # granted, so the runs part at 1e-13 W and a later re-step (100 W threshold) can go either
    # way: here substation energy and line loss agree to 0.1 %, the (small) regeneration
    # reused to 0.2 %
    for k, rel in (("substation_energy_kwh", 1e-3), ("line_loss_kwh", 2e-3),
                   ("regen_reused_by_trains_kwh", 5e-3)):
        assert warm_s[k] == pytest.approx(cold_s[k], rel=rel)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_two_trains_braking_into_one_busbar_in_the_same_tick(railway, backend):
    """Both tracks at Rockville Centre (a substation busbar): two braking trains clamped at
    V_max at one electrical node made the Jacobian singular (a day on the railway could stop
    there). They are now solved as if 1.1 and 1.2 mm into their sections."""
    import numpy as np

    from netsim.network_supply import load_railway_supply
    rs = load_railway_supply(ROOT / "data" / "railways" / "lirr_jamaica_supply.yaml", railway)
    rs.mesh.backend = backend
    x = railway.route("babylon").line.station("RVC").chainage_m
    snap = rs.solve(["babylon"] * 3, np.array([0, 1, 0]), np.array([x, x, 2000.0]),
                    np.array([-6e6, -2e6, 1e5]), rating_w=np.full(3, 8e6))
    assert list(snap.state[:2]) == [1, 1]                       # both clamped ...
    assert snap.train_voltage_v[:2] == pytest.approx([900.0, 900.0], abs=1e-6)
    # ... sharing the one train's load (the rest burnt), and the snapshot balances
    assert -snap.granted_power_w[:2].sum() == pytest.approx(snap.granted_power_w[2]
                                                            + snap.line_loss_w, rel=1e-6)
    r = snap.residuals()
    assert r["kcl_a"] < 1e-4 and r["balance_w"] < 1e-3
