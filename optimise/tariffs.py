"""Electricity tariffs: time-of-use periods, energy rates and demand charges.

A tariff file (YAML, ``schema_version: 1``, unknown keys rejected) lists named periods; each
period has optional energy rate [USD/kWh] and demand rate [USD/kW] and a list of windows
(months, service day types, clock times ``[start, end)``); times matched by no window belong
to ``default_period``. Day types come from :mod:`netsim.foundation.calendar`: "weekday" means
``service_day_type(date) == "weekday"`` (Monday-Friday except the Sunday-service holidays).

Everything is vectorised through a lookup table ``[month, day type, minute of day] -> period``
built once per tariff, so pricing a day of 1 s ticks (86,400 values) is a single gather.

Times are local wall-clock times (naive), as the tariffs are defined; no DST shifts are applied.

API for the simulation and the MILPs (price per tick; demand charges per billing period):

- :func:`load_tariff` -> :class:`Tariff`
- :meth:`Tariff.period_of`, :meth:`Tariff.energy_rate_usd_per_kwh` (one datetime)
- :meth:`Tariff.period_codes`, :meth:`Tariff.tick_pricing` (arrays: period, rate, demand group)
- :meth:`Tariff.price_energy` (energy per period and its cost), :meth:`Tariff.demand_charges`
- :meth:`Tariff.annual_energy_by_period` (day-type profiles x the calendar of a year)
- :func:`co2_lb`, :func:`co2_kg` (0.85 lb CO2 per kWh, `001_...` Sec. 5.3.2.1)
"""

from __future__ import annotations

import datetime as dt
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import pandas as pd
from pydantic import Field, field_validator, model_validator

from netsim.foundation.calendar import DAY_TYPES, major_holidays, service_day_type
from netsim.foundation.errors import InputError
from netsim.foundation.paths import resolve_data_file
from netsim.foundation.schema import Strict, load_model

#: CO2 emitted per kWh of grid electricity [lb/kWh] (US EIA 2021, as cited by `001_...` Sec. 5.3.2.1).
CO2_LB_PER_KWH = 0.85
#: Exact definition of the avoirdupois pound [kg/lb].
KG_PER_LB = 0.45359237

SECONDS_PER_DAY = 86_400
MINUTES_PER_DAY = 1_440
_DAY_CODE = {name: i for i, name in enumerate(DAY_TYPES)}  # weekday 0, saturday 1, sunday 2


def co2_lb(energy_kwh: float | np.ndarray) -> float | np.ndarray:
    """CO2 for an energy [lb]; ``energy_kwh`` [kWh] (a number or an array)."""
    out = np.asarray(energy_kwh, dtype=float) * CO2_LB_PER_KWH
    return float(out) if out.ndim == 0 else out


def co2_kg(energy_kwh: float | np.ndarray) -> float | np.ndarray:
    """CO2 for an energy [kg]; ``energy_kwh`` [kWh]."""
    return co2_lb(energy_kwh) * KG_PER_LB


# ----------------------------------------------------------------------------- schema

def _minutes(text: str, *, allow_24: bool) -> int:
    try:
        hh, mm = text.split(":")
        h, m = int(hh), int(mm)
    except ValueError:
        raise ValueError(f"expected a clock time HH:MM, got {text!r}") from None
    if not (0 <= m < 60) or not (0 <= h < 24 or (allow_24 and h == 24 and m == 0)):
        raise ValueError(f"expected a clock time 00:00-{'24:00' if allow_24 else '23:59'}, got {text!r}")
    return 60 * h + m


class WindowSpec(Strict):
    months: list[int] = Field(min_length=1)
    days: list[Literal["weekday", "saturday", "sunday"]] = Field(min_length=1)
    start: str
    end: str

    @field_validator("months")
    @classmethod
    def _months(cls, v: list[int]) -> list[int]:
        bad = [m for m in v if not 1 <= m <= 12]
        if bad:
            raise ValueError(f"months must be 1-12, got {bad}")
        return v

    @field_validator("start")
    @classmethod
    def _start(cls, v: str) -> str:
        _minutes(v, allow_24=False)
        return v

    @field_validator("end")
    @classmethod
    def _end(cls, v: str) -> str:
        _minutes(v, allow_24=True)
        return v

    @model_validator(mode="after")
    def _order(self) -> "WindowSpec":
        if _minutes(self.end, allow_24=True) <= _minutes(self.start, allow_24=False):
            raise ValueError(f"end {self.end} must be after start {self.start} (split windows that cross midnight)")
        return self


