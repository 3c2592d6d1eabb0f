"""WESS costs and their annualisation (`001_...` Eq. 5.1 and Table 5.7).

The dissertation finances the capital P at interest rate r over q years with compound
interest (Eq. 5.1)::

    A_T = P ((1 + r)^q - 1)                     total interest [USD]
    yearly capital = (P + A_T) / q = P (1 + r)^q / q    [USD/yr]
    annual cost = yearly capital + maintenance (maintenance is not financed)  [USD/yr]

For P = $979,738, r = 2 %, q = 15: A_T = $338,860, yearly capital $87,906, plus maintenance
$28,921 = $116,827 per unit-year (Table 5.7; the table truncates each column to whole dollars,
which ``rounding="floor_usd"`` reproduces).

The sizing model (for network mode) is linear in energy and power capacity, so a MILP can use
its coefficients directly: annual cost = c_E E + c_P P + c_site y (see
:meth:`SizingCostModel.annual_coefficients`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import Field

from netsim.foundation.paths import resolve_data_file
from netsim.foundation.schema import Strict, load_model

Rounding = Literal["none", "floor_usd"]


def compound_interest_usd(principal_usd: float, interest_rate: float, life_years: float) -> float:
    """Total compound interest A_T = P((1+r)^q - 1) [USD] (`001_...` Eq. 5.1)."""
    if interest_rate < 0 or life_years <= 0 or principal_usd < 0:
        raise ValueError("need principal >= 0, interest rate >= 0 and life > 0")
    return principal_usd * ((1.0 + interest_rate) ** life_years - 1.0)


def capital_recovery_factor(interest_rate: float, life_years: float) -> float:
    """Yearly capital per dollar of capital, (1+r)^q / q [1/yr] (Eq. 5.1 spread over q years)."""
    return (1.0 + interest_rate) ** life_years / life_years


@dataclass(frozen=True)
class Annualised:
    """One annualised cost (all [USD] or [USD/yr])."""

    capital_usd: float
    interest_rate: float
    life_years: float
    interest_usd: float
    yearly_capital_usd_per_year: float
    maintenance_usd_per_year: float
    annual_usd_per_year: float
    rounding: Rounding

    def as_dict(self) -> dict[str, float | str]:
        return dict(self.__dict__)


def annualise(capital_usd: float, *, interest_rate: float, life_years: float,
              maintenance_usd_per_year: float = 0.0, rounding: Rounding = "none") -> Annualised:
    """Capital plus compound interest spread over the life, plus maintenance (Table 5.7).

    ``rounding="floor_usd"`` truncates the interest and the yearly capital to whole dollars,
    as Table 5.7 prints them (and Tables 5.10-5.12 then use).
    """
    interest = compound_interest_usd(capital_usd, interest_rate, life_years)
    if rounding == "floor_usd":
        interest = math.floor(interest)
        yearly = math.floor((capital_usd + interest) / life_years)
    elif rounding == "none":
        yearly = (capital_usd + interest) / life_years
    else:
        raise ValueError(f"unknown rounding {rounding!r}")
    return Annualised(capital_usd, interest_rate, life_years, interest, yearly,
                      maintenance_usd_per_year, yearly + maintenance_usd_per_year, rounding)


# ----------------------------------------------------------------------------- data file

class UnitSpec(Strict):
    capital_usd: float = Field(ge=0)
    maintenance_usd_per_year: float = Field(ge=0)


class FinanceSpec(Strict):
    interest_rate: float = Field(ge=0, le=1)
    life_years: float = Field(gt=0, le=100)


class SizingSpec(Strict):
    capital_usd_per_kwh: float = Field(ge=0)
    capital_usd_per_kw: float = Field(ge=0)
    capital_usd_per_site: float = Field(default=0.0, ge=0)
    maintenance_fraction_per_year: float = Field(ge=0, le=1)


class WessCostFile(Strict):
    schema_version: Literal[1]
    unit: UnitSpec
    finance: FinanceSpec
    rounding: Rounding = "none"
    sizing: SizingSpec | None = None


@dataclass(frozen=True)
class SizingCostModel:
    """Capital = c_E E + c_P P + c_site per site; maintenance a fraction of capital per year."""

    capital_usd_per_kwh: float
    capital_usd_per_kw: float
    capital_usd_per_site: float
    maintenance_fraction_per_year: float
    interest_rate: float
    life_years: float

    def capital_usd(self, energy_kwh: float, power_kw: float, sites: float = 1.0) -> float:
        """Capital of a store of ``energy_kwh`` [kWh] and ``power_kw`` [kW] [USD]."""
        return (self.capital_usd_per_kwh * energy_kwh + self.capital_usd_per_kw * power_kw
                + self.capital_usd_per_site * sites)

    def annual_factor(self) -> float:
        """Annual cost per dollar of capital [1/yr]: (1+r)^q/q + maintenance fraction."""
        return capital_recovery_factor(self.interest_rate, self.life_years) \
            + self.maintenance_fraction_per_year

    def annual_coefficients(self) -> tuple[float, float, float]:
        """(USD/yr per kWh, USD/yr per kW, USD/yr per site): linear cost terms for a MILP."""
        f = self.annual_factor()
        return (f * self.capital_usd_per_kwh, f * self.capital_usd_per_kw,
                f * self.capital_usd_per_site)

    def annual_usd(self, energy_kwh: float, power_kw: float, sites: float = 1.0) -> float:
        """Annual cost [USD/yr] of a store (capital with interest over the life + maintenance)."""
        return self.annual_factor() * self.capital_usd(energy_kwh, power_kw, sites)


@dataclass(frozen=True)
class WessCosts:
    """The loaded cost file, with interest rate and life as overridable inputs."""

    spec: WessCostFile
    file: str | None

    def unit_annual(self, interest_rate: float | None = None,
                    life_years: float | None = None) -> Annualised:
        """Annualised cost of one unit (Table 5.7) [USD/yr]."""
        r = self.spec.finance.interest_rate if interest_rate is None else interest_rate
        q = self.spec.finance.life_years if life_years is None else life_years
        return annualise(self.spec.unit.capital_usd, interest_rate=r, life_years=q,
                         maintenance_usd_per_year=self.spec.unit.maintenance_usd_per_year,
                         rounding=self.spec.rounding)

    def sizing(self, interest_rate: float | None = None,
               life_years: float | None = None) -> SizingCostModel:
        s = self.spec.sizing
        if s is None:
            from netsim.foundation.errors import InputError
            raise InputError("no `sizing:` section (per-kWh / per-kW costs)", file=self.file)
        return SizingCostModel(
            s.capital_usd_per_kwh, s.capital_usd_per_kw, s.capital_usd_per_site,
            s.maintenance_fraction_per_year,
            self.spec.finance.interest_rate if interest_rate is None else interest_rate,
            self.spec.finance.life_years if life_years is None else life_years)


def load_wess_costs(path: str | Path = "allen2022_costs") -> WessCosts:
    """Load a WESS cost YAML (a bare name is looked up in ``data/wess/``)."""
    p = resolve_data_file(path, "wess")
    return WessCosts(load_model(p, WessCostFile), str(p))
