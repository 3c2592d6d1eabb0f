"""Paper mode reproduces `001_...` Tables 5.7, 5.9-5.12 (or shows, with numbers, why not)."""

import itertools
import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pyomo.environ as pyo
import pytest

from netsim.cli import run
from netsim.foundation.errors import InputError
from optimise.costs import load_wess_costs
from optimise.tariffs import load_tariff
from optimise.wess import paper as pm
from optimise.wess.pipeline import ModelStatusError, require_solution, solve

TABLE_5_8 = "data/published/allen2022_table5_8.csv"
TRAINS = "data/published/allen2022_table5_5_trains.csv"
PUB = "data/published/allen2022_table5_{}.csv"


def published(n):
    return pd.read_csv(PUB.format(n), comment="#", dtype={"sites": str}, keep_default_na=False)


def sites_of(text):
    return tuple(int(s) for s in text.split(";") if s)


@pytest.fixture(scope="module")
def inp():
    c = load_wess_costs()
    return pm.paper_inputs(pm.load_segment_table(TABLE_5_8), pm.load_trains_per_period(TRAINS),
                           load_tariff("coned_tou_allen2022"), c.unit_annual().annual_usd_per_year)


@pytest.fixture(scope="module")
def sweep(inp):
    return dict(pm.sweep_units(inp))


def closed_form_net(inp, sites, scale=1.0):
    """Independent arithmetic: saving x (sum_p trains_p rate_p) x scale - n x unit cost."""
    saving = {1: 9.2, 2: 165.0, 3: 9.5, 4: 15.1, 5: 92.5, 6: 5.7, 7: 58.6, 8: 2.3, 9: 12.6, 10: 25.9}
    k = 4299 * 0.35 + 8597 * 0.17 + 10286 * 0.013
    return sum(saving[s] for s in sites) * k * scale - len(sites) * 116_827


# ---------------------------------------------------------------- Tables 5.7 and 5.9

def test_inputs_match_table_5_5_and_5_7(inp):
    assert inp.unit_cost_usd_per_year == 116_827
    assert inp.value_usd_per_kwh_saved == pytest.approx(3099.858)
    assert [round(s.saving_kwh, 1) for s in inp.segments] == \
        [9.2, 165.0, 9.5, 15.1, 92.5, 5.7, 58.6, 2.3, 12.6, 25.9]   # Table 5.8 "saving" column


def test_table_5_9_sites_2_5_7(inp):
    r = pm.solve_paper(inp)
    assert r.status == "optimal"
    assert r.result.sites == (2, 5, 7)
    assert r.result.net_benefit_usd_per_year == pytest.approx(629_380, abs=5)
    assert r.outcome.size.binary_variables == 10


# ---------------------------------------------------------------- Table 5.10

def test_table_5_10_each_row_within_5_usd(sweep):
    pub = published(10)
    for row in pub.itertuples():
        r = sweep[row.n_units]
        assert r.status == "optimal"
        total = row.total_benefit_usd_per_year
        if row.n_units == 5:
            total = 1_106_955   # misprinted 1,070,955 (net 522,820 + cost 584,135)
        if row.n_units == 2:
            total = 798_215     # misprinted 797,215 (net 564,560 + cost 233,655)
        assert r.result.wess_cost_usd_per_year == pytest.approx(row.wess_cost_usd_per_year, abs=5), row
        assert r.result.net_benefit_usd_per_year == pytest.approx(
            closed_form_net(None, r.result.sites), abs=0.01)
        # row 10 misses by $5.29: 396.4 kWh x 3,099.858 = 1,228,783.71, printed 1,228,789 (the
        # printed Table 5.8 savings have 0.1 kWh resolution, worth $310 per site; see docs/wess.md)
        tol = 5.3 if row.n_units == 10 else 5
        assert r.result.total_benefit_usd_per_year == pytest.approx(total, abs=tol), row
        assert r.result.net_benefit_usd_per_year == pytest.approx(row.net_benefit_usd_per_year, abs=tol), row


