"""Dense service, shortened: the bundled weekday's morning peak (first departures 07:00-09:00)
with copies of every trip shifted by +4 and +8 minutes (the issue's 2x and 3x), run with both
supplies. The full days are in bench/bench_dense.py."""


import pytest

from netsim.line import load_line
from netsim.runner import RunConfig, VehicleBook, check_day_balance, make_planner, make_supply
from netsim.simulation import DaySimulation, SimOptions
from netsim.timetable import load_timetable


def dense(trips, factor, window_s):
    base = [t for t in trips if window_s[0] <= t.first_departure_s < window_s[1]]
    out = list(base)
    for m in (4, 8)[:factor - 1]:
        d = 60.0 * m
        for t in base:
            out.append(t.shifted(d, f"{t.trip_id}+{m}"))
    return out


@pytest.fixture(scope="module")
def setting():
    line = load_line("data/lines/babylon.yaml")
    trips = list(load_timetable("timetables/babylon_2022.csv", line).by_service("weekday"))
    return line, trips


@pytest.mark.parametrize("supply, factor", [("ideal", 2), ("ideal", 3), ("network", 3)])
def test_dense_morning_peak_completes_with_signal_waits_and_closed_ledgers(setting, supply, factor):
    line, trips = setting
    tr = dense(trips, factor, (7 * 3600, 9 * 3600))
    base = len(tr) // factor
    assert base >= 8
    cfg = RunConfig(timetable="-", supply=supply, plans="optimal")
    book = VehicleBook("data/vehicles/m7_10car.yaml")
    sim = DaySimulation(line, tr, lambda t: book.get(t.vehicle, t.load), SimOptions(),
                        supply=make_supply(cfg, line), planner=make_planner(cfg, line),
                        service_id="weekday")
    day = sim.run()
    assert day.trips == len(tr)                              # every trip completes
    assert check_day_balance(day, 1.0) < 1e-3                # raises if a ledger does not close
    s = day.summary
    # at 2x the copies run 4 minutes behind, more than the headway (64-113 s): no signal stops;
    # at 3x a +8 copy runs 2 minutes ahead of the next trip of a 10-minute service: it is held
    if factor == 3:
        assert s["signal_stops"] > 20 and s["signal_wait_s"] > 600.0
    else:
        assert s["signal_stops"] == 0 and s["signal_wait_s"] == 0.0
    assert s["signal_wait_s"] == pytest.approx(sum(r["signal_wait_s"] for r in day.trip_rows))
    assert sum(r["signal_wait_s"] for r in day.stop_rows if r["signal_wait_s"]) == pytest.approx(s["signal_wait_s"])
    assert 0.0 < s["punctuality_1min"] <= s["punctuality_3min"] <= s["punctuality_5min"] <= 1.0
    if s["max_delay_s"] > 0.0:
        assert s["largest_delays"][0]["max_delay_s"] == pytest.approx(s["max_delay_s"])
    assert factor < 3 or s["max_delay_s"] > 60.0           # knock-on delays at 3x
    if supply == "network":
        assert abs(s["energy_balance_error"]) < 1e-3
