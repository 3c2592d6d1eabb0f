"""Annual pricing of simulated days by tariff period (hand-checkable cases)."""

from types import SimpleNamespace

import numpy as np
import pytest

from optimise.pricing import price_run
from optimise.tariffs import load_tariff


def _day(p_w=1.0e6, start=8 * 3600, hours=1.0, tick=1.0):
    t_end = start + tick + np.arange(int(hours * 3600 / tick)) * tick     # tick ends
    return SimpleNamespace(series={"time_s": t_end, "power_w": np.full(t_end.shape, p_w)},
                           supply_series={})


def test_energy_cost_by_period_con_edison():
    days = {d: _day() for d in ("weekday", "saturday", "sunday")}
    out = price_run(days, load_tariff("data/tariffs/coned_tou_allen2022.yaml"), 1.0, 2022)
    e = out["energy_by_period"]
    # 1 MWh a day at 08:00-09:00: peak on the 86 summer and 170 other weekdays of 2022,
    # off-peak on the 52 Saturdays and 57 Sunday-service days
    assert e["summer_peak"]["energy_kwh"] == pytest.approx(86 * 1000.0)
    assert e["winter_peak"]["energy_kwh"] == pytest.approx(170 * 1000.0)
    assert e["off_peak"]["energy_kwh"] == pytest.approx(109 * 1000.0)
    assert out["total_cost_usd"] == pytest.approx(86e3 * 0.35 + 170e3 * 0.17 + 109e3 * 0.013)
    assert out["co2_lb"] == pytest.approx(365e3 * 0.85)


def test_demand_charges_lipa():
    days = {d: _day() for d in ("weekday", "saturday", "sunday")}
    out = price_run(days, load_tariff("data/tariffs/lipa_285_2022.yaml"), 1.0, 2022)
    # 1 MW from 08:00 to 09:00 on weekdays: the shoulder window in every month
    # ($6.58 + $0.44 per kW), never the summer peak (10:00-22:00)
    assert out["demand_cost_usd"] == pytest.approx(12 * 1000.0 * (6.58 + 0.44))
    assert "energy_cost_usd" not in out           # Rate 285 energy rates are not in the data


def test_pricing_needs_every_day_type():
    from netsim.foundation.errors import InputError
    with pytest.raises(InputError):
        price_run({"weekday": _day()}, load_tariff("data/tariffs/coned_tou_allen2022.yaml"), 1.0)
