"""Tariff periods, vectorised pricing, annualisation over the calendar, demand charges."""

import datetime as dt

import numpy as np
import pandas as pd
import pytest

from netsim.foundation.calendar import dates_of_year, service_day_type
from netsim.foundation.errors import InputError
from optimise.tariffs import (CO2_LB_PER_KWH, KG_PER_LB, _as_calendar, co2_kg, co2_lb,
                              load_tariff)

CONED = "data/tariffs/coned_tou_allen2022.yaml"
LIPA = "data/tariffs/lipa_285_2022.yaml"


@pytest.fixture(scope="module")
def coned():
    return load_tariff(CONED)


@pytest.fixture(scope="module")
def lipa():
    return load_tariff(LIPA)


# ---------------------------------------------------------------- periods (Table 5.5)

@pytest.mark.parametrize("when, period, rate", [
    (dt.datetime(2022, 7, 13, 9, 0), "summer_peak", 0.35),     # July Wednesday 09:00
    (dt.datetime(2022, 7, 16, 9, 0), "off_peak", 0.013),       # July Saturday
    (dt.datetime(2022, 7, 17, 12, 0), "off_peak", 0.013),      # July Sunday
    (dt.datetime(2022, 11, 24, 12, 0), "off_peak", 0.013),     # Thanksgiving (Sunday service)
    (dt.datetime(2022, 7, 4, 12, 0), "off_peak", 0.013),       # Independence Day, a Monday
    (dt.datetime(2022, 7, 13, 22, 0), "off_peak", 0.013),      # 22:00 exactly: window end excluded
    (dt.datetime(2022, 7, 13, 21, 59, 59), "summer_peak", 0.35),
    (dt.datetime(2022, 7, 13, 8, 0), "summer_peak", 0.35),     # 08:00 exactly: start included
    (dt.datetime(2022, 7, 13, 7, 59, 59), "off_peak", 0.013),
    (dt.datetime(2022, 1, 12, 8, 0), "winter_peak", 0.17),
    (dt.datetime(2022, 10, 3, 15, 30), "winter_peak", 0.17),   # October is winter
    (dt.datetime(2022, 9, 30, 15, 30), "summer_peak", 0.35),   # September is summer
    (dt.datetime(2022, 11, 25, 12, 0), "winter_peak", 0.17),   # day after Thanksgiving: a weekday
])
def test_coned_periods(coned, when, period, rate):
    assert coned.period_of(when) == period
    assert coned.energy_rate_usd_per_kwh(when) == rate


@pytest.mark.parametrize("when, period", [
    (dt.datetime(2022, 7, 13, 6, 59), "off_peak"),
    (dt.datetime(2022, 7, 13, 7, 0), "shoulder"),
    (dt.datetime(2022, 7, 13, 9, 59), "shoulder"),
    (dt.datetime(2022, 7, 13, 10, 0), "summer_peak"),
    (dt.datetime(2022, 7, 13, 22, 0), "shoulder"),
    (dt.datetime(2022, 7, 13, 23, 0), "off_peak"),
    (dt.datetime(2022, 1, 12, 7, 0), "shoulder"),
    (dt.datetime(2022, 1, 12, 22, 59), "shoulder"),
    (dt.datetime(2022, 1, 15, 12, 0), "off_peak"),             # Saturday
])
def test_lipa_periods(lipa, when, period):
    assert lipa.period_of(when) == period


def test_vectorised_day_types_match_the_calendar():
    dates = dates_of_year(2022)
    _, code, _, _ = _as_calendar(pd.DatetimeIndex(dates))
    names = np.array(["weekday", "saturday", "sunday"])[code]
    assert list(names) == [service_day_type(d) for d in dates]


def test_vector_equals_scalar(coned):
    rng = np.random.default_rng(7)
    stamps = pd.Timestamp("2022-01-01") + pd.to_timedelta(
        rng.integers(0, 365 * 86400, 400), unit="s")
    codes = coned.period_codes(stamps)
    assert [coned.period_names[c] for c in codes] == [coned.period_of(t.to_pydatetime()) for t in stamps]


