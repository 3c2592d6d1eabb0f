"""Paper mode: WESS siting from a table of per-segment energies (`001_...` Sec. 5.3.2).

Inputs: for each segment i the energy of one train without and with a WESS at the segment's
destination station (Table 5.8) [kWh], trains per year in each tariff period (Table 5.5),
the tariff's energy rate per period [USD/kWh] and the annual cost of one unit [USD/yr]
(Table 5.7). The annual benefit of a unit at site i is::

    b_i = (E_without_i - E_with_i) * sum_p (trains_p * frequency_scale) * (rate_p * tariff_scale)

and the MILP (binary x_i per site) is::

    max  sum_i (b_i - c) x_i
    s.t. sum_i c x_i <= budget            (optional; the budget bounds the ANNUAL cost, Table 5.12)
         sum_i x_i    = n                 (optional forced number of units, Table 5.10 / Fig. 5.11)

As in the dissertation, each site's saving is taken as independent of the others (one train
per segment, a store at the segment's end); network mode is the model that removes this
assumption.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyomo.environ as pyo

from netsim.foundation.errors import InputError
from netsim.foundation.paths import resolve_data_file
from netsim.foundation.schema import read_text
from optimise.tariffs import Tariff, co2_kg, co2_lb
from optimise.wess.pipeline import PipelineRun, SolveOutcome, run_pipeline

SEGMENT_COLUMNS = ("segment_id", "from_station", "to_station",
                   "energy_without_wess_kwh", "energy_with_wess_kwh")
TRAIN_COLUMNS = ("tariff_period", "trains_per_year")


# ----------------------------------------------------------------------------- inputs

@dataclass(frozen=True)
class Segment:
    segment_id: int
    from_station: str
    to_station: str
    energy_without_wess_kwh: float   # one train [kWh]
    energy_with_wess_kwh: float      # one train, WESS at to_station [kWh]

    @property
    def saving_kwh(self) -> float:
        return self.energy_without_wess_kwh - self.energy_with_wess_kwh


def _read_csv(path: str | Path, columns: Sequence[str]) -> list[tuple[int, dict[str, str]]]:
    """Rows (with their 1-based file line numbers) of a CSV whose header must be ``columns``.

    Lines starting with ``#`` are comments (sources); blank lines are skipped.
    """
    p = Path(path)
    lines = read_text(p, "CSV").splitlines()
    numbered = [(n, line) for n, line in enumerate(lines, 1)
                if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise InputError("no header row", file=p)
    reader = csv.reader([line for _, line in numbered])
    rows = list(reader)
    header = [h.strip() for h in rows[0]]
    if header != list(columns):
        missing = [c for c in columns if c not in header]
        extra = [c for c in header if c not in columns]
        what = []
        if missing:
            what.append(f"missing column(s) {', '.join(missing)}")
        if extra:
            what.append(f"unknown column(s) {', '.join(extra)}")
        if not what:
            what.append(f"columns must be in the order {', '.join(columns)}")
        raise InputError("; ".join(what), file=p, where=f"line {numbered[0][0]} (header)")
    out = []
    for (n, _), row in zip(numbered[1:], rows[1:]):
        if len(row) != len(columns):
            raise InputError(f"expected {len(columns)} fields, got {len(row)}", file=p,
                             where=f"line {n}")
        out.append((n, {c: v.strip() for c, v in zip(columns, row)}))
    if not out:
        raise InputError("no data rows", file=p)
    return out


def _number(value: str, *, file: Path, line: int, column: str, integer: bool = False,
            minimum: float | None = 0.0) -> float:
    try:
        x = int(value) if integer else float(value)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise InputError(f"expected {kind}, got {value!r}", file=file,
                         where=f"line {line}, column {column}") from None
    if not math.isfinite(x) or (minimum is not None and x < minimum):
        raise InputError(f"expected a finite value >= {minimum:g}, got {value!r}", file=file,
                         where=f"line {line}, column {column}")
    return x


def load_segment_table(path: str | Path) -> tuple[Segment, ...]:
    """Read a Table 5.8-style CSV (see :data:`SEGMENT_COLUMNS`), checked row by row
    (a bare name such as ``allen2022_table5_8`` is looked up in ``data/published/``)."""
    p = resolve_data_file(path, "published")
    segs: list[Segment] = []
    seen: dict[int, int] = {}
    for line, row in _read_csv(p, SEGMENT_COLUMNS):
        sid = int(_number(row["segment_id"], file=p, line=line, column="segment_id",
                          integer=True, minimum=1))
        if sid in seen:
            raise InputError(f"segment_id {sid} repeats line {seen[sid]}", file=p,
                             where=f"line {line}, column segment_id")
        seen[sid] = line
        for col in ("from_station", "to_station"):
            if not row[col]:
                raise InputError("empty station name", file=p, where=f"line {line}, column {col}")
        e0 = _number(row["energy_without_wess_kwh"], file=p, line=line, column="energy_without_wess_kwh")
        e1 = _number(row["energy_with_wess_kwh"], file=p, line=line, column="energy_with_wess_kwh")
        segs.append(Segment(sid, row["from_station"], row["to_station"], e0, e1))
    return tuple(segs)


def load_trains_per_period(path: str | Path) -> dict[str, float]:
    """Read a Table 5.5-style CSV: ``tariff_period,trains_per_year`` (a bare name is looked up
    in ``data/published/``)."""
    p = resolve_data_file(path, "published")
    out: dict[str, float] = {}
    for line, row in _read_csv(p, TRAIN_COLUMNS):
        name = row["tariff_period"]
        if not name:
            raise InputError("empty period name", file=p, where=f"line {line}, column tariff_period")
        if name in out:
            raise InputError(f"period {name!r} repeats", file=p, where=f"line {line}, column tariff_period")
        out[name] = _number(row["trains_per_year"], file=p, line=line, column="trains_per_year")
    return out


@dataclass(frozen=True)
class PaperInputs:
    """Everything the paper-mode MILP needs (all money in USD, energies in kWh)."""

    segments: tuple[Segment, ...]
    trains_per_period: Mapping[str, float]           # trains per year in each tariff period
    rates_usd_per_kwh: Mapping[str, float]           # energy rate of each tariff period
    unit_cost_usd_per_year: float                    # annual cost of one unit (Table 5.7)
    tariff_scale: float = 1.0                        # multiplies every rate (1.6 = +60 %)
    frequency_scale: float = 1.0                     # multiplies every train count
    budget_usd_per_year: float | None = None         # bound on the annual WESS cost
    n_units: int | None = None                       # forced number of units
    source: Mapping[str, str] = field(default_factory=dict)  # file names, for messages

    @property
    def value_usd_per_kwh_saved(self) -> float:
        """Annual value of 1 kWh saved per train [USD/yr per kWh]: sum_p trains_p rate_p (scaled)."""
        return sum(self.trains_per_period[p] * self.frequency_scale
                   * self.rates_usd_per_kwh[p] * self.tariff_scale for p in self.trains_per_period)

    @property
    def trains_per_year(self) -> float:
        return sum(self.trains_per_period.values()) * self.frequency_scale

    def site_benefits_usd_per_year(self) -> np.ndarray:
        """b_i per segment [USD/yr]."""
        k = self.value_usd_per_kwh_saved
        return np.array([s.saving_kwh * k for s in self.segments])


def paper_inputs(segments: Sequence[Segment], trains_per_period: Mapping[str, float],
                 tariff: Tariff, unit_cost_usd_per_year: float, **kw: Any) -> PaperInputs:
    """Match the train table's periods to the tariff's energy rates (clear errors otherwise)."""
    rates: dict[str, float] = {}
    for p in trains_per_period:
        if p not in tariff.period_names:
            raise InputError(f"tariff period {p!r} of the train table is not a period of tariff "
                             f"{tariff.name!r} ({', '.join(tariff.period_names)})", file=tariff.file)
        r = tariff.rate_of(p)
        if r is None:
            raise InputError(f"period {p!r} has no energy rate; paper mode needs energy rates",
                             file=tariff.file)
        rates[p] = r
    unused = [p for p in tariff.period_names if p not in trains_per_period]
    if unused:
        raise InputError(f"the train table has no trains for tariff period(s) {', '.join(unused)}",
                         file=kw.get("source", {}).get("trains"))
    return PaperInputs(tuple(segments), dict(trains_per_period), rates,
                       unit_cost_usd_per_year, **kw)


def validate(inp: PaperInputs) -> None:
    """Input checks that do not need the solver (each a clear InputError)."""
    if not inp.segments:
        raise InputError("no segments", file=inp.source.get("segments"))
    for name, v in (("tariff_scale", inp.tariff_scale), ("frequency_scale", inp.frequency_scale),
                    ("unit_cost_usd_per_year", inp.unit_cost_usd_per_year)):
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"must be a finite number >= 0, got {v}", where=name)
    if inp.budget_usd_per_year is not None and not (inp.budget_usd_per_year >= 0):
        raise InputError(f"must be >= 0, got {inp.budget_usd_per_year}", where="budget_usd_per_year")
    if inp.n_units is not None and not 0 <= inp.n_units <= len(inp.segments):
        raise InputError(f"must be between 0 and the number of candidate sites "
                         f"({len(inp.segments)}), got {inp.n_units}", where="n_units")


# ----------------------------------------------------------------------------- model

def define_site_variables(m: pyo.ConcreteModel, inp: PaperInputs) -> None:
    """x_i = 1 if a unit is installed at the destination station of segment i."""
    m.SITES = pyo.Set(initialize=[s.segment_id for s in inp.segments], ordered=True)
    m.x = pyo.Var(m.SITES, domain=pyo.Binary)
    m.benefit = pyo.Param(m.SITES, initialize=dict(zip(
        m.SITES.ordered_data(), inp.site_benefits_usd_per_year().tolist())))
    m.unit_cost = pyo.Param(initialize=inp.unit_cost_usd_per_year)


def define_budget_constraint(m: pyo.ConcreteModel, inp: PaperInputs) -> None:
    """Annual WESS cost within the budget (Table 5.12 reading of 'budget')."""
    if inp.budget_usd_per_year is not None:
        m.budget = pyo.Constraint(expr=sum(m.unit_cost * m.x[i] for i in m.SITES)
                                  <= inp.budget_usd_per_year)


def define_units_constraint(m: pyo.ConcreteModel, inp: PaperInputs) -> None:
    """Exactly ``n_units`` units (Table 5.10: best design for each number of units)."""
    if inp.n_units is not None:
        m.units = pyo.Constraint(expr=sum(m.x[i] for i in m.SITES) == inp.n_units)


def define_objective(m: pyo.ConcreteModel, inp: PaperInputs) -> None:
    """Maximise the annual net benefit sum_i (b_i - c) x_i [USD/yr]."""
    m.net_benefit = pyo.Objective(expr=sum((m.benefit[i] - m.unit_cost) * m.x[i] for i in m.SITES),
                                  sense=pyo.maximize)


STEPS = (define_site_variables, define_budget_constraint, define_units_constraint, define_objective)


# ----------------------------------------------------------------------------- results

@dataclass(frozen=True)
class PaperResult:
    sites: tuple[int, ...]
    n_units: int
    total_benefit_usd_per_year: float
    wess_cost_usd_per_year: float
    net_benefit_usd_per_year: float
    energy_without_wess_mwh_per_year: float
    energy_with_wess_mwh_per_year: float
    energy_saved_kwh_per_year: float
    co2_avoided_kg_per_year: float
    co2_avoided_lb_per_year: float

    def as_dict(self) -> dict[str, Any]:
        d = dict(self.__dict__)
        d["sites"] = list(self.sites)
        return d


def evaluate(inp: PaperInputs, sites: Sequence[int]) -> PaperResult:
    """Benefit, cost and energies of a given set of sites (no optimisation)."""
    ids = [s.segment_id for s in inp.segments]
    chosen = set(sites)
    unknown = chosen - set(ids)
    if unknown:
        raise ValueError(f"unknown sites {sorted(unknown)}")
    b = inp.site_benefits_usd_per_year()
    sel = np.array([i in chosen for i in ids])
    trains = inp.trains_per_year
    without_kwh = sum(s.energy_without_wess_kwh for s in inp.segments) * trains
    saved_kwh = sum(s.saving_kwh for s, on in zip(inp.segments, sel) if on) * trains
    total = float(b[sel].sum())
    cost = inp.unit_cost_usd_per_year * int(sel.sum())
    return PaperResult(tuple(i for i in ids if i in chosen), int(sel.sum()), total, cost,
                       total - cost, without_kwh / 1000.0, (without_kwh - saved_kwh) / 1000.0,
                       saved_kwh, co2_kg(saved_kwh), co2_lb(saved_kwh))


def read_back(m: pyo.ConcreteModel, inp: PaperInputs, outcome: SolveOutcome) -> PaperResult:
    sites = [i for i in m.SITES if pyo.value(m.x[i]) > 0.5]
    return evaluate(inp, sites)


@dataclass(frozen=True)
class PaperRun:
    outcome: SolveOutcome
    result: PaperResult | None

    @property
    def status(self) -> str:
        return self.outcome.status


def solve_paper(inp: PaperInputs, *, solver: str | None = None) -> PaperRun:
    """validate -> build -> solve -> check -> read back. ``result`` is None without a solution."""
    run: PipelineRun[PaperResult] = run_pipeline(inp, validate=validate, steps=STEPS,
                                                 read_back=read_back, solver=solver,
                                                 name="wess_paper")
    return PaperRun(run.outcome, run.result)


def infeasibility_hint(inp: PaperInputs) -> str:
    """Why the paper model may have no solution, in the user's terms."""
    if inp.n_units is not None and inp.budget_usd_per_year is not None:
        need = inp.n_units * inp.unit_cost_usd_per_year
        if need > inp.budget_usd_per_year:
            return (f"{inp.n_units} forced unit(s) cost {need:,.0f} USD/yr, more than the budget "
                    f"of {inp.budget_usd_per_year:,.0f} USD/yr")
    return "check --units and --budget-usd"


def sweep_units(inp: PaperInputs, max_units: int | None = None, *,
                solver: str | None = None) -> list[tuple[int, PaperRun]]:
    """Best design for each forced number of units 1..max_units (Table 5.10, Fig. 5.11)."""
    top = len(inp.segments) if max_units is None else max_units
    return [(n, solve_paper(replace(inp, n_units=n), solver=solver)) for n in range(1, top + 1)]
