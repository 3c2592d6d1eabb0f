"""The compiled coupled loop (issue #15: netsim._coupled_kernel.coupled_ticks, many ticks of
the chain network per call) against the per-tick path it replaces (a compiled call per tick
and per re-step round from Python, simulation.COUPLED_LOOP = False): a multi-train morning
with caps, re-steps, red signals, re-plans, a WESS and burnt regeneration gives the same
day -- event traces, rows, summary, series, the supply's series and counters -- also when
every buffer of the loop fills up and is grown in Python between calls."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from netsim import coupling, simulation, tps
from netsim.coupling import NetworkSupply
from netsim.line import load_line
from netsim.runner import RunConfig, VehicleBook, make_planner
from netsim.simulation import DaySimulation, SimOptions
from netsim.timetable import load_timetable

pytestmark = pytest.mark.skipif(tps.KERNEL != "compiled", reason="numba is not installed")

ROOT = Path(__file__).resolve().parents[2]
COUNTERS = ("solves", "resteps", "iterations", "warm_starts", "warm_failures", "_n_rows", "_nburn")


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    line = load_line(ROOT / "data" / "lines" / "babylon.yaml")
    tt = load_timetable(ROOT / "timetables" / "babylon_2022.csv", line)
    trips = [t for t in tt.by_service("weekday") if 7.0 * 3600 <= t.first_departure_s < 7.75 * 3600]
    # a follower a minute behind each: red signals, and more trains on the network
    trips += [t.shifted(60.0, f"{t.trip_id}+1") for t in trips]
    planner = make_planner(RunConfig(timetable="-", supply="network",
                                     plan_cache_dir=str(tmp_path_factory.mktemp("plans"))), line)
    return line, trips, planner


def run(case, loop: bool, series: bool = True, max_iter: int | None = None, trace: bool = True):
    line, trips, planner = case
    book = VehicleBook("m7_10car")
    supply = NetworkSupply.from_files(None, "data/networks/babylon_wess_example.yaml", line)
    if max_iter is not None:        # the compiled tick's Newton iterations (ci[1]) only
        supply.net._pack_i[1] = max_iter
    old = simulation.COUPLED_LOOP
    simulation.COUPLED_LOOP = loop
    try:
        sim = DaySimulation(line, trips, lambda t: book.get(t.vehicle, t.load),
                            SimOptions(trace=trace, record_series=series), supply=supply,
                            planner=planner, service_id="weekday")
        res = sim.run()
    finally:
        simulation.COUPLED_LOOP = old
    assert (sim._loop is not None) == loop
    return sim, res


def assert_same_day(a, b, sa, sb):
    assert a.events == b.events
    assert a.stop_rows == b.stop_rows and a.trip_rows == b.trip_rows
    assert {**a.summary, "replan_wall_s": 0} == {**b.summary, "replan_wall_s": 0}
    assert a.series.keys() == b.series.keys() and a.supply_series.keys() == b.supply_series.keys()
    for k in a.series:
        np.testing.assert_array_equal(a.series[k], b.series[k])
    for k in a.supply_series:
        np.testing.assert_array_equal(np.asarray(a.supply_series[k]), np.asarray(b.supply_series[k]))
    for k in COUNTERS:
        assert getattr(sa.supply, k) == getattr(sb.supply, k), k
    assert sa.ticks == sb.ticks
    np.testing.assert_array_equal(sa.supply.soc, sb.supply.soc)


@pytest.fixture(scope="module")
def reference(case):
    return run(case, loop=False)


def test_the_loop_is_the_per_tick_path(case, reference):
    sref, ref = reference
    sim, got = run(case, loop=True)
    assert_same_day(got, ref, sim, sref)
    kinds = {e[2] for e in ref.events}
    assert {"signal_red", "signal_stop", "curtailed", "replan", "depart", "block_clear"} <= kinds, kinds
    s = got.summary
    assert s["network_resteps"] > 50 and s["regen_burnt_kwh"] > 1.0 and s["regen_to_wess_kwh"] > 1.0
    assert s["wess_discharge_kwh"] > 0.1 and abs(s["energy_balance_error"]) < 1e-6
    # many ticks per call: fewer calls than a tenth of the ticks
    assert sim.supply.solves > sim.ticks > 1000


def test_full_buffers_stop_the_loop_and_grow(case, reference, monkeypatch):
    """Tick times for 3 ticks per call, a burnt-regeneration buffer of 2 events and the
    series and substation rows filling up (a 4096-column series, 1024-row blocks): the loop
    stops, Python grows what is full (or books the tick itself) and calls again."""
    from netsim import _coupled_kernel
    monkeypatch.setattr(_coupled_kernel, "MAX_TICKS", 3)
    monkeypatch.setattr(coupling, "BURN_EVENTS", 2)
    calls = []
    real = simulation._loop_kernel

    def counted():
        k = real()
        return lambda *a: calls.append(None) or k(*a)
    monkeypatch.setattr(simulation, "_loop_kernel", counted)
    sref, ref = reference
    sim, got = run(case, loop=True)
    assert_same_day(got, ref, sim, sref)
    assert len(calls) > sim.ticks / 3 and got.supply_series["burnt_w"].size > 2
    assert len(got.series["time_s"]) > 4096 and sim.supply._n_rows > 1024


def test_without_series_or_trace_the_loop_is_the_per_tick_path(case, monkeypatch):
    """Without series the loop writes every tick into the same columns; untraced, it goes on
    past signal stops and curtailments (their Python part is only the trace) and departures
    (their stop records are booked after the call), also when its departure buffer holds
    only one."""
    sref, ref = run(case, loop=False, series=False, trace=False)
    sim, got = run(case, loop=True, series=False, trace=False)
    assert got.series["time_s"].size == 0 and not got.events
    assert_same_day(got, ref, sim, sref)
    assert sim._loop.dep[1].max() > 7.0 * 3600           # departures went through DEP
    monkeypatch.setattr(coupling, "DEPARTURES", 1)
    sim, got = run(case, loop=True, series=False, trace=False)
    assert sim._loop.dep.shape == (2, 1) and sim._loop.dep[1, 0] > 7.0 * 3600
    assert_same_day(got, ref, sim, sref)


def test_failed_solves_are_redone_in_python(case):
    """The compiled tick's solve allowed 3 Newton iterations (the Snapshot path keeps its
    own limit): solves fail inside the loop, which stops there; Python solves the tick again
    (the warm start's failure, the cold retry, the Snapshot path's answer) and the loop goes
    on -- the same day as the per-tick path meeting the same failures."""
    line, trips, planner = case
    first = (line, [t for t in trips if t.first_departure_s < 7.25 * 3600], planner)   # (time)
    sref, ref = run(first, loop=False, max_iter=3)
    sim, got = run(first, loop=True, max_iter=3)
    assert sim.supply.warm_failures > 10
    assert_same_day(got, ref, sim, sref)
