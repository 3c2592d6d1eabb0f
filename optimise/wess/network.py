"""Network mode: WESS siting and sizing from coupled simulations (issue #6 part 4).

Inputs come from coupled simulations *without* WESS, one per represented service day type:
the substations' power per tick and the regeneration burnt on board (sparse events: time,
chainage, power). The MILP chooses, over candidate sites ``i``:

- ``y_i`` binary (a store at site i), energy ``E_i`` [kWh] and power ``P_i`` [kW] capacities,
  ``E_min y_i <= E_i <= E_max y_i``, ``P_min y_i <= P_i <= P_max y_i``;
- per represented day ``d`` and time step ``k`` (the 1 s ticks summed into steps of
  ``step_s``): charge ``c[r] >= 0`` [kWh] drawn from burnt regeneration row ``r`` = (step,
  zone, site) and discharge ``q[r] >= 0`` [kWh] delivered into a substation's demand, row
  ``r`` = (step, substation, site);
- state of charge ``s[d, i, k]`` [kWh] at the start of each step where site ``i`` can act.

Constraints (energies per step [kWh]; ``dt_h = step_s / 3600``):

- no double counting: ``sum_i c[k, z, i] <= B[k, z]``, the regeneration burnt in zone ``z``
  (``zone_m`` bins of chainage) during step ``k``; each site's share is also bounded by what
  the voltage margin lets it pull from that distance, ``c[k, z, i] <= C[k, z, i]``, with
  ``C = sum_events min(p_e, V_max (V_max - V_charge) / (r L)) * tick`` (a train can lift its
  shoe to ``V_max`` at most; the store clamps its busbar at ``V_charge``; ``r`` [Ohm/m] the
  loop resistance of one track, third rail + return; ``L`` the distance, up to ``reach_m``);
- transfer loss: a site receives ``(1 - lambda) c`` with ``lambda = p r L / V_max^2`` (the
  ``I^2 R`` of the current ``p / V_max`` over ``L``), energy-weighted per row; discharge
  ``q`` into a substation at distance ``L`` costs ``q / (1 - mu)`` at the store's terminals,
  ``mu = P_ref r L / V_nom^2`` with ``P_ref = transfer_power_kw``, up to ``discharge_reach_m``;
- demand: ``(1 + alpha) sum_i q[k, s, i] <= D[k, s]`` (the substation's own output in that
  step); ``alpha`` is the loss credit: a kWh supplied next to the trains also spares the
  conductor and source-resistance (I^2 R) losses of bringing it from the substations. To first
  order the marginal I^2 R loss is twice the average, so the default in the CLI is
  ``alpha = 2 (line loss + substation loss) / substation energy`` of the simulated day without
  WESS (0.44-0.46 for Babylon); the API default is 0 (no credit);
- power: ``sum (1 - lambda) c <= P_i * active_s / 3600`` where ``active_s`` counts the ticks
  of the step in which some burnt event lies within reach of site ``i`` (capture happens only
  then, so a store cannot absorb a 20 s burst at its 60 s-average power), and
  ``sum q / (1 - mu) <= P_i * dt_h``;
- SoC dynamics ``s[next] = s + eta_c * charge - discharge / eta_d``, cyclic over each day
  (the last step feeds the first), window ``soc_min E_i <= s <= soc_max E_i``, and
  ``s + eta_c * charge <= soc_max E_i`` (a step's charge fits above its starting level, so a
  store cannot cycle more than its capacity inside one step). Implemented on the usable
  energy ``s - soc_min E`` so that the floor is a bound and the ceiling is needed only at
  steps with charge (see :func:`define_storage`): a third fewer rows, same optimum;
- demand charges (tariffs that have them): a peak ``D_g`` [kW] per demand group ``g`` =
  (tariff period, set of months with the same day-type/clock structure), ``D_g >=`` the
  average net import of the whole line (all substations, one account: an assumption) over
  every clock demand interval of every represented day that falls in the group;
- budget on the ANNUAL WESS cost (as paper mode): ``sum_i cE E_i + cP P_i + cS y_i <= B``;
- optional: exactly ``n_units`` sites.

Objective (max, [USD/yr]): energy savings ``sum_d sum_k w[d, k] (1 + alpha) sum_r q[r]`` where
``w[d, k]`` is the sum of the energy rate over every 2022 date that day ``d`` represents,
at step ``k`` (a tick after 24:00 is priced on the next date); plus demand savings
``sum_g rate_g n_months_g (D0_g - D_g)`` (the net import falls by ``(1 + alpha) q``); minus the annualised capital + maintenance
(:class:`optimise.costs.SizingCostModel`); minus a tiny 1e-6 USD/kWh on charge so that no
unused regeneration is booked.

Representative days: a simulated day type stands for others with the same timetable (for
Babylon, Saturday stands for Sunday too: the timetables are identical); its weight is the
number of 2022 dates of the types it represents. Monthly demand charges use, for each month
and day type, the first date of that month with that day type (which is enough: the tariff
structure depends only on month, day type and clock time).
"""

