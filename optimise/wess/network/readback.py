"""Read-back: sizes, dispatch and SoC of the solved model, with an energy-balance check."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pyomo.environ as pyo

from optimise.tariffs import co2_kg
from optimise.wess.network.aggregation import NetworkInputs
from optimise.wess.pipeline import SolveOutcome


@dataclass
class SiteResult:
    name: str
    chainage_m: float
    energy_kwh: float
    power_kw: float
    annual_cost_usd_per_year: float
    captured_kwh_per_day: dict[str, float]      # at the terminals (after the transfer loss)
    discharged_kwh_per_day: dict[str, float]    # at the terminals
    delivered_kwh_per_day: dict[str, float]     # into substation demand
    soc_start_kwh: dict[str, float]

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class NetworkResult:
    sites: list[SiteResult]
    energy_savings_usd_per_year: float
    demand_savings_usd_per_year: float
    wess_cost_usd_per_year: float
    net_benefit_usd_per_year: float
    energy_saved_kwh_per_year: float
    energy_saved_kwh_per_day: dict[str, float]
    burnt_kwh_per_day: dict[str, float]
    energy_balance_max_error_kwh: float
    delivered_kwh_per_day: dict[str, float]            # WESS energy into substation demand
    avoided_loss: dict[str, float]                     # alpha per day
    soc_series: dict[str, dict[str, np.ndarray]]       # day -> site -> SoC [kWh] per step start
    charge_series: dict[str, dict[str, np.ndarray]]    # day -> site -> charge [kWh] per step
    demand_peaks: list[dict[str, Any]]

    @property
    def site_names(self) -> list[str]:
        return [s.name for s in self.sites]

    def as_dict(self) -> dict[str, Any]:
        return {"sites": [s.as_dict() for s in self.sites],
                "energy_savings_usd_per_year": self.energy_savings_usd_per_year,
                "demand_savings_usd_per_year": self.demand_savings_usd_per_year,
                "total_savings_usd_per_year": self.energy_savings_usd_per_year
                + self.demand_savings_usd_per_year,
                "wess_cost_usd_per_year": self.wess_cost_usd_per_year,
                "net_benefit_usd_per_year": self.net_benefit_usd_per_year,
                "energy_saved_kwh_per_year": self.energy_saved_kwh_per_year,
                "energy_saved_kwh_per_day": self.energy_saved_kwh_per_day,
                "delivered_kwh_per_day": self.delivered_kwh_per_day,
                "loss_credit_alpha": self.avoided_loss,
                "co2_avoided_kg_per_year": co2_kg(self.energy_saved_kwh_per_year),
                "burnt_regeneration_kwh_per_day": self.burnt_kwh_per_day,
                "energy_balance_max_error_kwh": self.energy_balance_max_error_kwh,
                "demand_peaks": self.demand_peaks}


@dataclass
class _SiteDay:
    """One chosen site on one day: its energies per step [kWh] and its SoC [kWh]."""

    charge: np.ndarray      # at the terminals, per step
    out: np.ndarray         # discharged at the terminals, per step
    delivered: np.ndarray   # into substation demand, per step
    soc: np.ndarray         # at every step start (n_steps + 1)
    soc_start: float
    balance_error: float    # max |s_next - s - (eta_c charge - out / eta_d)| [kWh]


def _site_day(m: pyo.ConcreteModel, inp: NetworkInputs, j: int, i: int, E: float,
              cval: dict, qval: dict) -> _SiteDay:
    """Read one site's dispatch on day j back, and check its energy balance step by step."""
    st, d = inp.store, inp.days[j]
    steps, ch, dis = m._plan[j, i]
    charge = np.zeros(d.n_steps)
    out = np.zeros(d.n_steps)
    deliv = np.zeros(d.n_steps)
    for k, rs in ch.items():
        charge[k] = sum((1 - d.ch_loss[r]) * cval[j, r] for r in rs)
    for k, rs in dis.items():
        out[k] = sum(qval[j, r] / (1 - d.dis_loss[r]) for r in rs)
        deliv[k] = sum(qval[j, r] for r in rs)
    if not steps:
        return _SiteDay(charge, out, deliv, np.full(d.n_steps + 1, st.soc_min * E), st.soc_min * E, 0.0)
    s_pts = st.soc_min * E + np.array([float(pyo.value(m.s[j, i, n])) for n in range(len(steps))])
    # energy conservation on the read-back: s_next - s = eta_c charge - out / eta_d
    nxt = np.roll(s_pts, -1)
    err = np.abs(nxt - s_pts - (st.charge_efficiency * charge[steps]
                                - out[steps] / st.discharge_efficiency))
    # SoC at every step start (constant between the steps where the site acts)
    idx = np.searchsorted(np.asarray(steps), np.arange(d.n_steps + 1), side="left")
    return _SiteDay(charge, out, deliv, s_pts[idx % len(steps)], float(s_pts[0]), float(err.max()))


