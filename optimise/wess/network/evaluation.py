"""Evaluation outside the MILP: pricing of (re-)simulated demand, the loss credit from a
day's ledger, and the chosen design as a WESS file."""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from optimise.wess.network.aggregation import DayData, NetworkInputs, _step_index
from optimise.wess.network.inputs import J_PER_KWH, StoreSpec
from optimise.wess.network.readback import NetworkResult


def annual_cost_of_demand(inp: NetworkInputs, demand_kwh: Sequence[np.ndarray]) -> dict[str, float]:
    """Annual energy and demand charges [USD/yr] of per-day step x substation demands, priced
    exactly as the MILP prices them (used for the baseline and for re-simulated designs)."""
    energy = sum(float(d.energy_weight @ dk.sum(axis=1)) for d, dk in zip(inp.days, demand_kwh))
    kwh = sum(float(dk.sum()) * d.n_days for d, dk in zip(inp.days, demand_kwh))
    dem = 0.0
    for g in inp.demand:
        peak = max((demand_kwh[j][s].sum() / g.interval_h for j, s in g.intervals), default=0.0)
        dem += g.rate_usd_per_kw * len(g.months) * peak
    return {"energy_kwh_per_year": kwh, "energy_cost_usd_per_year": energy,
            "demand_cost_usd_per_year": dem, "total_cost_usd_per_year": energy + dem}


def step_demand(day: DayData, time_s: np.ndarray, substation_power_w: np.ndarray, tick_s: float) -> np.ndarray:
    """Substation output of a (re-)simulated day summed into ``day``'s steps [kWh]."""
    k = _step_index(np.asarray(time_s, float), day.t0_s, day.step_s)
    n = max(day.n_steps, int(k.max()) + 1 if k.size else 0)
    out = np.zeros((n, substation_power_w.shape[1]))
    np.add.at(out, k, np.clip(substation_power_w, 0, None) * tick_s / J_PER_KWH)
    if n > day.n_steps:   # a re-simulated day that ends later: fold the tail into the last step
        out[day.n_steps - 1] += out[day.n_steps:].sum(axis=0)
        out = out[:day.n_steps]
    return out


def loss_credit_from_ledger(summary: Mapping[str, Any]) -> float:
    """alpha = 2 (line loss + substation loss) / substation energy of a day without WESS: the
    marginal I^2 R loss of supplying from the substations, to first order twice the average."""
    e = float(summary.get("substation_energy_kwh") or 0.0)
    if e <= 0:
        return 0.0
    return 2.0 * (float(summary.get("line_loss_kwh") or 0.0)
                  + float(summary.get("substation_loss_kwh") or 0.0)) / e


def design_wess_yaml(result: NetworkResult, store: StoreSpec, day_type: str | None = None) -> dict[str, Any]:
    """The chosen design as a WESS file (``power.config.WessFile``); the initial SoC is the
    MILP's SoC at the start of ``day_type`` (default: the first represented day)."""
    items = []
    for s in result.sites:
        if s.energy_kwh <= 1e-6 or s.power_kw <= 1e-6:
            continue
        dtp = day_type or next(iter(s.soc_start_kwh))
        frac = s.soc_start_kwh.get(dtp, store.soc_min * s.energy_kwh) / s.energy_kwh
        frac = min(max(frac, store.soc_min), store.soc_max)
        items.append({"name": f"WESS {s.name}", "chainage_m": round(s.chainage_m, 1),
                      "energy_kwh": round(s.energy_kwh, 4), "power_kw": round(s.power_kw, 3),
                      "charge_efficiency": store.charge_efficiency,
                      "discharge_efficiency": store.discharge_efficiency,
                      "soc_min": store.soc_min, "soc_max": store.soc_max,
                      "soc_initial": round(frac, 6),
                      "charge_threshold_v": store.charge_threshold_v,
                      "discharge_threshold_v": store.discharge_threshold_v})
    return {"schema_version": 1, "replace": True, "wess": items}