def test_table_5_10_net_rises_to_3_units_then_falls(sweep):
    net = [sweep[n].result.net_benefit_usd_per_year for n in range(1, 11)]
    assert int(np.argmax(net)) + 1 == 3
    assert all(a < b for a, b in zip(net[:2], net[1:3])) and all(a > b for a, b in zip(net[2:], net[3:]))


def test_table_5_10_energy_columns_sound_values(sweep):
    """Our energies follow from Table 5.8 x trains; the printed ones do not (docs/wess.md)."""
    pub = published(10)
    trains = 4299 + 8597 + 10286                     # 23,182: Table 5.5's periods
    for row in pub.itertuples():
        r = sweep[row.n_units].result
        assert r.energy_without_wess_mwh_per_year == pytest.approx(1034.2 * trains / 1000)
        saved = sum(s for i, s in zip(range(1, 11),
                                      [9.2, 165.0, 9.5, 15.1, 92.5, 5.7, 58.6, 2.3, 12.6, 25.9])
                    if i in r.sites)
        assert r.energy_with_wess_mwh_per_year == pytest.approx((1034.2 - saved) * trains / 1000)
        # the printed "without" uses the text's 23,172 trains; the printed "with" (rows 1-9)
        # subtracts the dollar benefit / 1000 from the MWh:
        assert row.energy_without_wess_mwh_per_year == pytest.approx(1034.2 * 23_172 / 1000, abs=0.05)
        if row.n_units < 10:
            assert row.energy_with_wess_mwh_per_year == pytest.approx(
                row.energy_without_wess_mwh_per_year - row.total_benefit_usd_per_year / 1000, abs=0.1)


# ---------------------------------------------------------------- Table 5.11

#: rows of Table 5.11 whose net benefit follows from the model within $25 (the printed Table 5.10
#: already differs by up to $5 at the base rates, and such rounding scales with the rate factor)
T511_REPRODUCED = {20, 40, 120, 140}


def test_table_5_11_rate_increases(inp, record_property):
    pub = published(11)
    gaps = {}
    for row in pub.itertuples():
        scale = 1 + row.rate_increase_pct / 100
        r = pm.solve_paper(replace(inp, tariff_scale=scale))
        ours = r.result.net_benefit_usd_per_year
        assert r.result.sites == sites_of(row.sites), row          # every row's sites agree
        assert ours == pytest.approx(closed_form_net(inp, r.result.sites, scale), abs=1e-6 * ours)
        gaps[row.rate_increase_pct] = (round(ours), row.net_benefit_usd_per_year)
        if row.rate_increase_pct in T511_REPRODUCED:
            assert ours == pytest.approx(row.net_benefit_usd_per_year, abs=25), row
        else:
            # not reproducible from Table 5.8 and the rates: assert our sound value (above),
            # record the printed one beside it
            assert abs(ours - row.net_benefit_usd_per_year) > 25, row
    record_property("table_5_11_ours_vs_published", gaps)
    print("Table 5.11 (ours, published):", gaps)


def test_table_5_11_row_160_matches_a_150_percent_increase(inp):
    """The printed +160 % row (2,183,253) is what the same sites give at +150 %."""
    r = pm.solve_paper(replace(inp, tariff_scale=2.5))
    assert r.result.sites == (2, 4, 5, 7, 10)
    assert r.result.net_benefit_usd_per_year == pytest.approx(2_183_253, abs=25)


# ---------------------------------------------------------------- Table 5.12

def test_table_5_12_budgets(inp):
    for row in published(12).itertuples():
        r = pm.solve_paper(replace(inp, budget_usd_per_year=float(row.budget_usd_per_year)))
        assert r.status == "optimal"
        assert r.result.n_units == row.n_units and r.result.sites == sites_of(row.sites), row
        assert r.result.net_benefit_usd_per_year == pytest.approx(row.net_benefit_usd_per_year, abs=5)
        assert r.result.wess_cost_usd_per_year <= row.budget_usd_per_year


# ---------------------------------------------------------------- model properties