def test_date_seconds_form_rolls_past_midnight(coned):
    # 09:00 of the next day: Thursday -> Friday (peak), Friday -> Saturday (off-peak)
    secs = np.array([86400 + 9 * 3600.0])
    assert coned.period_names[coned.period_codes((dt.date(2022, 7, 14), secs))[0]] == "summer_peak"
    assert coned.period_names[coned.period_codes((dt.date(2022, 7, 15), secs))[0]] == "off_peak"


# ---------------------------------------------------------------- pricing

def test_price_one_day_closed_form(coned):
    secs = np.arange(86400.0)
    energy = np.full(secs.size, 1.0 / 3600.0)  # 1 kW for one second each tick
    bill = coned.price_energy((dt.date(2022, 7, 13), secs), energy)
    d = bill.as_dict()
    assert d["summer_peak"]["energy_kwh"] == pytest.approx(14.0)
    assert d["off_peak"]["energy_kwh"] == pytest.approx(10.0)
    assert d["winter_peak"]["energy_kwh"] == 0.0
    assert bill.total_cost_usd == pytest.approx(14 * 0.35 + 10 * 0.013)


def test_annual_energy_by_period_counts_the_calendar(coned):
    secs = np.arange(0.0, 86400.0, 60.0)
    e = np.full(secs.size, 1.0 / 60.0)  # 1 kW all day
    bill = coned.annual_energy_by_period({k: (secs, e) for k in ("weekday", "saturday", "sunday")})
    summer_days = sum(1 for d in dates_of_year(2022)
                      if d.month in (6, 7, 8, 9) and service_day_type(d) == "weekday")
    winter_days = sum(1 for d in dates_of_year(2022)
                      if d.month not in (6, 7, 8, 9) and service_day_type(d) == "weekday")
    assert summer_days + winter_days == 256
    d = bill.as_dict()
    assert d["summer_peak"]["energy_kwh"] == pytest.approx(14 * summer_days)
    assert d["winter_peak"]["energy_kwh"] == pytest.approx(14 * winter_days)
    assert bill.total_energy_kwh == pytest.approx(24 * 365)


def test_annual_ticks_after_midnight_priced_on_the_next_date(coned):
    # a weekday service day with one kWh at 24:00 + 09:00, i.e. 09:00 of the next date
    secs, e = np.array([86400 + 9 * 3600.0]), np.array([1.0])
    zero = (np.array([0.0]), np.array([0.0]))
    bill = coned.annual_energy_by_period({"weekday": (secs, e), "saturday": zero, "sunday": zero})
    want = sum(1 for d in dates_of_year(2022) if service_day_type(d) == "weekday"
               and (d + dt.timedelta(days=1)).month in (6, 7, 8, 9)
               and service_day_type(d + dt.timedelta(days=1)) == "weekday")
    assert bill.as_dict()["summer_peak"]["energy_kwh"] == want


def test_co2_constant():
    assert co2_lb(1.0) == CO2_LB_PER_KWH == 0.85
    assert co2_kg(100.0) == pytest.approx(85 * KG_PER_LB)
    assert co2_lb(np.array([1.0, 2.0])).tolist() == [0.85, 1.7]


# ---------------------------------------------------------------- demand charges (Rate 285)

def _july_minutes():
    return pd.date_range("2022-07-01", "2022-08-01", freq="1min", inclusive="left")


def test_demand_charges_per_period_maximum(lipa):
    idx = _july_minutes()
    p = np.full(len(idx), 1000.0)
    p[(idx.day == 13) & (idx.hour == 15)] = 3000.0  # a peak-period hour on a weekday
    bill = lipa.demand_charges(idx, p)
    t = bill.table.set_index("period")
    assert t.loc["summer_peak", "max_demand_kw"] == 3000.0
    assert t.loc["shoulder", "max_demand_kw"] == 1000.0
    assert "off_peak" not in t.index  # $0/kW periods are not billed
    assert bill.total_usd == pytest.approx(3000 * (26.85 + 1.80) + 1000 * (6.58 + 0.44))


