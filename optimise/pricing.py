"""Annual energy cost and CO2 of a simulated run under a tariff (issue #6, part 1).

The energy priced is what the supply delivers each tick: with the ideal supply the trains'
net draw (traction + auxiliaries - regeneration, a fully receptive supply; a tick with a net
return is credited at that tick's rate), with the network supply the substations' energy.
Every date of the year runs its service day type (``netsim.foundation.calendar``), and each tick is
priced by its tariff period (:meth:`optimise.tariffs.Tariff.annual_energy_by_period`).

Demand charges (tariffs that have them, e.g. LIPA Rate 285): every demand window of the
bundled tariffs is on weekdays, so each month's demand is that of the simulated weekday
placed on the month's first weekday (a representative-day assumption: all weekdays of a
month run the same timetable, so they have the same peaks). The demand of a clock interval
(the tariff's ``demand.interval_min``, aligned to :00) is calendar-true: the energy drawn in the
interval divided by the interval's length, so the time no train runs counts as zero
(:func:`interval_average_kw`); a tick belongs to the interval it starts in.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

import numpy as np
import pandas as pd

from netsim.foundation.calendar import day_type_counts, service_day_type
from netsim.foundation.errors import InputError
from netsim.foundation.units import J_PER_KWH


def system_draw(day, tick_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(tick start [s since midnight], power drawn from the supply [W]) of one day."""
    sup = day.supply_series or {}
    if "substation_power_w" in sup and len(sup.get("time_s", [])):
        t = np.asarray(sup["time_s"], float)
        p = np.asarray(sup["substation_power_w"], float).sum(axis=1)
        return t, p
    ser = day.series
    if not len(ser.get("time_s", [])):
        raise InputError("pricing needs the per-tick series (do not use --no-series with --tariff)")
    t_end = np.asarray(ser["time_s"], float)
    uniq, inv = np.unique(t_end, return_inverse=True)
    p = np.bincount(inv, weights=np.asarray(ser["power_w"], float))
    return uniq - tick_s, p


def interval_average_kw(t_start_s: np.ndarray, power_w: np.ndarray, tick_s: float,
                        interval_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(interval start [s since midnight], mean power over the whole interval [kW]) for every
    clock interval from midnight to the end of the last tick, idle intervals included (0 kW).

    Mean power = (sum over the interval's ticks of P dt) / interval length: a 2-minute draw of
    1 MW in a 15-minute interval is a demand of 1000 x 120 / 900 = 133.3 kW, not 1000 kW."""
    t = np.asarray(t_start_s, float)
    e = np.asarray(power_w, float) * tick_s                  # [J] per tick
    if t.size == 0:
        return np.zeros(0), np.zeros(0)
    k = np.floor(t / interval_s).astype(np.int64)
    n = int(max(k.max() + 1, np.ceil(86_400 / interval_s)))
    energy = np.bincount(k, weights=e, minlength=n)
    return np.arange(n) * float(interval_s), energy / interval_s / 1000.0


def price_run(days: dict, tariff, tick_s: float, year: int = 2022) -> dict[str, Any]:
    from optimise.tariffs import co2_kg, co2_lb
    missing = [d for d in ("weekday", "saturday", "sunday") if d not in days]
    if missing:
        raise InputError(f"pricing a year needs every service day type; missing {', '.join(missing)}",
                         where="--service")
    draws = {name: system_draw(day, tick_s) for name, day in days.items()}
    profiles = {name: (t, p * tick_s / J_PER_KWH) for name, (t, p) in draws.items()}
    out: dict[str, Any] = {"tariff": tariff.name}
    annual_kwh = None
    if tariff.has_energy_rates:
        bill = tariff.annual_energy_by_period(profiles, year)
        out["energy_by_period"] = bill.as_dict()
        out["energy_cost_usd"] = bill.total_cost_usd
        annual_kwh = bill.total_energy_kwh
    if tariff.has_demand_charges:
        t_tick, p_tick = draws["weekday"]
        t, p_kw = interval_average_kw(t_tick, p_tick, tick_s, tariff.demand_interval_s)
        charges = []
        for month in range(1, 13):
            d = dt.date(year, month, 1)
            while service_day_type(d) != "weekday":
                d += dt.timedelta(days=1)
            times = pd.Timestamp(d) + pd.to_timedelta(t, unit="s")
            # one value per clock interval: the tariff's interval mean is that value itself
            tab = tariff.demand_charges(pd.DatetimeIndex(times), np.maximum(p_kw, 0.0)).table
            tab = tab.assign(month=month)
            charges.append(tab)
        table = pd.concat(charges, ignore_index=True)
        out["demand_charges"] = table.to_dict(orient="records")
        out["demand_cost_usd"] = float(table["charge_usd"].sum()) if len(table) else 0.0
    if annual_kwh is None:
        counts = day_type_counts(year)
        annual_kwh = float(sum(np.sum(profiles[k][1]) * counts[k] for k in profiles))
    out["annual_energy_kwh"] = annual_kwh
    out["co2_lb"] = float(co2_lb(annual_kwh))
    out["co2_kg"] = float(co2_kg(annual_kwh))
    if not tariff.has_energy_rates:
        out["note"] = "the tariff prices no energy (energy_unpriced: true): costs are demand charges only"
    costs = [out.get("energy_cost_usd"), out.get("demand_cost_usd")]
    out["total_cost_usd"] = float(sum(c for c in costs if c is not None)) if any(
        c is not None for c in costs) else None
    return out
