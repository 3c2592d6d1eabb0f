"""The multi-train simulation: exact event traces, delays, energy equal to the kernel's."""

import pytest

from netsim.driving import run_profile
from netsim.line import load_line
from netsim.planning import CoastingPlanner
from netsim.simulation import DaySimulation, SimOptions
from netsim.timetable import load_timetable, parse_timetable
from netsim.vehicle import load_vehicle, train_params

HEADER = "service_id,trip_id,direction,stop_sequence,station,arrival_time,departure_time,vehicle,load\n"


@pytest.fixture(scope="module")
def line():
    return load_line("data/lines/babylon.yaml")


@pytest.fixture(scope="module")
def m7():
    return load_vehicle("data/vehicles/m7_10car.yaml")


def simulate(line, m7, trips, **opt):
    sim = DaySimulation(line, list(trips), lambda t: train_params(m7, t.load or "peak"),
                        SimOptions(trace=True, **opt), service_id="weekday")
    return sim, sim.run()


def events_of(res, trip_id):
    return [(t, what, where) for (t, tid, what, where) in res.events if tid == trip_id]


def test_follower_is_held_at_the_signal_and_departs_when_the_block_clears(line, m7):
    tt = load_timetable("timetables/two_train_follow.csv", line)
    _, res = simulate(line, m7, tt.trips)
    t0 = 8 * 3600
    # the leader's tail leaves the first block (1,126.6 m + 259 m of train) 72.03 s after
    # departing (the converged kernel at 0.01 s), so in the tick that ends at 73 s
    assert (t0 + 73.0, "block_clear", "0:0") in events_of(res, "FOLLOW-1")
    follower = events_of(res, "FOLLOW-2")
    assert follower[:7] == [
        (t0 + 60.0, "ready", "JAM coasting"),      # scheduled departure, plan for 510 s
        (t0 + 60.0, "signal_red", "0:0"),          # the leader still occupies the first block
        (t0 + 60.0, "signal_stop", "0 m"),         # so the follower waits at the starting signal
        (t0 + 73.0, "block_granted", "0:0"),       # ... until its tail clears it
        (t0 + 73.0, "signal_red", "0:1"),
        # the driver re-decides: 13 s late, 497 s left for the leg
        (t0 + 73.0, "replan", "0 m 0 km/h, 497.0 s left: coasting (arrives in 496.2 s)"),
        (t0 + 73.0, "depart", "JAM"),              # and the follower starts at once
    ]
    rows = {(r["trip_id"], r["station"]): r for r in res.stop_rows}
    assert rows[("FOLLOW-2", "JAM")]["departure_delay_s"] == 13.0
    assert rows[("FOLLOW-1", "LYN")]["arrival_delay_s"] == pytest.approx(0.0, abs=1.0)
    # slowed by a signal on the way it re-plans again, and arrives late but with less delay
    # than it departed with (it drives the rest of the leg faster)
    assert 0.0 < rows[("FOLLOW-2", "LYN")]["arrival_delay_s"] < 13.0
    assert rows[("FOLLOW-2", "LYN")]["signal_wait_s"] == 13.0
    assert rows[("FOLLOW-2", "LYN")]["signal_stops"] == 1
    assert rows[("FOLLOW-2", "LYN")]["replans"] >= 2


def test_no_train_ever_enters_an_occupied_block(line, m7):
    tt = load_timetable("timetables/two_train_follow.csv", line)
    _, res = simulate(line, m7, tt.trips)
    ser = res.series
    import numpy as np
    t = ser["time_s"]
    lead, foll = res.trip_ids.index("FOLLOW-1"), res.trip_ids.index("FOLLOW-2")
    bounds = np.array(line.block_boundaries_m())
    for tt_ in np.unique(t):
        at = t == tt_
        x = {k: ser["chainage_m"][at & (ser["train"] == k)] for k in (lead, foll)}
        if len(x[lead]) and len(x[foll]):
            tail_lead = x[lead][0] - 259.0
            # the follower's head is never beyond the signal protecting the leader's tail
            signal = bounds[bounds <= max(tail_lead, 0.0)].max()
            assert x[foll][0] <= signal + 1e-6


def test_late_train_recovers_time_running_flat_out(line, m7):
    planner = CoastingPlanner(1.0)
    tp = train_params(m7, "peak")
    t_flat = planner.flat_out(tp, line.path("LYN", "RVC"))[0]
    sched = int(t_flat) + 5            # 5 s of allowance on LYN-RVC
    # the train arrives at LYN on time but may not leave before the 20 s minimum dwell: the
    # schedule gives it 5 s, so it leaves 15 s late, runs flat-out and recovers 5 s
    csv = HEADER + (
        "weekday,LATE,eastbound,1,JAM,,08:00:00,m7_10car,peak\n"
        "weekday,LATE,eastbound,2,LYN,08:08:30,08:08:35,m7_10car,peak\n"
        f"weekday,LATE,eastbound,3,RVC,{_hms(8 * 3600 + 515 + sched)},,m7_10car,peak\n")
    tt = parse_timetable(csv, line)
    _, res = simulate(line, m7, tt.trips)
    rows = {r["station"]: r for r in res.stop_rows}
    assert rows["LYN"]["plan"] == "flat-out"
    dep_delay = rows["LYN"]["departure_delay_s"]
    assert 14.0 <= dep_delay <= 16.0
    arr_delay = rows["RVC"]["arrival_delay_s"]
    assert arr_delay == pytest.approx(dep_delay - (sched - t_flat), abs=1.0)
    assert arr_delay < dep_delay