def test_demand_is_the_15_minute_average(lipa):
    idx = _july_minutes()
    p = np.full(len(idx), 1000.0)
    p[np.flatnonzero((idx.day == 13) & (idx.hour == 15) & (idx.minute == 7))] = 6000.0  # one minute
    bill = lipa.demand_charges(idx, p)
    peak = bill.table.set_index("period").loc["summer_peak", "max_demand_kw"]
    assert peak == pytest.approx((14 * 1000 + 6000) / 15)


def test_tick_pricing_groups_per_month_and_period(lipa):
    idx = pd.date_range("2022-06-01", "2022-12-01", freq="15min", inclusive="left")
    tp = lipa.tick_pricing(idx)
    # June-September: summer_peak + shoulder; October-November: shoulder only
    assert len(tp.demand_groups) == 4 * 2 + 2
    assert (tp.demand_group[lipa.period_codes(idx) == lipa.period_names.index("off_peak")] == -1).all()
    assert np.isnan(tp.energy_rate_usd_per_kwh).all()  # Rate 285 energy rates not in the data


def test_lipa_has_no_energy_rates(lipa):
    assert not lipa.has_energy_rates and lipa.has_demand_charges
    with pytest.raises(InputError, match="no energy rate"):
        lipa.energy_rate_usd_per_kwh(dt.datetime(2022, 7, 13, 12))
    assert lipa.price_energy(pd.DatetimeIndex(["2022-07-13 12:00"]), [1.0]).cost_usd is None


# ---------------------------------------------------------------- bad files

def _write(tmp_path, text):
    p = tmp_path / "t.yaml"
    p.write_text(text)
    return p


GOOD = """schema_version: 1
name: t
source: test
default_period: base
periods:
  - name: peak
    energy_usd_per_kwh: 0.2
    windows:
      - {months: [1], days: [weekday], start: "08:00", end: "12:00"}
  - name: base
    energy_usd_per_kwh: 0.1
"""


def test_good_minimal_file(tmp_path):
    t = load_tariff(_write(tmp_path, GOOD))
    assert t.period_of(dt.datetime(2022, 1, 3, 9)) == "peak"


@pytest.mark.parametrize("edit, where, what", [
    (("energy_usd_per_kwh: 0.2", "energy_usd_per_kwh: 0.2\n    colour: red"), "periods[0].colour", "unknown key"),
    (("schema_version: 1", "schema_version: 2"), "schema_version", ""),
    (('end: "12:00"', 'end: "25:00"'), "periods[0].windows[0].end", "clock time"),
    (('end: "12:00"', 'end: "07:00"'), "periods[0].windows[0]", "after start"),
    (("default_period: base", "default_period: night"), "(top level)", "not one of the periods"),
])
def test_bad_tariff_names_file_and_field(tmp_path, edit, where, what):
    p = _write(tmp_path, GOOD.replace(*edit))
    with pytest.raises(InputError) as e:
        load_tariff(p)
    assert str(p) in str(e.value) and where in str(e.value) and what in str(e.value)


def test_overlapping_windows_rejected(tmp_path):
    text = GOOD.replace("    energy_usd_per_kwh: 0.1\n",
                        "    energy_usd_per_kwh: 0.1\n  - name: mid\n    energy_usd_per_kwh: 0.15\n"
                        "    windows:\n      - {months: [1], days: [weekday], start: \"11:00\", end: \"13:00\"}\n")
    with pytest.raises(InputError, match="overlaps period 'peak'"):
        load_tariff(_write(tmp_path, text))


def test_array_of_dates_and_tz_aware_index(coned):
    dates = [dt.date(2022, 7, 13), dt.date(2022, 7, 16), dt.date(2022, 1, 3)]
    codes = coned.period_codes((dates, [9 * 3600.0, 9 * 3600.0, 8 * 3600.0]))
    assert [coned.period_names[c] for c in codes] == ["summer_peak", "off_peak", "winter_peak"]
    idx = pd.DatetimeIndex(["2022-07-13 09:00"]).tz_localize("America/New_York")
    assert coned.period_names[coned.period_codes(idx)[0]] == "summer_peak"  # local wall time
