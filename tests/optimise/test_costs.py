"""Annualisation of WESS costs (`001_...` Eq. 5.1, Table 5.7) and the sizing cost model."""

import math

import pytest

from netsim.foundation.errors import InputError
from optimise.costs import (annualise, capital_recovery_factor, compound_interest_usd,
                            load_wess_costs)

P, R, Q, M = 979_738.0, 0.02, 15, 28_921.0


def test_eq_5_1_interest_table_5_7():
    a_t = compound_interest_usd(P, R, Q)
    assert a_t == pytest.approx(338_860.35, abs=0.01)
    assert math.floor(a_t) == 338_860            # Table 5.7 "Interest over 15 years"


def test_table_5_7_annual_cost_exact_and_as_printed():
    exact = annualise(P, interest_rate=R, life_years=Q, maintenance_usd_per_year=M)
    assert exact.yearly_capital_usd_per_year == pytest.approx(87_906.56, abs=0.01)
    assert exact.annual_usd_per_year == pytest.approx(116_827.56, abs=0.01)
    printed = annualise(P, interest_rate=R, life_years=Q, maintenance_usd_per_year=M,
                        rounding="floor_usd")
    assert printed.interest_usd == 338_860
    assert printed.yearly_capital_usd_per_year == 87_906
    assert printed.annual_usd_per_year == 116_827   # Table 5.7 "Annual cost"


def test_bundled_cost_file_gives_116827():
    c = load_wess_costs("data/wess/allen2022_costs.yaml")
    assert c.unit_annual().annual_usd_per_year == 116_827
    # interest rate and life are inputs
    zero = c.unit_annual(interest_rate=0.0, life_years=10)
    assert zero.annual_usd_per_year == math.floor(P / 10) + M


def test_higher_interest_costs_more():
    c = load_wess_costs()
    costs = [c.unit_annual(interest_rate=r).annual_usd_per_year for r in (0.0, 0.02, 0.06, 0.12)]
    assert costs == sorted(costs) and costs[0] < costs[-1]


def test_capital_recovery_factor_closed_forms():
    assert capital_recovery_factor(0.0, 20) == pytest.approx(1 / 20)
    assert capital_recovery_factor(R, Q) * P == pytest.approx((P + compound_interest_usd(P, R, Q)) / Q)


def test_sizing_model_is_linear_and_annualised_like_table_5_7():
    s = load_wess_costs().sizing()
    e, p = 50.0, 2000.0
    ce, cp, cs = s.annual_coefficients()
    assert s.annual_usd(e, p) == pytest.approx(ce * e + cp * p + cs)
    f = (1 + s.interest_rate) ** s.life_years / s.life_years + s.maintenance_fraction_per_year
    assert s.annual_usd(0.0, 1.0) == pytest.approx(s.capital_usd_per_kw * f)
    # doubling the store doubles its annual cost (no per-site term in the defaults)
    assert s.annual_usd(2 * e, 2 * p) == pytest.approx(2 * s.annual_usd(e, p))


def test_unknown_key_in_cost_file(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("schema_version: 1\nunit: {capital_usd: 1, maintenance_usd_per_year: 0, colour: red}\n"
                 "finance: {interest_rate: 0.02, life_years: 15}\n")
    with pytest.raises(InputError) as e:
        load_wess_costs(p)
    assert str(p) in str(e.value) and "unit.colour" in str(e.value)


def test_bad_inputs():
    with pytest.raises(ValueError):
        compound_interest_usd(P, -0.01, Q)
    with pytest.raises(ValueError):
        annualise(P, interest_rate=R, life_years=0)