class PeriodSpec(Strict):
    name: str = Field(pattern=r"^[a-z][a-z0-9_]*$")
    energy_usd_per_kwh: float | None = Field(default=None, ge=0)
    demand_usd_per_kw: float | None = Field(default=None, ge=0)
    demand_adjustment_usd_per_kw: float = Field(default=0.0, ge=0)
    windows: list[WindowSpec] = []


class DemandSpec(Strict):
    interval_min: int = Field(gt=0, le=60)
    billing_period: Literal["month"] = "month"

    @field_validator("interval_min")
    @classmethod
    def _divides_hour(cls, v: int) -> int:
        if 60 % v:
            raise ValueError("the demand interval must divide an hour (e.g. 15, 30, 60)")
        return v


class TariffFile(Strict):
    schema_version: Literal[1]
    name: str
    source: str
    currency: Literal["USD"] = "USD"
    # true: the tariff prices no energy (demand charges only, e.g. LIPA Rate 285 as bundled);
    # false (the default): every period must have an energy rate, so no energy goes unpriced
    energy_unpriced: bool = False
    default_period: str
    demand: DemandSpec | None = None
    periods: list[PeriodSpec] = Field(min_length=1, max_length=64)

    @model_validator(mode="after")
    def _consistent(self) -> "TariffFile":
        names = [p.name for p in self.periods]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"period names must be unique, repeated: {dup}")
        if self.default_period not in names:
            raise ValueError(f"default_period {self.default_period!r} is not one of the periods {names}")
        default = self.periods[names.index(self.default_period)]
        if default.windows:
            raise ValueError(f"the default period {self.default_period!r} must have no windows")
        for i, p in enumerate(self.periods):
            if self.energy_unpriced and p.energy_usd_per_kwh is not None:
                raise ValueError(f"periods[{i}].energy_usd_per_kwh: the tariff says energy_unpriced: "
                                 f"true, so no period may have an energy rate")
            if not self.energy_unpriced and p.energy_usd_per_kwh is None:
                raise ValueError(f"periods[{i}].energy_usd_per_kwh: period {p.name!r} has no energy "
                                 "rate; give one, or say energy_unpriced: true for a tariff that "
                                 "prices no energy")
        has_demand = any(p.demand_usd_per_kw is not None for p in self.periods)
        if has_demand and self.demand is None:
            raise ValueError("periods have demand charges, so a `demand:` section (interval_min) is required")
        return self


# ----------------------------------------------------------------------------- bills

@dataclass(frozen=True)
class EnergyBill:
    """Energy per tariff period and its cost."""

    periods: tuple[str, ...]
    energy_kwh: np.ndarray        # per period [kWh]
    cost_usd: np.ndarray | None   # per period [USD]; None if the tariff has no energy rates

    @property
    def total_energy_kwh(self) -> float:
        return float(self.energy_kwh.sum())

    @property
    def total_cost_usd(self) -> float | None:
        return None if self.cost_usd is None else float(self.cost_usd.sum())

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for i, p in enumerate(self.periods):
            out[p] = {"energy_kwh": float(self.energy_kwh[i]),
                      "cost_usd": None if self.cost_usd is None else float(self.cost_usd[i])}
        out["total"] = {"energy_kwh": self.total_energy_kwh, "cost_usd": self.total_cost_usd}
        return out


@dataclass(frozen=True)
class DemandBill:
    """Demand charges: one row per (billing period, tariff period with a demand rate)."""

    table: pd.DataFrame   # billing_period, period, max_demand_kw, rate_usd_per_kw, charge_usd

    @property
    def total_usd(self) -> float:
        return float(self.table["charge_usd"].sum()) if len(self.table) else 0.0


@dataclass(frozen=True)
class TickPricing:
    """What a MILP needs per tick: energy price, and the demand group each tick belongs to.

    Energy cost = sum_t energy_rate_usd_per_kwh[t] * E_t. Demand cost = sum_g rate_g * D_g
    with D_g >= (interval-average power of the ticks of group g); ``demand_group[t]`` is -1
    for ticks in periods without a demand rate. ``demand_interval[t]`` numbers the clock
    demand intervals (ticks with the same number are averaged before the maximum).
    """

    period_code: np.ndarray                 # int8 per tick
    energy_rate_usd_per_kwh: np.ndarray     # float per tick (nan where the tariff has no rate)
    demand_group: np.ndarray                # int per tick (-1: no demand charge)
    demand_interval: np.ndarray             # int per tick
    demand_groups: pd.DataFrame             # group -> billing_period, period, rate_usd_per_kw


