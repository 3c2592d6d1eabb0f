"""The regeneration identity: what the kernel regenerates is used on board, reused by other
trains, stored in WESS, returned to the substations or burnt, exactly, for the ideal supply,
the network and the network with WESS (two trains braking and starting at the same station)."""

import copy

import numpy as np
import pytest

from netsim.foundation.errors import EnergyBalanceError
from netsim.foundation.units import J_PER_KWH
from netsim.runner import REGEN_TERMS, RunConfig, check_day_balance, run_timetable

SYNC = "timetables/two_train_sync.csv"
WESS = "data/networks/babylon_wess_example.yaml"


@pytest.fixture(scope="module", params=["ideal", "network", "network+wess"])
def day(request):
    kw = {"supply": "ideal"} if request.param == "ideal" else {"supply": "network"}
    if request.param == "network+wess":
        kw["wess"] = WESS
    res = run_timetable(RunConfig(timetable=SYNC, services=("weekday",), plans="coasting", **kw))
    return request.param, res.days["weekday"]


def test_regenerated_equals_on_board_plus_reused_wess_returned_burnt(day):
    kind, d = day
    s = d.summary
    regen = s["regenerated_energy_kwh"]
    assert regen > 10.0
    parts = sum(s[k] for k in REGEN_TERMS)
    assert parts == pytest.approx(regen, rel=1e-9)
    # on board: the braking train's own auxiliaries at least (it brakes for tens of seconds),
    # and never everything
    assert 0.0 < s["regen_used_on_board_kwh"] < regen
    # the network is offered the rest: max(0, -p) of the recorded tick powers
    p = d.series["power_w"]
    offered_series = float(-p[p < 0].sum()) * 1.0 / J_PER_KWH         # tick 1 s
    assert s["regen_offered_kwh"] == pytest.approx(offered_series, rel=1e-9)
    assert s["regen_used_on_board_kwh"] + s["regen_offered_kwh"] == pytest.approx(regen, rel=1e-9)
    if kind == "ideal":      # the ideal supply takes everything offered
        assert s["regen_returned_to_substations_kwh"] == s["regen_offered_kwh"]
        assert s["regen_burnt_kwh"] == s["regen_reused_by_trains_kwh"] == s["regen_to_wess_kwh"] == 0.0
    else:                    # the westbound train starts while the eastbound one brakes
        assert s["regen_reused_by_trains_kwh"] > 1.0
        assert s["regen_returned_to_substations_kwh"] == 0.0        # diode substations
    if kind == "network+wess":
        assert s["regen_to_wess_kwh"] > 0.0


def test_a_ledger_that_loses_regeneration_is_an_error(day):
    _, d = day
    check_day_balance(d, 1.0)
    bad = copy.copy(d)
    bad.summary = dict(d.summary)
    bad.summary["regen_used_on_board_kwh"] *= 1.0 + 1e-6
    with pytest.raises(EnergyBalanceError, match="regeneration identity"):
        check_day_balance(bad, 1.0)
    missing = copy.copy(d)
    missing.summary = {k: v for k, v in d.summary.items() if k != "regen_used_on_board_kwh"}
    with pytest.raises(EnergyBalanceError, match="no regeneration ledger"):
        check_day_balance(missing, 1.0)


def test_on_board_is_min_of_regen_and_own_demand():
    """A braking train with 300 kW of auxiliaries regenerating 200 kW uses all of it; at
    2 MW it uses 300 kW and offers 1.7 MW (per train and tick, the ledger's definition)."""
    from netsim.supply import IdealSupply
    sup = IdealSupply()
    aux = 300e3
    for regen, traction in ((200e3, 0.0), (2e6, 0.0), (2e6, 0.5e6)):
        p = traction - regen + aux
        sup.begin_day()
        sup.solve_tick(np.zeros(1, np.int64), np.zeros(1), np.array([p]), np.ones(1),
                       np.array([aux]), None, 0.0, 1.0)
        sup.finish_tick()
        sup.finish_day(min(regen, traction + aux))
        s = sup.summary()
        assert (s["regen_used_on_board_kwh"] + s["regen_offered_kwh"]) * J_PER_KWH \
            == pytest.approx(regen, rel=1e-12)
        assert s["regen_offered_kwh"] * J_PER_KWH == pytest.approx(max(0.0, -p), abs=1e-6)
