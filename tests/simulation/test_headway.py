"""The blocking-time minimum headway: the library function, the run's warnings, and the
simulation agreeing with it (a follower closer than the headway is delayed by exactly the
shortfall; one at the headway is not delayed)."""

import math

import pytest

from netsim.cli import run as cli_main
from netsim.headway import blocking_times, minimum_headways
from netsim.line import load_line
from netsim.runner import RunConfig, run_timetable
from netsim.vehicle import load_vehicle, train_params

HEADER = "service_id,trip_id,direction,stop_sequence,station,arrival_time,departure_time,vehicle,load\n"


@pytest.fixture(scope="module")
def line():
    return load_line("data/lines/babylon.yaml")


@pytest.fixture(scope="module")
def tp():
    return train_params(load_vehicle("data/vehicles/m7_10car.yaml"), "peak")


def _hms(t):
    t = int(round(t))
    return f"{t // 3600:02d}:{t % 3600 // 60:02d}:{t % 60:02d}"


def two_trips(tmp_path, gap_s, run_s, stops=("JAM", "SAB")):
    t0 = 8 * 3600
    rows = []
    for k, tid in enumerate(("LEAD", "FOLLOW")):
        t = t0 + k * gap_s
        rows.append(f"weekday,{tid},eastbound,1,{stops[0]},,{_hms(t)},m7_10car,peak\n")
        rows.append(f"weekday,{tid},eastbound,2,{stops[1]},{_hms(t + run_s)},,m7_10car,peak\n")
    p = tmp_path / f"two_{gap_s}.csv"
    p.write_text(HEADER + "".join(rows), encoding="utf-8")
    return run_timetable(RunConfig(timetable=str(p), services=("weekday",), supply="ideal",
                                   plans="coasting")).days["weekday"]


def test_headway_table_covers_every_pair_and_is_positive(line, tp):
    rows = minimum_headways(line, tp)
    assert len(rows) == 2 * (len(line.stations) - 1)
    for r in rows:
        assert 30.0 < r.headway_s < 300.0, r
        # at least the time for the train to run its own length and clear a block
        assert r.headway_s > tp.length_m / tp.max_speed_m_per_s
    # blocking times are ordered along the route and each lasts longer than zero
    bts, _ = blocking_times(line, tp, line.codes)
    assert all(b.released_s > b.needed_s for b in bts)
    assert all(b2.needed_s >= b1.needed_s for b1, b2 in zip(bts, bts[1:]))


def test_a_train_60_s_behind_is_warned_about_and_delayed_by_the_headway(line, tp, tmp_path):
    (h,) = minimum_headways(line, tp, ["JAM", "SAB"])
    run_s = math.ceil(h.running_time_s)          # no allowance: both trains run flat-out
    assert h.headway_s > 60.0
    day = two_trips(tmp_path, 60, run_s)
    (w,) = day.summary["headway_warnings"]
    assert "LEAD" in w and "FOLLOW" in w and "JAM" in w and "SAB" in w
    arr = {r["trip_id"]: r["simulated_arrival_s"] for r in day.stop_rows if r["station"] == "SAB"}
    # the follower follows at exactly the minimum headway (within one tick)
    assert arr["FOLLOW"] - arr["LEAD"] == pytest.approx(h.headway_s, abs=1.0)
    fol = next(r for r in day.trip_rows if r["trip_id"] == "FOLLOW")
    assert fol["final_delay_s"] == pytest.approx(h.headway_s - 60.0 + (h.running_time_s - run_s), abs=1.0)
    assert fol["signal_stops"] == 1


@pytest.mark.parametrize("stops", [("JAM", "SAB"), ("LYN", "RVC"), ("RVC", "BWN")])
def test_at_the_headway_the_follower_is_not_hindered(line, tp, tmp_path, stops):
    (h,) = minimum_headways(line, tp, list(stops))
    run_s = math.ceil(h.running_time_s)
    ok = two_trips(tmp_path, math.ceil(h.headway_s) + 1, run_s, stops)
    assert not ok.summary["headway_warnings"]
    fol = next(r for r in ok.trip_rows if r["trip_id"] == "FOLLOW")
    assert fol["signal_stops"] == 0 and fol["signal_wait_s"] == 0.0
    lead = next(r for r in ok.trip_rows if r["trip_id"] == "LEAD")
    assert fol["final_delay_s"] == pytest.approx(lead["final_delay_s"], abs=1e-6)
    # 5 s closer than the headway: warned, and the follower loses time
    close = two_trips(tmp_path, math.floor(h.headway_s) - 5, run_s, stops)
    assert len(close.summary["headway_warnings"]) == 1
    fol = next(r for r in close.trip_rows if r["trip_id"] == "FOLLOW")
    assert fol["final_delay_s"] > 3.0


def test_headway_command(capsys, tmp_path):
    out = tmp_path / "h.csv"
    assert cli_main(["headway", "babylon", "--vehicle", "m7_10car", "--stops", "JAM,LYN,RVC",
                     "--csv", str(out)]) == 0
    text = capsys.readouterr().out
    assert "eastbound  JAM   LYN" in text and "blocking-time" in text
    assert out.read_text().count("\n") == 3
    assert cli_main(["headway", "babylon", "--vehicle", "m7_10car", "--stops", "RVC,JAM,LYN"]) == 2
    assert "one direction" in capsys.readouterr().err


def test_block_layout_from_the_line_file_sets_the_headway(tmp_path, tp, capsys):
    import yaml
    spec = yaml.safe_load(open("data/lines/babylon.yaml"))
    # one long block out of Jamaica (0 - 3,000 m): the follower waits for the leader's tail to
    # clear 3 km instead of 1.1 km
    spec["signalling"] = {"block_boundaries_m": [0.0, 3000.0, 4506.2], "aspects": 3}
    p = tmp_path / "long_block.yaml"
    p.write_text(yaml.safe_dump(spec), encoding="utf-8")
    long_line = load_line(p)
    assert long_line.block_boundaries_m()[:3] == [0.0, 3000.0, 4506.2]
    (h_long,) = minimum_headways(long_line, tp, ["JAM", "SAB"])
    (h,) = minimum_headways(load_line("data/lines/babylon.yaml"), tp, ["JAM", "SAB"])
    assert h_long.critical_exit_m == 3000.0 and h_long.headway_s > h.headway_s + 30.0
    # a signal off the line is an input error naming the field
    spec["signalling"] = {"block_boundaries_m": [0.0, 99999.0]}
    p.write_text(yaml.safe_dump(spec), encoding="utf-8")
    assert cli_main(["headway", str(p), "--vehicle", "m7_10car"]) == 2
    assert "block_boundaries_m" in capsys.readouterr().err
