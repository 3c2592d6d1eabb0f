"""The batch step (issue #15, items 1 and 4): every train of a tick in one compiled call
(netsim._tps_kernel.step_trains; the ideal supply's quiet ticks several at a time,
step_ticks) against the reference, one train at a time (DaySimulation._step_train). With the
compiled kernel under both, the days must be the same exactly (event traces, rows, summaries,
series); against the Python kernel one train at a time (the reference of the issue) the
traces, rows and counts exactly and the energies and series to 1e-9 relative."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from netsim import tps
from netsim.driving import scenario_plan
from netsim.line import load_line
from netsim.planning import CoastingPlanner
from netsim.runner import RunConfig, VehicleBook, make_planner, make_supply
from netsim.simulation import DaySimulation, Perturbation, SimOptions
from netsim.timetable import load_timetable, parse_timetable
from tests.simulation.test_compiled_kernel import kernel

pytestmark = pytest.mark.skipif(tps.KERNEL != "compiled", reason="numba is not installed")

ROOT = Path(__file__).resolve().parents[2]
HEADER = "service_id,trip_id,direction,stop_sequence,station,arrival_time,departure_time,vehicle,load\n"
REL = 1e-9


@pytest.fixture(scope="module")
def line():
    return load_line(ROOT / "data" / "lines" / "babylon.yaml")


def run_day(line, trips, supply, planner, batch, perturb=None, kernel_name="compiled", series=True):
    book = VehicleBook("m7_10car")
    with kernel(kernel_name):
        sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                            SimOptions(trace=True, batch=batch, record_series=series,
                                       perturbation=Perturbation.parse(perturb, 2) if perturb else None),
                            supply=make_supply(RunConfig(timetable="-", supply=supply), line),
                            planner=planner, service_id="weekday")
        assert sim._batching == (batch and kernel_name == "compiled")
        return sim, sim.run()


def close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= REL * max(abs(a), abs(b), 1.0)
    return a == b


def assert_same(a, b, rel=0.0):
    """Days ``a`` and ``b`` the same: exactly (rel 0) or the floats to ``rel`` relative."""
    assert a.events == b.events
    for ra, rb in ((a.stop_rows, b.stop_rows), (a.trip_rows, b.trip_rows)):
        assert len(ra) == len(rb)
        for x, y in zip(ra, rb):
            assert x.keys() == y.keys()
            assert all(close(x[k], y[k]) if rel else x[k] == y[k] for k in x), (x, y)
    for k, v in a.summary.items():
        if k != "replan_wall_s":
            w = b.summary[k]
            assert (close(v, w) if rel and isinstance(v, float) else v == w or v != v and w != w), k
    assert a.series.keys() == b.series.keys()
    for k in a.series:
        assert a.series[k].dtype == b.series[k].dtype
        if rel:
            np.testing.assert_allclose(a.series[k], b.series[k], rtol=rel, atol=0)
        else:
            np.testing.assert_array_equal(a.series[k], b.series[k])
    for k in a.supply_series:
        np.testing.assert_array_equal(np.asarray(a.supply_series[k]), np.asarray(b.supply_series[k]))


def morning_peak(line):
    tt = load_timetable(ROOT / "timetables" / "babylon_2022.csv", line)
    trips = [t for t in tt.by_service("weekday") if 7.0 * 3600 <= t.first_departure_s < 8.0 * 3600]
    assert len(trips) >= 8
    # and a copy of each 4 minutes later (the dense case of issue #11): followers held at signals
    return trips + [t.shifted(240.0, f"{t.trip_id}+4") for t in trips]


@pytest.mark.parametrize("supply,perturb", [("network", None), ("ideal", None),
                                             ("ideal", "initial=0.4:90,dwell=0.3:30")])
def test_morning_peak_batched_is_the_reference(line, tmp_path, supply, perturb):
    """A morning peak with the network's caps and re-steps, followers at red signals, late
    departures and re-plans: the batch step gives the one-by-one day exactly."""
    trips = morning_peak(line)
    planner = make_planner(RunConfig(timetable="-", supply=supply, plan_cache_dir=str(tmp_path)), line)
    _, ref = run_day(line, trips, supply, planner, batch=False, perturb=perturb)
    sim, got = run_day(line, trips, supply, planner, batch=True, perturb=perturb)
    kinds = {e[2] for e in ref.events}
    assert {"signal_red", "depart", "block_clear"} <= kinds, kinds
    if supply == "network":
        assert {"curtailed", "replan"} <= kinds, kinds          # the network caps and re-steps
    if perturb:
        assert "late_departure" in kinds
    assert_same(got, ref)


def test_morning_peak_on_the_network_against_the_python_kernel(line, tmp_path):
    """The issue's reference: the Python kernel, one train at a time; the batch step of the
    compiled kernel gives the same traces and rows, and energies and series to 1e-9."""
    trips = morning_peak(line)
    planner = make_planner(RunConfig(timetable="-", supply="network", plan_cache_dir=str(tmp_path)), line)
    _, ref = run_day(line, trips, "network", planner, batch=True, kernel_name="python")
    _, got = run_day(line, trips, "network", planner, batch=True)
    assert {"curtailed", "replan"} <= {e[2] for e in ref.events}
    assert_same(got, ref, rel=REL)


def test_without_series_the_day_is_the_same(line, tmp_path, monkeypatch):
    """Without the per-tick series the batch step reuses its output columns (and books the
    ideal supply's powers each time they fill up): the same summary and rows."""
    from netsim.supply import IdealSupply
    booked = []
    book = IdealSupply.book_tick
    monkeypatch.setattr(IdealSupply, "book_tick", lambda self, p, dt: booked.append(len(p)) or book(self, p, dt))
    for supply, trips in (("ideal", morning_peak(line)), ("network", morning_peak(line)[:10])):
        planner = make_planner(RunConfig(timetable="-", supply=supply, plan_cache_dir=str(tmp_path)), line)
        _, ref = run_day(line, trips, supply, planner, batch=False)
        n_ref = len(booked)
        sim, got = run_day(line, trips, supply, planner, batch=True, series=False)
        assert got.series["time_s"].size == 0 and got.series["train"].dtype == np.int64
        assert got.summary == {**ref.summary, "replan_wall_s": got.summary["replan_wall_s"]}
        assert got.trip_rows == ref.trip_rows and got.events == ref.events
        if supply == "ideal":            # once a tick one by one; a few times a day batched
            assert n_ref == ref.summary["ticks"] and 2 <= len(booked) - n_ref < 100
            assert sum(booked[n_ref:]) == sum(booked[:n_ref]) == len(ref.series["time_s"])


class ScenarioPlanner(CoastingPlanner):
    """Every leg driven by one of the seeds' scenarios, for the running time it is given."""

    def __init__(self, scenario: str) -> None:
        super().__init__(1.0)
        self.scenario = scenario
        self._plans = {}

    def plan(self, tp, path, available_s):
        key = (id(tp), path.origin, path.destination, round(available_s))
        if key not in self._plans:
            r = scenario_plan(self.scenario, tp, path, running_time_s=round(available_s) - 0.5, dt_s=1.0)
            self._plans[key] = (r.plan, f"scenario {self.scenario}")
        return self._plans[key]


def repeated_service(n=4, headway_min=12):
    """The same three-stop trip every ``headway_min`` minutes each way."""
    rows = []
    for i in range(n):
        t0 = 7 * 60 + i * headway_min
        hm = lambda m: f"{m // 60:02d}:{m % 60:02d}:00"        # noqa: E731
        rows += [f"weekday,E{i},eastbound,1,JAM,,{hm(t0)},m7_10car,peak",
                 f"weekday,E{i},eastbound,2,LYN,{hm(t0 + 9)},{hm(t0 + 10)},m7_10car,peak",
                 f"weekday,E{i},eastbound,3,RVC,{hm(t0 + 13)},,m7_10car,peak",
                 f"weekday,W{i},westbound,1,RVC,,{hm(t0 + 5)},m7_10car,offpeak",
                 f"weekday,W{i},westbound,2,LYN,{hm(t0 + 8)},{hm(t0 + 9)},m7_10car,offpeak",
                 f"weekday,W{i},westbound,3,JAM,{hm(t0 + 18)},,m7_10car,offpeak"]
    return HEADER + "\n".join(rows) + "\n"


@pytest.mark.parametrize("scenario,headway", [("I", 12), ("II", 3), ("III", 12)])
def test_every_scenario_batched_is_the_reference(line, scenario, headway):
    """Scenarios I-III of the seeds for every leg (IV, the optimiser's plans, is the morning
    peak above), on the ideal supply (several quiet ticks per call) and the network."""
    tt = parse_timetable(repeated_service(headway_min=headway), line)
    planner = ScenarioPlanner(scenario)
    for supply in ("ideal", "network"):
        _, ref = run_day(line, list(tt.trips), supply, planner, batch=False)
        sim, got = run_day(line, list(tt.trips), supply, planner, batch=True)
        assert_same(got, ref)
        assert math.isfinite(got.summary["net_energy_kwh"]) and got.summary["trips"] == 8
        if headway == 3:                     # followers stop at red signals
            assert got.summary["signal_stops"] > 0 and any(e[2] == "signal_stop" for e in got.events)
        assert sim.ticks == len({round(x, 6) for x in got.series["time_s"]})


def test_a_stall_is_the_same_error(line, monkeypatch):
    """A plan that coasts to a stop short of the platform (with the slow-coasting re-plan,
    which would save it, turned off): the batch step raises the reference's error (exit code
    2 in the CLI: an InputError naming the trip)."""
    import netsim.simulation as simulation
    monkeypatch.setattr(simulation, "LOW_COAST_M_PER_S", 0.0)
    class Stalling(CoastingPlanner):
        def plan(self, tp, path, available_s):
            from netsim.tps import DrivingPlan
            return DrivingPlan(coast1_speed_m_per_s=9.0, target_speed_m_per_s=30.0, cruise=False), "stall"

    text = HEADER + ("weekday,E0,eastbound,1,JAM,,07:00:00,m7_10car,peak\n"
                     "weekday,E0,eastbound,2,SAB,07:04:00,,m7_10car,peak\n")
    tt = parse_timetable(text, line)
    msgs = []
    for batch in (False, True):
        with pytest.raises(Exception) as e:
            run_day(line, list(tt.trips), "ideal", Stalling(1.0), batch=batch)
        msgs.append((type(e.value).__name__, str(e.value)))
    assert msgs[0] == msgs[1] and msgs[0][0] == "InputError" and "E0" in msgs[0][1], msgs