def _demand_peaks(m: pyo.ConcreteModel, inp: NetworkInputs) -> list[dict[str, Any]]:
    return [{"tariff": grp.tariff, "period": grp.period, "months": list(grp.months),
             "rate_usd_per_kw": grp.rate_usd_per_kw, "baseline_peak_kw": inp.baseline_peak_kw(grp),
             "peak_kw": float(pyo.value(m.peak[g]))} for g, grp in enumerate(inp.demand)]


def read_back(m: pyo.ConcreteModel, inp: NetworkInputs, outcome: SolveOutcome) -> NetworkResult:
    """Sizes, dispatch and SoC; checks charge*eta_c - discharge/eta_d = SoC change per step."""
    cval = {key: max(float(pyo.value(v)), 0.0) for key, v in m.c.items()}
    qval = {key: max(float(pyo.value(v)), 0.0) for key, v in m.q.items()}
    cE, cP, cS = inp.costs.annual_coefficients()
    sites: list[SiteResult] = []
    soc_series: dict[str, dict[str, np.ndarray]] = {d.day_type: {} for d in inp.days}
    ch_series: dict[str, dict[str, np.ndarray]] = {d.day_type: {} for d in inp.days}
    worst = 0.0
    for i, cand in enumerate(inp.candidates):
        if pyo.value(m.y[i]) < 0.5:
            continue
        E, P = float(pyo.value(m.E[i])), float(pyo.value(m.P[i]))
        cap, dis_t, dlv, soc0 = {}, {}, {}, {}
        for j, d in enumerate(inp.days):
            sd = _site_day(m, inp, j, i, E, cval, qval)
            worst = max(worst, sd.balance_error)
            soc0[d.day_type] = sd.soc_start
            soc_series[d.day_type][cand.name] = sd.soc
            ch_series[d.day_type][cand.name] = sd.charge
            cap[d.day_type] = float(sd.charge.sum())
            dis_t[d.day_type] = float(sd.out.sum())
            dlv[d.day_type] = float(sd.delivered.sum())
        sites.append(SiteResult(cand.name, cand.chainage_m, E, P, cE * E + cP * P + cS, cap, dis_t, dlv, soc0))
    delivered_day = {d.day_type: float(sum(qval[j, r] for r in range(d.dis_step.size)))
                     for j, d in enumerate(inp.days)}
    saved_day = {d.day_type: (1.0 + d.avoided_loss) * delivered_day[d.day_type] for d in inp.days}
    saved_year = sum(saved_day[d.day_type] * d.n_days for d in inp.days)
    return NetworkResult(
        sites, float(pyo.value(m.energy_savings)), float(pyo.value(m.demand_savings)),
        float(pyo.value(m.annual_cost)),
        float(pyo.value(m.energy_savings) + pyo.value(m.demand_savings) - pyo.value(m.annual_cost)),
        saved_year, saved_day, {d.day_type: float(d.burnt_kwh_per_step.sum()) for d in inp.days},
        worst, delivered_day, {d.day_type: d.avoided_loss for d in inp.days}, soc_series, ch_series,
        _demand_peaks(m, inp))