def _hms(t):
    t = int(t)
    return f"{t // 3600:02d}:{t % 3600 // 60:02d}:{t % 60:02d}"


def test_trip_energy_equals_the_profile_of_the_same_plan(line, m7):
    tt = load_timetable("timetables/two_train_follow.csv", line)
    leader = [t for t in tt.trips if t.trip_id == "FOLLOW-1"]
    sim, res = simulate(line, m7, leader)
    tp = train_params(m7, "peak")
    path = line.path("JAM", "LYN")
    plan, kind = sim.planner.plan(tp, path, 510.0)
    prof = run_profile(tp, path, plan, 1.0).summary()
    trip = res.trip_rows[0]
    assert kind == "coasting"
    assert trip["traction_energy_kwh"] == pytest.approx(prof["traction_energy_kwh"], rel=1e-12)
    assert trip["regenerated_energy_kwh"] == pytest.approx(prof["regenerated_energy_kwh"], rel=1e-12)
    assert trip["distance_m"] == pytest.approx(path.length_m, abs=0.05)


def test_simulation_is_deterministic(line, m7):
    tt = load_timetable("timetables/two_train_sync.csv", line)
    a = simulate(line, m7, tt.trips)[1]
    b = simulate(line, m7, tt.trips)[1]
    assert a.events == b.events
    assert a.summary == b.summary


def test_run_cli_on_the_sync_case(tmp_path, capsys):
    import json
    import pandas as pd
    from netsim.cli import run
    out = tmp_path / "r"
    assert run(["run", "timetables/two_train_sync.csv", "--service", "weekday", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    day = s["service_days"]["weekday"]
    for key in ("trips", "train_km", "traction_energy_kwh", "regenerated_energy_kwh",
                "auxiliary_energy_kwh", "net_energy_kwh", "mean_delay_s", "max_delay_s"):
        assert key in day
    assert day["trips"] == 2
    assert s["annual"]["days"] == {"weekday": 256, "saturday": 52, "sunday": 57}
    assert s["annual"]["net_energy_kwh"] == pytest.approx(256 * day["net_energy_kwh"])
    trips = pd.read_csv(out / "trips.csv")
    assert {"scheduled_arrival", "simulated_arrival", "arrival_delay_s"} <= set(trips.columns)
    series = pd.read_parquet(out / "train_series.parquet")
    assert set(series["trip_id"].astype(str)) == {"SYNC-E", "SYNC-W"}
    assert (out / "train_graph.png").exists()
    assert "net energy [kWh]" in capsys.readouterr().out


def test_run_cli_bad_timetable_exits_2(tmp_path, capsys):
    from netsim.cli import run
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + "weekday,X,eastbound,1,XYZ,,08:00:00,m7_10car,peak\n", encoding="utf-8")
    assert run(["run", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "XYZ" in err and "Traceback" not in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_optimal_plans_are_cached_and_no_worse_than_coasting(line, m7, tmp_path):
    from optimise.profiles.plans import OptimalPlanner
    tt = load_timetable("timetables/two_train_follow.csv", line)
    trips = [t for t in tt.trips if t.trip_id == "FOLLOW-1"]     # 510 s for a 468 s run
    planner = OptimalPlanner(1.0, line.name, 1.0, cache_dir=tmp_path / "plans")
    sim = DaySimulation(line, trips, lambda t: train_params(m7, t.load or "peak"), SimOptions(),
                        planner=planner, service_id="weekday")
    opt = sim.run()
    assert {r["plan"] for r in opt.stop_rows if r["plan"]} == {"optimal"}
    assert planner.computed == 1 and len(list((tmp_path / "plans").glob("*.json"))) == 1
    _, coast = simulate(line, m7, trips)
    net = lambda r: r.summary["traction_energy_kwh"] - r.summary["regenerated_energy_kwh"]  # noqa: E731
    assert net(opt) <= net(coast) * 1.001
    for r in opt.stop_rows:
        if r["arrival_delay_s"] is not None:
            assert r["arrival_delay_s"] <= 1.0                  # on time at the 1 s tick
    # a second planner finds the plans on disk and computes nothing
    again = OptimalPlanner(1.0, line.name, 1.0, cache_dir=tmp_path / "plans")
    DaySimulation(line, trips, lambda t: train_params(m7, t.load or "peak"), SimOptions(),
                  planner=again, service_id="weekday").run()
    assert again.computed == 0