from __future__ import annotations

import datetime as dt
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import pyomo.environ as pyo
from pydantic import Field

from netsim.foundation.calendar import dates_of_year, service_day_type
from netsim.foundation.errors import InputError
from netsim.foundation.paths import resolve_data_file
from netsim.foundation.schema import Strict, load_model
from optimise.costs import SizingCostModel
from optimise.tariffs import Tariff, co2_kg
from optimise.wess.pipeline import PipelineRun, SolveOutcome, run_pipeline

J_PER_KWH = 3.6e6


# ----------------------------------------------------------------------------- inputs

@dataclass(frozen=True)
class Candidate:
    """A candidate WESS site with its size bounds."""

    name: str
    chainage_m: float
    max_energy_kwh: float = 100.0
    max_power_kw: float = 6000.0
    min_energy_kwh: float = 0.0
    min_power_kw: float = 0.0


@dataclass(frozen=True)
class StoreSpec:
    """Device parameters shared by every store (as in ``power.config.WessConfig``)."""

    charge_efficiency: float = 0.95
    discharge_efficiency: float = 0.95
    soc_min: float = 0.1
    soc_max: float = 0.9
    charge_threshold_v: float = 860.0
    discharge_threshold_v: float = 780.0


@dataclass(frozen=True)
class TransferModel:
    """How far regeneration and discharge travel, and what the conductors take [SI]."""

    loop_ohm_per_m: float            # third rail + return of one track [Ohm/m]
    max_voltage_v: float = 900.0     # trains burn above this [V]
    charge_threshold_v: float = 860.0
    nominal_voltage_v: float = 820.0 # substation no-load voltage (discharge transfer) [V]
    reach_m: float = 3000.0          # charging reach [m]
    discharge_reach_m: float = 1500.0
    transfer_power_kw: float = 1000.0  # reference power of discharge transfer loss [kW]
    zone_m: float = 100.0            # chainage bins for the no-double-counting constraint [m]

    def charge_cap_w(self, p_w: np.ndarray, dist_m: np.ndarray) -> np.ndarray:
        """Power a store at distance L can pull from a train burning ``p_w`` [W]."""
        dv = self.max_voltage_v - self.charge_threshold_v
        lim = self.max_voltage_v * dv / (self.loop_ohm_per_m * np.maximum(dist_m, 1.0))
        return np.minimum(p_w, lim)

    def charge_loss(self, p_w: np.ndarray, dist_m: np.ndarray) -> np.ndarray:
        """Fraction lost in the conductors, ``p r L / V_max^2``."""
        return np.minimum(p_w * self.loop_ohm_per_m * dist_m / self.max_voltage_v ** 2, 0.5)

    def discharge_loss(self, dist_m: np.ndarray) -> np.ndarray:
        return np.minimum(self.transfer_power_kw * 1e3 * self.loop_ohm_per_m * np.asarray(dist_m)
                          / self.nominal_voltage_v ** 2, 0.5)


