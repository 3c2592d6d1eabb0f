"""Aggregation: simulated ticks and burnt-regeneration events -> the MILP's steps and rows,
priced by the tariffs (energy weights per step, demand-charge groups)."""

from __future__ import annotations

import datetime as dt
import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from netsim.foundation.calendar import dates_of_year, service_day_type
from netsim.foundation.errors import InputError
from optimise.costs import SizingCostModel
from optimise.tariffs import Tariff
from optimise.wess.network.inputs import (J_PER_KWH, Candidate, DaySeries, StoreSpec, TransferModel,
                                          days_represented)


@dataclass
class DayData:
    """One represented day, aggregated into steps, with its MILP rows."""

    day_type: str
    n_days: int
    step_s: float
    t0_s: float
    n_steps: int
    demand_kwh: np.ndarray           # steps x substations
    burnt_kwh_per_step: np.ndarray   # steps (all burnt regeneration)
    # charge rows (step, zone, site): available B per (step, zone) group, cap C, loss
    ch_step: np.ndarray
    ch_site: np.ndarray
    ch_group: np.ndarray             # index into grp_burnt_kwh
    ch_cap_kwh: np.ndarray
    ch_loss: np.ndarray
    grp_burnt_kwh: np.ndarray
    grp_zone_m: np.ndarray
    active_s: np.ndarray             # sites x steps: seconds with burnt events in reach
    # discharge rows (step, substation, site)
    dis_step: np.ndarray
    dis_sub: np.ndarray
    dis_site: np.ndarray
    dis_loss: np.ndarray
    energy_weight: np.ndarray = field(default_factory=lambda: np.zeros(0))  # USD/yr per kWh per step
    avoided_loss: float = 0.0        # alpha: substation output avoided per kWh delivered, minus 1


def _step_index(t: np.ndarray, t0: float, step_s: float) -> np.ndarray:
    return np.floor((t - t0) / step_s + 1e-9).astype(np.int64)