def test_milp_equals_brute_force_on_random_cases(inp):
    rng = np.random.default_rng(3)
    for _ in range(4):
        segs = tuple(replace(s, energy_with_wess_kwh=max(0.0, s.energy_without_wess_kwh
                                                         - rng.uniform(0, 120)))
                     for s in inp.segments)
        case = replace(inp, segments=segs, budget_usd_per_year=float(rng.uniform(0, 8e5)))
        b = case.site_benefits_usd_per_year() - case.unit_cost_usd_per_year
        best = max((sum(b[list(c)]) for n in range(11) for c in itertools.combinations(range(10), n)
                    if n * case.unit_cost_usd_per_year <= case.budget_usd_per_year), default=0.0)
        assert pm.solve_paper(case).result.net_benefit_usd_per_year == pytest.approx(best)


def test_frequency_scale_is_linear_for_fixed_sites(inp):
    base = pm.evaluate(inp, (2, 5, 7))
    for f in (0.5, 1.3):
        r = pm.evaluate(replace(inp, frequency_scale=f), (2, 5, 7))
        assert r.total_benefit_usd_per_year == pytest.approx(f * base.total_benefit_usd_per_year)
        assert r.energy_without_wess_mwh_per_year == pytest.approx(f * base.energy_without_wess_mwh_per_year)
    assert pm.solve_paper(replace(inp, frequency_scale=0.0)).result.sites == ()


def test_co2_avoided_is_085_lb_per_kwh(inp):
    r = pm.evaluate(inp, (2, 5, 7))
    assert r.co2_avoided_lb_per_year == pytest.approx(0.85 * r.energy_saved_kwh_per_year)
    assert r.co2_avoided_kg_per_year == pytest.approx(r.co2_avoided_lb_per_year * 0.45359237)


def test_higher_interest_lowers_net_benefit():
    c = load_wess_costs()
    segs, trains = pm.load_segment_table(TABLE_5_8), pm.load_trains_per_period(TRAINS)
    t = load_tariff("coned_tou_allen2022")
    nets = [pm.solve_paper(pm.paper_inputs(segs, trains, t, c.unit_annual(interest_rate=r)
                                           .annual_usd_per_year)).result.net_benefit_usd_per_year
            for r in (0.02, 0.06, 0.12)]
    assert nets[0] > nets[1] > nets[2]


# ---------------------------------------------------------------- termination is checked

def test_infeasible_forced_units_over_budget(inp):
    case = replace(inp, n_units=3, budget_usd_per_year=200_000.0)
    r = pm.solve_paper(case)
    assert r.status == "infeasible" and r.result is None
    with pytest.raises(ModelStatusError, match="infeasible: 3 forced unit"):
        require_solution(r.outcome, "WESS siting", pm.infeasibility_hint(case))


def test_unbounded_model_reported_as_such():
    m = pyo.ConcreteModel()
    m.y = pyo.Var(domain=pyo.Reals)
    m.o = pyo.Objective(expr=m.y, sense=pyo.maximize)
    out = solve(m)
    assert out.status in ("unbounded", "infeasible_or_unbounded") and out.objective is None
    with pytest.raises(ModelStatusError, match="unbounded"):
        require_solution(out, "toy")


def test_forced_units_out_of_range_is_input_error(inp):
    with pytest.raises(InputError, match="between 0 and the number of candidate sites"):
        pm.solve_paper(replace(inp, n_units=11))


# ---------------------------------------------------------------- table files

@pytest.mark.parametrize("row, where", [
    ("2,St. Albans,Valley Stream,269.0,abc", "line 4, column energy_with_wess_kwh"),
    ("2,St. Albans,Valley Stream,269.0", "line 4"),
    ("1,St. Albans,Valley Stream,269.0,104.0", "line 4, column segment_id"),
    ("2,St. Albans,Valley Stream,-5,104.0", "line 4, column energy_without_wess_kwh"),
])
def test_malformed_table_row(tmp_path, row, where):
    p = tmp_path / "t.csv"
    p.write_text("# comment\nsegment_id,from_station,to_station,energy_without_wess_kwh,"
                 "energy_with_wess_kwh\n1,Jamaica,St. Albans,160.3,151.1\n" + row + "\n")
    with pytest.raises(InputError) as e:
        pm.load_segment_table(p)
    assert str(p) in str(e.value) and where in str(e.value)