@dataclass(frozen=True)
class DaySeries:
    """One simulated service day without WESS (arrays as in ``DayResult.supply_series``)."""

    day_type: str
    represents: tuple[str, ...]           # day types whose dates this day stands for
    tick_s: float
    time_s: np.ndarray                    # tick start [s since midnight]
    substation_power_w: np.ndarray        # ticks x substations [W]
    substation_chainage_m: np.ndarray
    burnt_time_s: np.ndarray
    burnt_chainage_m: np.ndarray
    burnt_w: np.ndarray

    @classmethod
    def from_supply_series(cls, day_type: str, series: Mapping[str, np.ndarray], tick_s: float = 1.0,
                           represents: Sequence[str] | None = None) -> "DaySeries":
        return cls(day_type, tuple(represents or (day_type,)), float(tick_s),
                   np.asarray(series["time_s"], float),
                   np.asarray(series["substation_power_w"], float),
                   np.asarray(series["substation_chainage_m"], float),
                   np.asarray(series["burnt_time_s"], float),
                   np.asarray(series["burnt_chainage_m"], float),
                   np.asarray(series["burnt_w"], float))


def days_represented(represents: Sequence[str], year: int = 2022) -> list[dt.date]:
    return [d for d in dates_of_year(year) if service_day_type(d) in represents]


class _CandidateSpec(Strict):
    name: str = Field(min_length=1)
    chainage_m: float
    max_energy_kwh: float | None = Field(default=None, ge=0)
    max_power_kw: float | None = Field(default=None, ge=0)
    min_energy_kwh: float | None = Field(default=None, ge=0)
    min_power_kw: float | None = Field(default=None, ge=0)


class _Bounds(Strict):
    max_energy_kwh: float = Field(default=100.0, ge=0)
    max_power_kw: float = Field(default=6000.0, ge=0)
    min_energy_kwh: float = Field(default=0.0, ge=0)
    min_power_kw: float = Field(default=0.0, ge=0)


class CandidatesFile(Strict):
    """``schema_version: 1``, ``defaults`` (size bounds), ``sites: [{name, chainage_m, ...}]``."""

    schema_version: Literal[1]
    defaults: _Bounds = _Bounds()
    sites: list[_CandidateSpec] = Field(min_length=1)


def load_candidates(path: str | Path) -> tuple[Candidate, ...]:
    """Candidate sites from a YAML file (a bare name is looked up in ``data/wess/``)."""
    p = resolve_data_file(path, "wess")
    spec = load_model(p, CandidatesFile)
    out = []
    for s in spec.sites:
        kw = {k: (getattr(s, k) if getattr(s, k) is not None else getattr(spec.defaults, k))
              for k in ("max_energy_kwh", "max_power_kw", "min_energy_kwh", "min_power_kw")}
        out.append(Candidate(s.name, s.chainage_m, **kw))
    return tuple(out)


def station_candidates(stations: Sequence[Any], **bounds: float) -> tuple[Candidate, ...]:
    """Every station of a line (objects with ``name`` and ``chainage_m``) as a candidate."""
    return tuple(Candidate(s.name, float(s.chainage_m), **bounds) for s in stations)


# ----------------------------------------------------------------------------- aggregation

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

    # -- burnt regeneration: events -> (step, zone) groups -> rows per site in reach
    bk = _step_index(day.burnt_time_s, t0, step_s)
    burnt_step = np.bincount(bk, weights=day.burnt_w * day.tick_s / J_PER_KWH, minlength=n_steps) \
        if bk.size else np.zeros(n_steps)
    zone = np.floor(day.burnt_chainage_m / transfer.zone_m).astype(np.int64)
    active = np.zeros((len(candidates), n_steps))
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

    # -- discharge rows: (step, substation in reach, site) wherever the substation supplies
    dist = np.abs(x_site[:, None] - day.substation_chainage_m[None, :])   # sites x subs
    d_step, d_sub, d_site, d_loss = [], [], [], []
    for i in range(len(candidates)):
        for s in np.flatnonzero(dist[i] <= transfer.discharge_reach_m):
            ks = np.flatnonzero(demand[:, s] > 1e-9)
            d_step.append(ks)
            d_sub.append(np.full(ks.size, s))
            d_site.append(np.full(ks.size, i))
            d_loss.append(np.full(ks.size, float(transfer.discharge_loss(dist[i, s]))))
    cc = lambda v, dtype=float: np.concatenate(v).astype(dtype) if v else np.zeros(0, dtype)  # noqa: E731
    return DayData(day.day_type, len(days_represented(day.represents, year)), float(step_s), float(t0),
                   n_steps, demand, burnt_step,
                   cat["step"].astype(np.int64), cat["site"].astype(np.int64),
                   cat["group"].astype(np.int64), cat["cap"], cat["loss"],
                   np.asarray(grp_b, float), np.asarray(grp_z, float), active,
                   cc(d_step, np.int64), cc(d_sub, np.int64), cc(d_site, np.int64), cc(d_loss))