def _charge_rows(day: DaySeries, x_site: np.ndarray, transfer: TransferModel, t0: float,
                 step_s: float, n_steps: int) -> tuple[dict[str, np.ndarray], list, list, np.ndarray]:
    """Burnt regeneration: events -> (step, zone) groups -> one row per site in reach.

    Returns the rows (step, site, group, cap [kWh], loss fraction), each group's burnt energy
    [kWh] and zone start [m], and the seconds of each step with a burning train in reach of
    each site (sites x steps)."""
    bk = _step_index(day.burnt_time_s, t0, step_s)
    zone = np.floor(day.burnt_chainage_m / transfer.zone_m).astype(np.int64)
    active = np.zeros((x_site.size, n_steps))
    rows: dict[str, list] = {"step": [], "site": [], "group": [], "cap": [], "loss": []}
    grp_b: list[float] = []
    grp_z: list[float] = []
    if bk.size:
        key = bk * (10 ** 7) + zone
        uk, inv = np.unique(key, return_inverse=True)
        grp_b = np.bincount(inv, weights=day.burnt_w * day.tick_s / J_PER_KWH).tolist()
        grp_z = ((uk % (10 ** 7)) * transfer.zone_m).tolist()
        for i, xs in enumerate(x_site):
            dist = np.abs(day.burnt_chainage_m - xs)
            ok = dist <= transfer.reach_m
            if not ok.any():
                continue
            cap_w = transfer.charge_cap_w(day.burnt_w[ok], dist[ok])
            loss = transfer.charge_loss(cap_w, dist[ok])
            cap = cap_w * day.tick_s / J_PER_KWH
            g = inv[ok]
            capg = np.bincount(g, weights=cap, minlength=uk.size)
            lossg = np.bincount(g, weights=cap * loss, minlength=uk.size)
            sel = np.flatnonzero(capg > 1e-9)
            rows["step"].append(uk[sel] // (10 ** 7))
            rows["site"].append(np.full(sel.size, i))
            rows["group"].append(sel)
            rows["cap"].append(capg[sel])
            rows["loss"].append(lossg[sel] / capg[sel])
            # seconds of each step with a burning train in reach (distinct ticks)
            ticks = np.unique(day.burnt_time_s[ok])
            np.add.at(active[i], _step_index(ticks, t0, step_s), day.tick_s)
    cat = {n: (np.concatenate(v) if v else np.zeros(0)) for n, v in rows.items()}
    return cat, grp_b, grp_z, active


def _discharge_rows(day: DaySeries, x_site: np.ndarray, transfer: TransferModel,
                    demand: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discharge rows (step, substation in reach, site, loss fraction) wherever the substation
    supplies."""
    dist = np.abs(x_site[:, None] - day.substation_chainage_m[None, :])   # sites x subs
    d_step, d_sub, d_site, d_loss = [], [], [], []
    for i in range(x_site.size):
        for s in np.flatnonzero(dist[i] <= transfer.discharge_reach_m):
            ks = np.flatnonzero(demand[:, s] > 1e-9)
            d_step.append(ks)
            d_sub.append(np.full(ks.size, s))
            d_site.append(np.full(ks.size, i))
            d_loss.append(np.full(ks.size, float(transfer.discharge_loss(dist[i, s]))))
    cc = lambda v, dtype=float: np.concatenate(v).astype(dtype) if v else np.zeros(0, dtype)  # noqa: E731
    return cc(d_step, np.int64), cc(d_sub, np.int64), cc(d_site, np.int64), cc(d_loss)


def aggregate_day(day: DaySeries, candidates: Sequence[Candidate], transfer: TransferModel,
                  step_s: float, year: int = 2022) -> DayData:
    """Sum ticks into clock-aligned steps and build the charge/discharge rows of one day."""
    if not step_s > 0 or step_s < day.tick_s:
        raise InputError(f"the step ({step_s} s) must be at least one tick ({day.tick_s} s)",
                         where="--step-s")
    t = day.time_s
    if t.size == 0:
        raise InputError(f"{day.day_type}: the simulated day has no ticks")
    t0 = math.floor(t[0] / step_s) * step_s
    n_steps = int(_step_index(np.array([t[-1]]), t0, step_s)[0]) + 1
    k = _step_index(t, t0, step_s)
    nsub = day.substation_power_w.shape[1]
    demand = np.zeros((n_steps, nsub))
    np.add.at(demand, k, np.clip(day.substation_power_w, 0.0, None) * day.tick_s / J_PER_KWH)
    x_site = np.array([c.chainage_m for c in candidates], float)
    bk = _step_index(day.burnt_time_s, t0, step_s)
    burnt_step = np.bincount(bk, weights=day.burnt_w * day.tick_s / J_PER_KWH, minlength=n_steps) \
        if bk.size else np.zeros(n_steps)
    cat, grp_b, grp_z, active = _charge_rows(day, x_site, transfer, t0, step_s, n_steps)
    dis = _discharge_rows(day, x_site, transfer, demand)
    return DayData(day.day_type, len(days_represented(day.represents, year)), float(step_s), float(t0),
                   n_steps, demand, burnt_step,
                   cat["step"].astype(np.int64), cat["site"].astype(np.int64),
                   cat["group"].astype(np.int64), cat["cap"], cat["loss"],
                   np.asarray(grp_b, float), np.asarray(grp_z, float), active, *dis)


def energy_weights(tariffs: Sequence[Tariff], day: DayData, represents: Sequence[str],
                   year: int = 2022) -> np.ndarray:
    """USD/yr per kWh drawn in each step of ``day``: the rate summed over every date it stands
    for (step midpoint; a step after 24:00 is priced on the next date)."""
    mid = day.t0_s + (np.arange(day.n_steps) + 0.5) * day.step_s
    w = np.zeros(day.n_steps)
    dates = days_represented(represents, year)
    for tar in tariffs:
        if not tar.has_energy_rates:
            continue
        # the rate depends only on (month, day type) of the date and of the next date
        groups: dict[tuple, int] = {}
        rep: dict[tuple, dt.date] = {}
        for d in dates:
            n = d + dt.timedelta(days=1)
            key = (d.month, service_day_type(d), n.month, service_day_type(n))
            groups[key] = groups.get(key, 0) + 1
            rep.setdefault(key, d)
        for key, count in groups.items():
            w += count * tar.energy_rate_series((rep[key], mid))
    return w


@dataclass
class DemandGroup:
    """A demand-charge variable: one tariff period over months sharing a structure."""

    tariff: str
    period: str
    months: tuple[int, ...]
    rate_usd_per_kw: float               # per month
    intervals: list[tuple[int, np.ndarray]]  # (day index, steps of one clock interval)
    interval_h: float


def demand_groups(tariffs: Sequence[Tariff], days: Sequence[DayData], represents: Sequence[Sequence[str]],
                  year: int = 2022) -> list[DemandGroup]:
    """The demand-charge groups of every tariff that has demand charges."""
    out: list[DemandGroup] = []
    for tar in tariffs:
        if not tar.has_demand_charges:
            continue
        iv = tar.demand_interval_s
        for day in days:
            if iv % day.step_s:
                raise InputError(f"the step ({day.step_s:g} s) must divide the tariff's demand "
                                 f"interval ({iv} s)", where="--step-s", file=tar.file)
        rates = tar.demand_rates_usd_per_kw
        sig: dict[tuple, list] = {}
        for m in range(1, 13):
            per_period: dict[int, list] = {}
            for j, (day, rep) in enumerate(zip(days, represents)):
                first = next((d for d in dates_of_year(year) if d.month == m
                              and service_day_type(d) in rep), None)
                if first is None:
                    continue
                mid = day.t0_s + (np.arange(day.n_steps) + 0.5) * day.step_s
                code = tar.period_codes((first, mid))
                ivl = np.floor((day.t0_s + np.arange(day.n_steps) * day.step_s) / iv).astype(np.int64)
                for p in np.unique(code):
                    if rates[p] <= 0:
                        continue
                    sel = np.flatnonzero(code == p)
                    for u in np.unique(ivl[sel]):
                        per_period.setdefault(int(p), []).append((j, sel[ivl[sel] == u]))
            for p, ivs in per_period.items():
                key = (int(p), tuple((j, tuple(s.tolist())) for j, s in ivs))
                sig.setdefault(key, [p, ivs, []])[2].append(m)
        for (p, _), (_, ivs, months) in sig.items():
            out.append(DemandGroup(tar.name, tar.period_names[p], tuple(months), float(rates[p]),
                                   ivs, iv / 3600.0))
    return out



@dataclass
class NetworkInputs:
    candidates: tuple[Candidate, ...]
    days: list[DayData]
    store: StoreSpec
    costs: SizingCostModel
    demand: list[DemandGroup]
    budget_usd_per_year: float | None = None
    n_units: int | None = None
    charge_penalty_usd_per_kwh: float = 1e-6

    def baseline_peak_kw(self, g: DemandGroup) -> float:
        return max((self.days[j].demand_kwh[s].sum() / g.interval_h for j, s in g.intervals), default=0.0)


def network_inputs(days: Sequence[DaySeries], candidates: Sequence[Candidate], tariffs: Sequence[Tariff],
                   costs: SizingCostModel, transfer: TransferModel, *, store: StoreSpec = StoreSpec(),
                   step_s: float = 60.0, budget_usd_per_year: float | None = None,
                   n_units: int | None = None, year: int = 2022,
                   avoided_loss: float | Mapping[str, float] = 0.0) -> NetworkInputs:
    """Aggregate the simulated days and price their steps (everything the MILP needs).

    ``avoided_loss`` (alpha, per day type or one number): each kWh a store delivers spares
    ``1 + alpha`` kWh of substation output (see the module docstring)."""
    data = [aggregate_day(d, candidates, transfer, step_s, year) for d in days]
    for dd, d in zip(data, days):
        dd.energy_weight = energy_weights(tariffs, dd, d.represents, year)
        a = avoided_loss if isinstance(avoided_loss, (int, float)) else avoided_loss.get(d.day_type, 0.0)
        if not (0.0 <= a < 10.0):
            raise InputError(f"the loss credit must be in [0, 10), got {a}", where="--loss-credit")
        dd.avoided_loss = float(a)
    groups = demand_groups(tariffs, data, [d.represents for d in days], year)
    return NetworkInputs(tuple(candidates), data, store, costs, groups, budget_usd_per_year, n_units)