# ----------------------------------------------------------------------------- calendar arrays

def _as_calendar(times: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """-> (month 1-12, day code 0/1/2, seconds of day [s], day ordinal) per tick.

    ``times`` is a pandas DatetimeIndex / datetime64 array / sequence of datetimes, or a tuple
    ``(dates, seconds_since_midnight)`` where ``dates`` is one date or an array of dates and
    seconds may exceed 86,400 (a tick after midnight of a service day belongs to the next date).
    """
    if isinstance(times, tuple) and len(times) == 2:
        dates, secs = times
        secs = np.asarray(secs, dtype=float)
        if isinstance(dates, (dt.date, np.datetime64, pd.Timestamp)):
            day0 = np.full(secs.shape, np.datetime64(pd.Timestamp(dates).date(), "D"))
        else:
            day0 = np.asarray(pd.to_datetime(np.asarray(dates)).values.astype("datetime64[D]"))
            day0 = np.broadcast_to(day0, secs.shape)
        if np.any(secs < 0) or not np.all(np.isfinite(secs)):
            raise ValueError("seconds since midnight must be finite and >= 0")
        roll = np.floor(secs / SECONDS_PER_DAY).astype(np.int64)
        days = day0 + roll.astype("timedelta64[D]")
        sod = secs - roll * SECONDS_PER_DAY
    else:
        idx = pd.DatetimeIndex(times)
        if idx.tz is not None:
            idx = idx.tz_localize(None)
        ns = idx.values.astype("datetime64[ns]")
        days = ns.astype("datetime64[D]")
        sod = (ns - days).astype("timedelta64[ns]").astype(np.int64) / 1e9
    days = np.asarray(days, dtype="datetime64[D]")
    ordinal = days.astype(np.int64)  # days since 1970-01-01
    months = (days.astype("datetime64[M]").astype(np.int64) % 12 + 1).astype(np.int8)
    weekday = ((ordinal + 3) % 7).astype(np.int8)  # 1970-01-01 was a Thursday (Mon = 0)
    code = np.where(weekday < 5, 0, np.where(weekday == 5, 1, 2)).astype(np.int8)
    years = np.unique(days.astype("datetime64[Y]").astype(np.int64) + 1970) if days.size else []
    hol = np.array([np.datetime64(d, "D") for y in years for d in major_holidays(int(y))],
                   dtype="datetime64[D]")
    if hol.size:
        code[np.isin(days, hol)] = _DAY_CODE["sunday"]  # holidays run Sunday service
    return months, code, sod, ordinal


def _billing_label(ordinal: np.ndarray) -> np.ndarray:
    """Billing month of each day ordinal as an int ``year * 12 + month - 1``."""
    m = ordinal.astype("datetime64[D]").astype("datetime64[M]").astype(np.int64)
    return m + 1970 * 12


def _month_name(label: int) -> str:
    return f"{label // 12:04d}-{label % 12 + 1:02d}"


# ----------------------------------------------------------------------------- the tariff

@dataclass(frozen=True, eq=False)
class Tariff:
    """A validated tariff with its lookup table. Build with :func:`load_tariff`."""

    spec: TariffFile
    file: str | None
    lut: np.ndarray   # int8 [12, 3, 1440] period code

    # -- description
    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def period_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.spec.periods)

    @property
    def energy_rates_usd_per_kwh(self) -> np.ndarray:
        """Energy rate per period [USD/kWh] (nan where the tariff has none)."""
        return np.array([np.nan if p.energy_usd_per_kwh is None else p.energy_usd_per_kwh
                         for p in self.spec.periods])

    @property
    def demand_rates_usd_per_kw(self) -> np.ndarray:
        """Demand charge per period [USD/kW per billing period] (base + adjustment; 0 if none)."""
        return np.array([0.0 if p.demand_usd_per_kw is None
                         else p.demand_usd_per_kw + p.demand_adjustment_usd_per_kw
                         for p in self.spec.periods])

    @property
    def has_energy_rates(self) -> bool:
        return bool(np.all(np.isfinite(self.energy_rates_usd_per_kwh)))

    @property
    def has_demand_charges(self) -> bool:
        return bool(np.any(self.demand_rates_usd_per_kw > 0))

    @property
    def demand_interval_s(self) -> int | None:
        return None if self.spec.demand is None else 60 * self.spec.demand.interval_min

    def rate_of(self, period: str) -> float | None:
        """Energy rate of a named period [USD/kWh] (None if the tariff has none)."""
        return self.spec.periods[self._index(period)].energy_usd_per_kwh

    def _index(self, period: str) -> int:
        try:
            return self.period_names.index(period)
        except ValueError:
            raise InputError(f"no period {period!r} (periods: {', '.join(self.period_names)})",
                             file=self.file) from None

    # -- one instant
    def period_of(self, when: dt.datetime) -> str:
        """Tariff period name at a local wall-clock datetime."""
        return self.period_names[int(self.period_codes(pd.DatetimeIndex([when]))[0])]

    def energy_rate_usd_per_kwh(self, when: dt.datetime) -> float:
        """Energy rate at a datetime [USD/kWh]; an InputError if the tariff has none there."""
        p = self.period_of(when)
        rate = self.rate_of(p)
        if rate is None:
            raise InputError(f"the tariff has no energy rate for period {p!r}", file=self.file)
        return rate

    # -- arrays
    def period_codes(self, times: Any) -> np.ndarray:
        """Period index (into :attr:`period_names`) per tick; see :func:`_as_calendar` for ``times``."""
        months, code, sod, _ = _as_calendar(times)
        minute = np.minimum((sod // 60).astype(np.int64), MINUTES_PER_DAY - 1)
        return self.lut[months - 1, code, minute]

    def energy_rate_series(self, times: Any) -> np.ndarray:
        """Energy rate per tick [USD/kWh] (nan where the tariff has none)."""
        return self.energy_rates_usd_per_kwh[self.period_codes(times)]

    def price_energy(self, times: Any, energy_kwh: np.ndarray | Sequence[float]) -> EnergyBill:
        """Sum energy per period and price it. ``energy_kwh`` [kWh] per tick (same length)."""
        codes = self.period_codes(times)
        e = np.asarray(energy_kwh, dtype=float)
        if e.shape != codes.shape:
            raise ValueError(f"energy_kwh has shape {e.shape}, times {codes.shape}")
        per = np.bincount(codes, weights=e, minlength=len(self.period_names))
        return self._bill(per)

    def _bill(self, per_period_kwh: np.ndarray) -> EnergyBill:
        rates = self.energy_rates_usd_per_kwh
        if self.has_energy_rates:
            cost = per_period_kwh * rates
        else:
            cost = None
        return EnergyBill(self.period_names, per_period_kwh, cost)

    def annual_energy_by_period(self, profiles: Mapping[str, tuple[np.ndarray, np.ndarray]],
                                year: int = 2022) -> EnergyBill:
        """Annual energy per period from one simulated day per service day type.

        ``profiles[day_type] = (seconds_since_midnight [s], energy_kwh per tick [kWh])`` for
        ``weekday``/``saturday``/``sunday``; every date of ``year`` runs its service day type
        (holidays: Sunday). Ticks at or after 24:00 are priced on the next calendar date.
        Dates whose day type has no profile are an error.
        """
        counts: dict[tuple[str, int, int, int, int], int] = {}
        d = dt.date(year, 1, 1)
        while d.year == year:
            nxt = d + dt.timedelta(days=1)
            key = (service_day_type(d), d.month, _DAY_CODE[service_day_type(d)],
                   nxt.month, _DAY_CODE[service_day_type(nxt)])
            counts[key] = counts.get(key, 0) + 1
            d = nxt
        missing = sorted({k[0] for k in counts} - set(profiles))
        if missing:
            raise ValueError(f"no simulated day for day type(s) {missing}")
        total = np.zeros(len(self.period_names))
        prepared = {}
        for day_type, (secs, e) in profiles.items():
            secs = np.asarray(secs, dtype=float)
            e = np.asarray(e, dtype=float)
            if secs.shape != e.shape:
                raise ValueError(f"{day_type}: seconds {secs.shape} and energy {e.shape} differ")
            if np.any(secs < 0) or np.any(secs >= 2 * SECONDS_PER_DAY):
                raise ValueError(f"{day_type}: seconds since midnight must be in [0, 172800)")
            late = secs >= SECONDS_PER_DAY
            minute = (np.where(late, secs - SECONDS_PER_DAY, secs) // 60).astype(np.int64)
            prepared[day_type] = (late, minute, e)
        for (day_type, m, c, m2, c2), n in counts.items():
            late, minute, e = prepared[day_type]
            codes = np.where(late, self.lut[m2 - 1, c2, minute], self.lut[m - 1, c, minute])
            total += n * np.bincount(codes, weights=e, minlength=len(self.period_names))
        return self._bill(total)

    # -- demand
    def tick_pricing(self, times: Any) -> TickPricing:
        """Per-tick energy price and demand group (for a MILP over time steps)."""
        months, code, sod, ordinal = _as_calendar(times)
        minute = np.minimum((sod // 60).astype(np.int64), MINUTES_PER_DAY - 1)
        pcode = self.lut[months - 1, code, minute]
        rate = self.energy_rates_usd_per_kwh[pcode]
        iv = self.demand_interval_s or SECONDS_PER_DAY
        interval = ordinal * (SECONDS_PER_DAY // iv) + (sod // iv).astype(np.int64)
        drates = self.demand_rates_usd_per_kw
        billing = _billing_label(ordinal)
        charged = drates[pcode] > 0
        keys = billing * 64 + pcode.astype(np.int64)
        uniq, inv = np.unique(keys[charged], return_inverse=True)
        group = np.full(pcode.shape, -1, dtype=np.int64)
        group[charged] = inv
        groups = pd.DataFrame({
            "billing_period": [_month_name(int(k // 64)) for k in uniq],
            "period": [self.period_names[int(k % 64)] for k in uniq],
            "rate_usd_per_kw": [float(drates[int(k % 64)]) for k in uniq],
        })
        return TickPricing(pcode, rate, group, interval, groups)

    def demand_charges(self, times: Any, power_kw: np.ndarray | Sequence[float]) -> DemandBill:
        """Demand charges from a power series ``power_kw`` [kW] (import positive) per tick.

        The ticks of each clock demand interval (``demand.interval_min``) are averaged (assumes
        uniformly spaced ticks); per billing month and charged period the maximum interval
        average, clipped at 0 (no credit for export), is billed at the period's rate.
        """
        p = np.asarray(power_kw, dtype=float)
        tp = self.tick_pricing(times)
        if p.shape != tp.period_code.shape:
            raise ValueError(f"power_kw has shape {p.shape}, times {tp.period_code.shape}")
        cols = ["billing_period", "period", "max_demand_kw", "rate_usd_per_kw", "charge_usd"]
        mask = tp.demand_group >= 0
        if not mask.any():
            return DemandBill(pd.DataFrame(columns=cols))
        df = pd.DataFrame({"g": tp.demand_group[mask], "iv": tp.demand_interval[mask], "p": p[mask]})
        avg = df.groupby(["g", "iv"], sort=False)["p"].mean()
        peak = avg.groupby(level="g").max().clip(lower=0.0)
        table = tp.demand_groups.loc[peak.index].copy()
        table["max_demand_kw"] = peak.values
        table["charge_usd"] = table["max_demand_kw"] * table["rate_usd_per_kw"]
        return DemandBill(table[cols].reset_index(drop=True))


def _build_lut(spec: TariffFile) -> np.ndarray:
    """[month, day code, minute] -> period code; overlapping windows are an error."""
    names = [p.name for p in spec.periods]
    lut = np.full((12, 3, MINUTES_PER_DAY), names.index(spec.default_period), dtype=np.int8)
    owner = np.full(lut.shape, -1, dtype=np.int16)
    for i, period in enumerate(spec.periods):
        for j, w in enumerate(period.windows):
            a, b = _minutes(w.start, allow_24=False), _minutes(w.end, allow_24=True)
            for m in w.months:
                for dname in w.days:
                    c = _DAY_CODE[dname]
                    clash = owner[m - 1, c, a:b]
                    if np.any((clash >= 0) & (clash != i)):
                        other = names[int(clash[clash >= 0][0])]
                        raise InputError(
                            f"window overlaps period {other!r} (month {m}, {dname}, {w.start}-{w.end})",
                            where=f"periods[{i}].windows[{j}]")
                    owner[m - 1, c, a:b] = i
                    lut[m - 1, c, a:b] = i
    return lut


def tariff_from_spec(spec: TariffFile, file: str | Path | None = None) -> Tariff:
    try:
        lut = _build_lut(spec)
    except InputError as e:
        raise InputError(e.detail, file=file, where=e.where) from None
    return Tariff(spec, None if file is None else str(file), lut)


def load_tariff(path: str | Path) -> Tariff:
    """Load and validate a tariff YAML (a bare name is looked up in ``data/tariffs/``)."""
    p = resolve_data_file(path, "tariffs")
    return tariff_from_spec(load_model(p, TariffFile), p)