# ----------------------------------------------------------------------------- tariffs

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


# ----------------------------------------------------------------------------- the inputs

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


def validate(inp: NetworkInputs) -> None:
    if not inp.candidates:
        raise InputError("no candidate sites", where="--candidates")
    names = [c.name for c in inp.candidates]
    if len(set(names)) != len(names):
        raise InputError("candidate names must be unique", where="--candidates")
    for c in inp.candidates:
        if not (0 <= c.min_energy_kwh <= c.max_energy_kwh and 0 <= c.min_power_kw <= c.max_power_kw):
            raise InputError(f"{c.name}: need 0 <= min <= max for energy and power", where="--candidates")
    st = inp.store
    if not (0 < st.charge_efficiency <= 1 and 0 < st.discharge_efficiency <= 1
            and 0 <= st.soc_min < st.soc_max <= 1):
        raise InputError("store efficiencies must be in (0, 1] and 0 <= soc_min < soc_max <= 1")
    if inp.n_units is not None and not 0 <= inp.n_units <= len(inp.candidates):
        raise InputError(f"must be between 0 and {len(inp.candidates)}", where="--units")
    if inp.budget_usd_per_year is not None and inp.budget_usd_per_year < 0:
        raise InputError("must be >= 0", where="--budget-usd")
    if not inp.days:
        raise InputError("no simulated days")


# ----------------------------------------------------------------------------- model