def test_missing_column(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("segment_id,from_station,to_station,energy_without_wess_kwh\n1,a,b,1\n")
    with pytest.raises(InputError, match="missing column.*energy_with_wess_kwh"):
        pm.load_segment_table(p)


# ---------------------------------------------------------------- CLI

def test_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "o"
    assert run(["optimise", "wess", "--paper", TABLE_5_8, "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["sites"] == [2, 5, 7]
    assert s["net_benefit_usd_per_year"] == pytest.approx(629_380, abs=5)
    assert s["total_benefit_usd_per_year"] == pytest.approx(979_861, abs=5)
    assert s["wess_cost_usd_per_year"] == 350_481
    for k in ("energy_without_wess_mwh_per_year", "energy_with_wess_mwh_per_year",
              "co2_avoided_kg_per_year", "co2_avoided_lb_per_year"):
        assert s[k] > 0
    assert s["solver"]["status"] == "optimal" and s["solver"]["model_size"]["binary_variables"] == 10
    rows = s["by_number_of_units"]
    assert [r["n_units"] for r in rows] == list(range(1, 11))
    assert rows[8]["net_benefit_usd_per_year"] == pytest.approx(170_210, abs=5)
    assert (out / "net_benefit_vs_units.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv_rows = pd.read_csv(out / "by_number_of_units.csv", dtype={"sites": str})
    assert len(csv_rows) == 10 and csv_rows.loc[2, "sites"] == "2;5;7"
    assert "2, 5, 7" in capsys.readouterr().out


def test_cli_tariff_scale_and_budget(tmp_path):
    out = tmp_path / "o"
    assert run(["optimise", "wess", "--paper", TABLE_5_8, "--tariff-scale", "1.6",
                "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["sites"] == [2, 5, 7, 10]
    assert run(["optimise", "wess", "--paper", TABLE_5_8, "--budget-usd", "300000",
                "--out", str(out)]) == 0
    assert json.loads((out / "summary.json").read_text())["sites"] == [2, 5]


def _one_line_error(capsys):
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


def test_cli_unknown_key_in_tariff_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    text = open("data/tariffs/coned_tou_allen2022.yaml").read()
    bad.write_text(text.replace("currency: USD", "currency: USD\nvat: 0.2"))
    assert run(["optimise", "wess", "--paper", TABLE_5_8, "--tariff", str(bad),
                "--out", str(tmp_path / "o")]) == 2
    err = _one_line_error(capsys)
    assert str(bad) in err and "vat" in err and "unknown key" in err


def test_cli_malformed_table_row_exit_2(tmp_path, capsys):
    bad = tmp_path / "t.csv"
    bad.write_text(open(TABLE_5_8).read().replace("76.0,60.9", "76.0,6O.9"))
    assert run(["optimise", "wess", "--paper", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = _one_line_error(capsys)
    assert str(bad) in err and "line 7, column energy_with_wess_kwh" in err
    assert not (tmp_path / "o" / "summary.json").exists()


def test_cli_infeasible_exit_2(tmp_path, capsys):
    out = tmp_path / "o"
    assert run(["optimise", "wess", "--paper", TABLE_5_8, "--units", "3", "--budget-usd", "200000",
                "--out", str(out)]) == 2
    assert "infeasible" in _one_line_error(capsys)
    assert not (out / "summary.json").exists()


def test_cli_tariff_without_energy_rates_exit_2(tmp_path, capsys):
    assert run(["optimise", "wess", "--paper", TABLE_5_8, "--tariff", "lipa_285_2022",
                "--out", str(tmp_path / "o")]) == 2
    assert "no energy rate" in _one_line_error(capsys)


def test_cli_network_mode_bad_candidates(tmp_path, capsys):
    # network mode exists now (tests/optimise/test_wess_network.py); a bad input fails before simulating
    assert run(["optimise", "wess", "--timetable", "timetables/babylon_2022.csv",
                "--candidates", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "none.yaml" in _one_line_error(capsys)


def test_cli_paper_and_timetable_exclusive(capsys):
    with pytest.raises(SystemExit) as e:
        run(["optimise", "wess", "--paper", TABLE_5_8, "--timetable", "x"])
    assert e.value.code == 2
