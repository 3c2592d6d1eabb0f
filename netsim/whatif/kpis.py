"""The key figures of one simulated run, one flat row for ``scenarios.csv``.

Every figure is the run's own: the trains' and the network's ledgers (``DayResult.summary``),
the substations' per-tick power (``supply_series``), the stop times and the train series.
Energies are summed over the simulated service days (a sweep of the weekday: per weekday).
Each column name carries its unit.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from netsim.foundation.units import J_PER_KWH

#: LIRR counts a train on time up to 5 min 59 s late at its terminal
ON_TIME_S = 359.0
#: a train standing further than this from every station is held at a signal [m]
AT_STATION_M = 30.0
#: the demand interval of the bundled demand tariffs [s]
DEMAND_INTERVAL_S = 900.0

SUM_KEYS = ("trips", "train_km", "traction_energy_kwh", "regenerated_energy_kwh",
            "auxiliary_energy_kwh", "net_energy_kwh", "substation_energy_kwh", "delivered_to_trains_kwh",
            "line_loss_kwh",
            "substation_loss_kwh", "regen_offered_kwh", "regen_reused_by_trains_kwh",
            "regen_to_wess_kwh", "regen_returned_to_substations_kwh", "regen_burnt_kwh", "wess_charge_kwh", "wess_discharge_kwh",
            "wess_loss_kwh")

#: the network's ledger drawn per scenario [kWh]: what went in (the substations, the trains'
#: regeneration taken by the network, the stores' discharge) equals what came out (energy
#: delivered to the trains, line and substation losses, the stores' charge); the
#: regeneration burnt on board is drawn beside them
LEDGER_IN = ("substation_energy_kwh", "regen_reused_by_trains_kwh", "regen_to_wess_kwh",
             "regen_returned_to_substations_kwh", "wess_discharge_kwh")
LEDGER_OUT = ("delivered_to_trains_kwh", "line_loss_kwh", "substation_loss_kwh", "wess_charge_kwh")


def _line_power(day) -> tuple[np.ndarray, np.ndarray]:
    sup = day.supply_series or {}
    p = sup.get("substation_power_w")
    if p is None or not len(p):
        return np.zeros(0), np.zeros(0)
    return np.asarray(sup["time_s"], float), np.asarray(p, float)


def peak_powers_kw(days: dict, tick_s: float) -> dict[str, float | None]:
    """Highest line total (all substations) per tick and per 15-min clock interval, and the
    highest single substation [kW]."""
    tick, interval, single = [], [], []
    for day in days.values():
        t, p = _line_power(day)
        if not len(t):
            continue
        total = p.sum(axis=1)
        tick.append(total.max())
        single.append(p.max())
        k = (t // DEMAND_INTERVAL_S).astype(np.int64)
        uniq, inv = np.unique(k, return_inverse=True)
        energy = np.bincount(inv, weights=total * tick_s)
        interval.append((energy / DEMAND_INTERVAL_S).max())
    f = lambda v: float(max(v)) / 1e3 if v else None  # noqa: E731
    return {"substation_peak_power_kw": f(tick), "substation_peak_15min_kw": f(interval),
            "single_substation_peak_power_kw": f(single)}


def signal_wait_train_s(day, line, tick_s: float) -> float:
    """Train-seconds standing (speed < 0.05 m/s) away from every station: held at signals."""
    ser = day.series or {}
    if not len(ser.get("time_s", [])):
        return float("nan")
    x = np.asarray(ser["chainage_m"], float)
    v = np.asarray(ser["speed_m_per_s"], float)
    st = np.sort(np.array([s.chainage_m for s in line.stations]))
    i = np.clip(np.searchsorted(st, x), 1, len(st) - 1)
    dist = np.minimum(np.abs(x - st[i - 1]), np.abs(x - st[i]))
    return float(np.count_nonzero((v < 0.05) & (dist > AT_STATION_M)) * tick_s)


def punctuality(days: dict) -> dict[str, float | None]:
    """Share of trips on time at their last stop (<= 5:59 late) and the mean arrival delay."""
    finals = [r.get("final_delay_s") for d in days.values() for r in d.trip_rows]
    finals = [f for f in finals if f is not None]
    out = {"on_time_share": float(np.mean(np.asarray(finals) <= ON_TIME_S)) if finals else None}
    delays = [max(r["arrival_delay_s"], 0.0) for d in days.values() for r in d.stop_rows
              if r.get("arrival_delay_s") is not None]
    out["mean_delay_s"] = float(np.mean(delays)) if delays else 0.0
    out["max_delay_s"] = float(max(delays)) if delays else 0.0
    return out


def energy_cost_usd_per_year(days: dict, tariff, tick_s: float, year: int) -> float | None:
    """The supply's energy over ``year`` under the tariff's energy rates [USD/yr]; day types
    that were not simulated count as zero (as ``runner.annualise`` counts them)."""
    from optimise.pricing import system_draw
    if tariff is None or not tariff.has_energy_rates:
        return None
    profiles = {}
    for name in ("weekday", "saturday", "sunday"):
        if name in days:
            t, p = system_draw(days[name], tick_s)
            profiles[name] = (t, p * tick_s / J_PER_KWH)
        else:
            profiles[name] = (np.zeros(1), np.zeros(1))
    return float(tariff.annual_energy_by_period(profiles, year).total_cost_usd)


def run_kpis(res, tariff=None) -> dict[str, Any]:
    """One row of key figures of a ``RunResult`` (see the module docstring)."""
    days = res.days
    tick = res.config.tick_s
    s = [d.summary for d in days.values()]
    row: dict[str, Any] = {"service_days": ";".join(days)}
    for k in SUM_KEYS:
        vals = [x.get(k) for x in s]
        row[k] = float(sum(v for v in vals if v is not None)) if any(v is not None for v in vals) else None
    row["trips"] = int(row["trips"])
    if row.get("substation_energy_kwh") is not None and row["train_km"]:
        row["substation_energy_kwh_per_train_km"] = row["substation_energy_kwh"] / row["train_km"]
    row.update(peak_powers_kw(days, tick))
    off = row.get("regen_offered_kwh")
    row["receptivity"] = (row["regen_reused_by_trains_kwh"] + row["regen_to_wess_kwh"]) / off \
        if off else None
    vmins = [x.get("min_train_voltage_v") for x in s if x.get("min_train_voltage_v") is not None]
    row["min_train_voltage_v"] = float(min(vmins)) if vmins else None
    row["curtailed_traction_train_s"] = float(sum(x.get("network_resteps", 0) for x in s) * tick)
    row.update(punctuality(days))
    row["signal_wait_train_s"] = float(sum(signal_wait_train_s(d, res.line, tick) for d in days.values()))
    row["energy_cost_usd_per_year"] = energy_cost_usd_per_year(days, tariff, tick, res.config.year)
    row["energy_balance_max_error"] = float(max(x.get("energy_check_error", 0.0) for x in s))
    return row
