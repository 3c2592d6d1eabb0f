"""Network-mode inputs: candidate sites (schema, loading), device and transfer parameters,
the simulated days as the orchestration layer passes them in, and input validation."""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, Mapping, Sequence

import numpy as np
from pydantic import Field

from netsim.foundation.calendar import dates_of_year, service_day_type
from netsim.foundation.errors import InputError
from netsim.foundation.paths import resolve_data_file
from netsim.foundation.schema import Strict, load_model

if TYPE_CHECKING:
    from optimise.wess.network.aggregation import NetworkInputs

J_PER_KWH = 3.6e6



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
