"""Demand charges from calendar-true interval averages (idle time counts as zero), checked
against hand-computed cases under LIPA Rate 285 (15-minute intervals)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from optimise.pricing import interval_average_kw, price_run
from optimise.tariffs import load_tariff

SUMMER_PEAK = 26.85 + 1.80     # USD/kW-month, Jun-Sep weekdays 10-22 (base + adjustment)
SHOULDER = 6.58 + 0.44         # USD/kW-month, Oct-May weekdays 07-23 (and Jun-Sep 07-10, 22-23)


def _day(start_s: float, seconds: int, power_w: float, tick_s: float = 1.0):
    t = start_s + np.arange(0, seconds, tick_s)
    return SimpleNamespace(supply_series={"time_s": t,
                                          "substation_power_w": np.full((t.size, 1), power_w)},
                           series={})


def _bill(weekday, tick_s=1.0):
    quiet = _day(3 * 3600.0, 60, 1e5, tick_s)         # weekends: a minute at 03:00 (off-peak)
    return price_run({"weekday": weekday, "saturday": quiet, "sunday": quiet},
                     load_tariff("lipa_285_2022"), tick_s)


def test_interval_average_counts_idle_time_as_zero():
    t, kw = interval_average_kw(np.arange(600.0, 720.0), np.full(120, 1e6), 1.0, 900.0)
    assert t.size == 96 and kw[0] == pytest.approx(1000.0 * 120 / 900)
    assert np.count_nonzero(kw) == 1


def test_two_minute_trip_is_billed_on_its_15_minute_average():
    # 1 MW for 120 s from 10:00:00: energy 33.33 kWh in the 10:00-10:15 interval ->
    # demand 133.33 kW (not 1,000 kW); June-September in the summer peak, the other
    # eight months in the shoulder period
    res = _bill(_day(10 * 3600.0, 120, 1e6))
    d = 1000.0 * 120 / 900
    expected = 4 * d * SUMMER_PEAK + 8 * d * SHOULDER
    assert res["demand_cost_usd"] == pytest.approx(expected, rel=1e-9)
    peaks = {(r["month"], r["period"]): r["max_demand_kw"] for r in res["demand_charges"]}
    assert peaks[(7, "summer_peak")] == pytest.approx(d)
    assert peaks[(1, "shoulder")] == pytest.approx(d)
    assert "energy_cost_usd" not in res and "prices no energy" in res["note"]


def test_trip_across_an_interval_boundary_is_split():
    # 10:14:00-10:16:00: 60 s in each interval -> 66.67 kW each, the monthly maximum 66.67 kW
    res = _bill(_day(10 * 3600.0 + 14 * 60, 120, 1e6))
    d = 1000.0 * 60 / 900
    assert res["demand_cost_usd"] == pytest.approx(4 * d * SUMMER_PEAK + 8 * d * SHOULDER)


def test_coarser_tick_gives_the_same_demand():
    a = _bill(_day(10 * 3600.0, 120, 1e6, 1.0), 1.0)["demand_cost_usd"]
    b = _bill(_day(10 * 3600.0, 120, 1e6, 5.0), 5.0)["demand_cost_usd"]
    assert a == pytest.approx(b)