def define_sizing(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """y_i binary, E_i [kWh], P_i [kW] with E_min y <= E <= E_max y (same for P)."""
    n = len(inp.candidates)
    m.SITES = pyo.RangeSet(0, n - 1)
    m.y = pyo.Var(m.SITES, domain=pyo.Binary)
    m.E = pyo.Var(m.SITES, bounds=lambda m, i: (0, inp.candidates[i].max_energy_kwh))
    m.P = pyo.Var(m.SITES, bounds=lambda m, i: (0, inp.candidates[i].max_power_kw))
    c = inp.candidates
    m.e_hi = pyo.Constraint(m.SITES, rule=lambda m, i: m.E[i] <= c[i].max_energy_kwh * m.y[i])
    m.p_hi = pyo.Constraint(m.SITES, rule=lambda m, i: m.P[i] <= c[i].max_power_kw * m.y[i])
    m.e_lo = pyo.Constraint(m.SITES, rule=lambda m, i: m.E[i] >= c[i].min_energy_kwh * m.y[i])
    m.p_lo = pyo.Constraint(m.SITES, rule=lambda m, i: m.P[i] >= c[i].min_power_kw * m.y[i])


def define_dispatch(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """Charge rows c, discharge rows q, and their no-double-counting / demand limits."""
    ch_idx = [(j, r) for j, d in enumerate(inp.days) for r in range(d.ch_step.size)]
    dis_idx = [(j, r) for j, d in enumerate(inp.days) for r in range(d.dis_step.size)]
    m.CH = pyo.Set(initialize=ch_idx, dimen=2)
    m.DIS = pyo.Set(initialize=dis_idx, dimen=2)
    m.c = pyo.Var(m.CH, bounds=lambda m, j, r: (0, float(inp.days[j].ch_cap_kwh[r])))
    m.q = pyo.Var(m.DIS, domain=pyo.NonNegativeReals)
    # no double counting: the sites share each (step, zone) group of burnt regeneration
    m.burnt_share = pyo.ConstraintList()
    m.demand_share = pyo.ConstraintList()
    for j, d in enumerate(inp.days):
        by_group: dict[int, list[int]] = {}
        for r, g in enumerate(d.ch_group.tolist()):
            by_group.setdefault(g, []).append(r)
        for g, rs in by_group.items():
            if len(rs) > 1 or d.ch_cap_kwh[rs[0]] > d.grp_burnt_kwh[g]:
                m.burnt_share.add(sum(m.c[j, r] for r in rs) <= float(d.grp_burnt_kwh[g]))
        by_ks: dict[tuple[int, int], list[int]] = {}
        for r, (k, s) in enumerate(zip(d.dis_step.tolist(), d.dis_sub.tolist())):
            by_ks.setdefault((k, s), []).append(r)
        f = 1.0 + d.avoided_loss
        for (k, s), rs in by_ks.items():
            m.demand_share.add(f * sum(m.q[j, r] for r in rs) <= float(d.demand_kwh[k, s]))


def _site_steps(d: DayData, i: int) -> tuple[list[int], dict[int, list[int]], dict[int, list[int]]]:
    """Steps where site i can act, and its charge / discharge rows per step."""
    ch: dict[int, list[int]] = {}
    for r in np.flatnonzero(d.ch_site == i).tolist():
        ch.setdefault(int(d.ch_step[r]), []).append(r)
    dis: dict[int, list[int]] = {}
    for r in np.flatnonzero(d.dis_site == i).tolist():
        dis.setdefault(int(d.dis_step[r]), []).append(r)
    return sorted(set(ch) | set(dis)), ch, dis


def define_storage(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """SoC at the start of each step where a site can act; cyclic dynamics; window; power.

    ``s`` is the usable energy above the window's floor, ``SoC - soc_min E`` [kWh], so the
    floor is the variable's bound ``s >= 0``. The ceiling ``s <= (soc_max - soc_min) E`` is
    needed only where energy enters: ``s + eta_c charge <= (soc_max - soc_min) E`` at every
    step with a charge row bounds every later point too (without charge, s only falls), and one
    ceiling per (day, site) covers a store that never charges.
    """
    st = inp.store
    width = st.soc_max - st.soc_min
    soc_idx, plan = [], {}
    for j, d in enumerate(inp.days):
        for i in range(len(inp.candidates)):
            steps, ch, dis = _site_steps(d, i)
            plan[j, i] = (steps, ch, dis)
            soc_idx += [(j, i, n) for n in range(len(steps))]
    m.SOC = pyo.Set(initialize=soc_idx, dimen=3)
    m.s = pyo.Var(m.SOC, domain=pyo.NonNegativeReals)
    m.soc_hi = pyo.ConstraintList()
    m.balance = pyo.ConstraintList()
    m.charge_power = pyo.ConstraintList()
    m.discharge_power = pyo.ConstraintList()
    m.charge_room = pyo.ConstraintList()
    m._plan = plan
    for (j, i), (steps, ch, dis) in plan.items():
        d = inp.days[j]
        dt_h = d.step_s / 3600.0
        if steps and not ch:
            m.soc_hi.add(m.s[j, i, 0] <= width * m.E[i])
        for n, k in enumerate(steps):
            nxt = (n + 1) % len(steps)      # cyclic over the day
            charge = sum((1.0 - float(d.ch_loss[r])) * m.c[j, r] for r in ch.get(k, []))
            out = sum(m.q[j, r] / (1.0 - float(d.dis_loss[r])) for r in dis.get(k, []))
            m.balance.add(m.s[j, i, nxt] == m.s[j, i, n] + st.charge_efficiency * charge
                          - out / st.discharge_efficiency)
            if k in ch:
                m.charge_power.add(charge <= m.P[i] * float(d.active_s[i, k]) / 3600.0)
                # a step's charge must fit above its starting level: no cycling of more than
                # the store's capacity inside one step (charge and discharge in the same step)
                m.charge_room.add(m.s[j, i, n] + st.charge_efficiency * charge <= width * m.E[i])
            if k in dis:
                m.discharge_power.add(out <= m.P[i] * dt_h)


def define_budget(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    cE, cP, cS = inp.costs.annual_coefficients()
    m.annual_cost = pyo.Expression(expr=sum(cE * m.E[i] + cP * m.P[i] + cS * m.y[i] for i in m.SITES))
    if inp.budget_usd_per_year is not None:
        m.budget = pyo.Constraint(expr=m.annual_cost <= inp.budget_usd_per_year)
    if inp.n_units is not None:
        m.units = pyo.Constraint(expr=sum(m.y[i] for i in m.SITES) == inp.n_units)


def _delivered(m, inp, j: int, steps: np.ndarray):
    d = inp.days[j]
    rows = np.flatnonzero(np.isin(d.dis_step, steps))
    return sum(m.q[j, int(r)] for r in rows)


def define_demand_charges(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """A peak per demand group >= the line's net import averaged over each clock interval."""
    G = range(len(inp.demand))
    m.DG = pyo.Set(initialize=list(G))
    m.peak = pyo.Var(m.DG, domain=pyo.NonNegativeReals)
    m.peak_def = pyo.ConstraintList()
    for g, grp in enumerate(inp.demand):
        for j, steps in grp.intervals:
            base = float(inp.days[j].demand_kwh[steps].sum())
            f = 1.0 + inp.days[j].avoided_loss
            m.peak_def.add(m.peak[g] * grp.interval_h >= base - f * _delivered(m, inp, j, steps))


def define_objective(m: pyo.ConcreteModel, inp: NetworkInputs) -> None:
    """Max annual energy + demand savings - annualised WESS cost [USD/yr]."""
    energy = sum(float(inp.days[j].energy_weight[inp.days[j].dis_step[r]] * (1.0 + inp.days[j].avoided_loss))
                 * m.q[j, r] for j, r in m.DIS)
    demand = sum(g.rate_usd_per_kw * len(g.months) * (inp.baseline_peak_kw(g) - m.peak[k])
                 for k, g in enumerate(inp.demand))
    pen = inp.charge_penalty_usd_per_kwh * sum(inp.days[j].n_days * m.c[j, r] for j, r in m.CH)
    m.energy_savings = pyo.Expression(expr=energy)   # energy_weight already sums the dates
    m.demand_savings = pyo.Expression(expr=demand if inp.demand else 0.0)
    # 1e-3 USD/yr per site: an empty site (y = 1, E = P = 0) is never reported as chosen
    idle = 1e-3 * sum(m.y[i] for i in m.SITES)
    m.net_benefit = pyo.Objective(expr=m.energy_savings + m.demand_savings - m.annual_cost - pen - idle,
                                  sense=pyo.maximize)


STEPS = (define_sizing, define_dispatch, define_storage, define_budget, define_demand_charges,
         define_objective)


# ----------------------------------------------------------------------------- results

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


def read_back(m: pyo.ConcreteModel, inp: NetworkInputs, outcome: SolveOutcome) -> NetworkResult:
    """Sizes, dispatch and SoC; checks charge*eta_c - discharge/eta_d = SoC change per step."""
    st = inp.store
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
            steps, ch, dis = m._plan[j, i]
            charge = np.zeros(d.n_steps)
            out = np.zeros(d.n_steps)
            deliv = np.zeros(d.n_steps)
            for k, rs in ch.items():
                charge[k] = sum((1 - d.ch_loss[r]) * cval[j, r] for r in rs)
            for k, rs in dis.items():
                out[k] = sum(qval[j, r] / (1 - d.dis_loss[r]) for r in rs)
                deliv[k] = sum(qval[j, r] for r in rs)
            soc = np.full(d.n_steps + 1, st.soc_min * E)
            if steps:
                s_pts = st.soc_min * E + np.array([float(pyo.value(m.s[j, i, n]))
                                                   for n in range(len(steps))])
                # energy conservation on the read-back: s_next - s = eta_c charge - out / eta_d
                nxt = np.roll(s_pts, -1)
                err = np.abs(nxt - s_pts - (st.charge_efficiency * charge[steps]
                                            - out[steps] / st.discharge_efficiency))
                worst = max(worst, float(err.max()))
                # SoC at every step start (constant between the steps where the site acts)
                idx = np.searchsorted(np.asarray(steps), np.arange(d.n_steps + 1), side="left")
                soc = s_pts[idx % len(steps)]
                soc0[d.day_type] = float(s_pts[0])
            else:
                soc0[d.day_type] = st.soc_min * E
            soc_series[d.day_type][cand.name] = soc
            ch_series[d.day_type][cand.name] = charge
            cap[d.day_type] = float(charge.sum())
            dis_t[d.day_type] = float(out.sum())
            dlv[d.day_type] = float(deliv.sum())
        sites.append(SiteResult(cand.name, cand.chainage_m, E, P, cE * E + cP * P + cS, cap, dis_t, dlv, soc0))
    delivered_day = {d.day_type: float(sum(qval[j, r] for r in range(d.dis_step.size)))
                     for j, d in enumerate(inp.days)}
    saved_day = {d.day_type: (1.0 + d.avoided_loss) * delivered_day[d.day_type] for d in inp.days}
    saved_year = sum(saved_day[d.day_type] * d.n_days for d in inp.days)
    peaks = []
    for g, grp in enumerate(inp.demand):
        peaks.append({"tariff": grp.tariff, "period": grp.period, "months": list(grp.months),
                      "rate_usd_per_kw": grp.rate_usd_per_kw,
                      "baseline_peak_kw": inp.baseline_peak_kw(grp),
                      "peak_kw": float(pyo.value(m.peak[g]))})
    return NetworkResult(
        sites, float(pyo.value(m.energy_savings)), float(pyo.value(m.demand_savings)),
        float(pyo.value(m.annual_cost)),
        float(pyo.value(m.energy_savings) + pyo.value(m.demand_savings) - pyo.value(m.annual_cost)),
        saved_year, saved_day, {d.day_type: float(d.burnt_kwh_per_step.sum()) for d in inp.days},
        worst, delivered_day, {d.day_type: d.avoided_loss for d in inp.days}, soc_series, ch_series, peaks)


@dataclass(frozen=True)
class NetworkRun:
    outcome: SolveOutcome
    result: NetworkResult | None
    build_s: float

    @property
    def status(self) -> str:
        return self.outcome.status


def solve_network(inp: NetworkInputs, *, solver: str | None = None,
                  time_limit_s: float | None = None) -> NetworkRun:
    """validate -> build -> solve -> check termination -> read back (None without a solution)."""
    timer = {"build": 0.0}

    def timed(step):
        def f(m, i):
            a = time.perf_counter()
            step(m, i)
            timer["build"] += time.perf_counter() - a
        f.__name__ = step.__name__
        return f

    run: PipelineRun[NetworkResult] = run_pipeline(
        inp, validate=validate, steps=[timed(s) for s in STEPS], read_back=read_back,
        solver=solver, time_limit_s=time_limit_s, name="wess_network")
    return NetworkRun(run.outcome, run.result, timer["build"])


def infeasibility_hint(inp: NetworkInputs) -> str:
    if inp.n_units is not None and inp.budget_usd_per_year is not None:
        cE, cP, cS = inp.costs.annual_coefficients()
        mins = sorted(cE * c.min_energy_kwh + cP * c.min_power_kw + cS for c in inp.candidates)
        need = sum(mins[:inp.n_units])
        if need > inp.budget_usd_per_year:
            return (f"the {inp.n_units} cheapest forced unit(s) cost at least {need:,.0f} USD/yr, more "
                    f"than the budget of {inp.budget_usd_per_year:,.0f} USD/yr")
    return "check --units, --budget-usd and the candidates' minimum sizes"


# ----------------------------------------------------------------------------- evaluation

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
