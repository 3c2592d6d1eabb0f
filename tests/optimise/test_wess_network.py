"""Network mode (issue #6 part 4) on small synthetic days: no full-day simulation here.

A synthetic weekday: trains burn regeneration at given places and times; substations supply
given demand. The answers are checked by hand (energies in kWh, 1 s ticks).
"""

from __future__ import annotations

import numpy as np
import pyomo.environ as pyo
import pytest

from netsim.foundation.errors import InputError
from optimise.costs import SizingCostModel
from optimise.tariffs import load_tariff
from optimise.wess import network as nw
from optimise.wess.pipeline import ModelStatusError, require_solution, solve

R_LOOP = (0.014 + 0.0075) / 1e3          # Babylon third rail + return [Ohm/m]
TRANSFER = nw.TransferModel(loop_ohm_per_m=R_LOOP)
CHEAP = SizingCostModel(capital_usd_per_kwh=10.0, capital_usd_per_kw=1.0, capital_usd_per_site=100.0,
                        maintenance_fraction_per_year=0.0, interest_rate=0.0, life_years=1.0)
CONED = load_tariff("coned_tou_allen2022")
T0 = 10 * 3600.0                          # 10:00, weekday peak of the Con Ed tariff


def synthetic_day(burns, demand, *, subs=(0.0, 10_000.0), span_s=3600, day_type="weekday",
                  represents=None) -> nw.DaySeries:
    """``burns``: (start offset [s], duration [s], chainage [m], power [W]);
    ``demand``: (start offset [s], duration [s], substation index, power [W])."""
    t = T0 + np.arange(span_s, dtype=float)
    sub = np.zeros((span_s, len(subs)))
    for a, n, s, p in demand:
        sub[a:a + n, s] += p
    bt, bx, bw = [], [], []
    for a, n, x, p in burns:
        bt += list(T0 + np.arange(a, a + n, dtype=float))
        bx += [x] * n
        bw += [p] * n
    return nw.DaySeries(day_type, tuple(represents or (day_type,)), 1.0, t, sub, np.asarray(subs, float),
                        np.asarray(bt), np.asarray(bx), np.asarray(bw))


def two_station_inputs(**kw) -> nw.NetworkInputs:
    """Station A (0 m) sees a train burn 2 MW for 60 s every 10 min; B (10 km) never does."""
    burns = [(600 * n, 60, 150.0, 2.0e6) for n in range(6)]
    demand = [(600 * n + 120, 300, s, 1.0e6) for n in range(6) for s in (0, 1)]
    day = synthetic_day(burns, demand)
    cands = (nw.Candidate("A", 0.0), nw.Candidate("B", 10_000.0))
    return nw.network_inputs([day], cands, [CONED], kw.pop("costs", CHEAP), TRANSFER, step_s=60.0, **kw)


def test_picks_the_station_where_regeneration_is_burnt():
    inp = two_station_inputs()
    run = nw.solve_network(inp)
    assert run.status == "optimal"
    res = run.result
    assert res.site_names == ["A"]
    a = res.sites[0]
    # hand check: 6 bursts x 2 MW x 60 s = 200 kWh burnt 150 m from A; loss p r L / V^2
    loss = 2.0e6 * R_LOOP * 150.0 / 900.0 ** 2
    assert loss == pytest.approx(0.00796, abs=1e-5)
    assert a.captured_kwh_per_day["weekday"] == pytest.approx(200.0 * (1 - loss), rel=1e-6)
    # everything captured is delivered (substation A at 0 m: no transfer loss), after eta_c eta_d
    assert a.delivered_kwh_per_day["weekday"] == pytest.approx(200.0 * (1 - loss) * 0.95 * 0.95, rel=1e-6)
    # sizes: one burst at a time, 2 MW * (1 - loss) at the terminals, 33.3 kWh / 0.8 SoC window
    assert a.power_kw == pytest.approx(2000.0 * (1 - loss), rel=1e-4)
    assert a.energy_kwh == pytest.approx(200.0 / 6 * (1 - loss) * 0.95 / 0.8, rel=1e-4)
    # the delivered energy is priced at the summer/winter weekday peak rates over 256 weekdays
    assert res.energy_savings_usd_per_year == pytest.approx(
        a.delivered_kwh_per_day["weekday"] * inp.days[0].n_days
        * np.mean(inp.days[0].energy_weight[inp.days[0].dis_step]) / inp.days[0].n_days, rel=0.02)


def test_nothing_pays_at_the_default_costs():
    from optimise.costs import load_wess_costs
    inp = two_station_inputs(costs=load_wess_costs().sizing())
    run = nw.solve_network(inp)
    assert run.status == "optimal" and run.result.site_names == []
    assert run.result.net_benefit_usd_per_year == pytest.approx(0.0, abs=1e-6)


def test_one_burnt_event_is_not_counted_twice():
    """Two sites 400 m apart and a train burning midway: together they take at most what it burns."""
    burns = [(0, 60, 200.0, 3.0e6)]
    demand = [(120, 600, 0, 2.0e6)]
    day = synthetic_day(burns, demand, subs=(200.0,))
    free = SizingCostModel(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    cands = (nw.Candidate("W", 0.0), nw.Candidate("E", 400.0))
    inp = nw.network_inputs([day], cands, [CONED], free, TRANSFER, step_s=60.0)
    d = inp.days[0]
    # each site alone could pull the whole burst (its cap is the full 50 kWh)...
    for i in (0, 1):
        assert d.ch_cap_kwh[d.ch_site == i].sum() == pytest.approx(50.0)
    res = nw.solve_network(inp).result
    raw = sum(s.captured_kwh_per_day["weekday"] for s in res.sites)
    # ...but both together never take more than the 50 kWh burnt (minus the transfer loss)
    loss = 3.0e6 * R_LOOP * 200.0 / 900.0 ** 2
    assert raw == pytest.approx(50.0 * (1 - loss), rel=1e-6)
    assert raw <= 50.0


def test_energy_conservation_on_the_read_back():
    inp = two_station_inputs()
    res = nw.solve_network(inp).result
    assert res.energy_balance_max_error_kwh < 1e-6
    st = inp.store
    for s in res.sites:
        soc = res.soc_series["weekday"][s.name]
        ch = res.charge_series["weekday"][s.name]
        # over the (cyclic) day: eta_c * charge - discharge / eta_d = SoC change = 0
        net = st.charge_efficiency * ch.sum() - s.discharged_kwh_per_day["weekday"] / st.discharge_efficiency
        assert net == pytest.approx(soc[-1] - soc[0], abs=1e-6)
        assert soc.min() >= st.soc_min * s.energy_kwh - 1e-6
        assert soc.max() <= st.soc_max * s.energy_kwh + 1e-6


def test_power_limit_uses_the_seconds_of_burning_not_the_step():
    """A 20 s burst of 3 MW in a 60 s step: a 1 MW store captures 1 MW x 20 s, not 3 MW x 20 s."""
    burns = [(0, 20, 0.0, 3.0e6)]
    day = synthetic_day(burns, [(60, 600, 0, 2.0e6)], subs=(0.0,))
    cands = (nw.Candidate("A", 0.0, max_power_kw=1000.0),)
    free = SizingCostModel(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    inp = nw.network_inputs([day], cands, [CONED], free, TRANSFER, step_s=60.0)
    assert inp.days[0].active_s[0].sum() == 20.0
    a = nw.solve_network(inp).result.sites[0]
    assert a.captured_kwh_per_day["weekday"] == pytest.approx(1000.0 * 20 / 3600, rel=1e-6)


def test_reach_and_voltage_margin_cap():
    p = np.array([5e6, 5e6, 5e6])
    L = np.array([100.0, 1000.0, 3000.0])
    cap = TRANSFER.charge_cap_w(p, L)
    # V_max (V_max - V_charge) / (r L) = 900 * 40 / (2.15e-5 L)
    assert cap[0] == pytest.approx(5e6)
    assert cap[1] == pytest.approx(900 * 40 / (R_LOOP * 1000.0))
    assert cap[2] == pytest.approx(900 * 40 / (R_LOOP * 3000.0))
    # at the cap the loss is the voltage margin over the train voltage: 40 / 900
    assert TRANSFER.charge_loss(cap[1:2], L[1:2])[0] == pytest.approx(40 / 900)
    # a burn beyond the reach gives no charge row
    day = synthetic_day([(0, 10, 5000.0, 1e6)], [(20, 100, 0, 1e6)], subs=(0.0,))
    d = nw.aggregate_day(day, (nw.Candidate("A", 0.0),), TRANSFER, 60.0)
    assert d.ch_step.size == 0 and d.burnt_kwh_per_step.sum() == pytest.approx(10e6 / 3.6e6)


def test_infeasible_is_reported_as_such():
    """Two forced units of at least 1 MW at 1 USD/yr per kW cannot fit a 1,000 USD/yr budget."""
    inp = two_station_inputs(n_units=2, budget_usd_per_year=1000.0)
    inp.candidates = tuple(nw.Candidate(c.name, c.chainage_m, min_power_kw=1000.0) for c in inp.candidates)
    run = nw.solve_network(inp)
    assert run.status in ("infeasible", "infeasible_or_unbounded")
    assert run.result is None
    with pytest.raises(ModelStatusError, match="infeasible"):
        require_solution(run.outcome, "WESS network", nw.infeasibility_hint(inp))
    assert "more than the budget" in nw.infeasibility_hint(inp)


def test_unbounded_is_reported_as_such():
    """The pipeline's classifier on a model whose objective has no bound."""
    m = pyo.ConcreteModel()
    m.x = pyo.Var(domain=pyo.NonNegativeReals)
    m.obj = pyo.Objective(expr=m.x, sense=pyo.maximize)
    out = solve(m)
    assert out.status in ("unbounded", "infeasible_or_unbounded")
    with pytest.raises(ModelStatusError, match="unbounded"):
        require_solution(out, "test")


def test_demand_charge_peak_is_shaved():
    """LIPA: a 15-min peak of 2 MW at 12:00 on a weekday; a store charged just before shaves it."""
    lipa = load_tariff("lipa_285_2022")
    # 12:00 = T0 + 7200: burn 2 MW for 60 s at 11:50, demand 2 MW over 12:00-12:15
    day = synthetic_day([(7200 - 600, 60, 0.0, 2.0e6)], [(7200, 900, 0, 2.0e6)],
                        subs=(0.0,), span_s=3 * 3600)
    inp = nw.network_inputs([day], (nw.Candidate("A", 0.0),), [lipa], CHEAP, TRANSFER, step_s=60.0)
    assert inp.demand, "LIPA has demand charges"
    run = nw.solve_network(inp)
    res = run.result
    a = res.sites[0]
    delivered = a.delivered_kwh_per_day["weekday"]
    assert delivered > 0
    summer = [p for p in res.demand_peaks if p["period"] == "summer_peak"]
    assert summer and summer[0]["baseline_peak_kw"] == pytest.approx(2000.0)
    # the peak falls by the energy delivered inside the interval / 0.25 h
    assert summer[0]["peak_kw"] == pytest.approx(2000.0 - delivered / 0.25, rel=1e-6)
    # and the priced saving is rate x months x the shaved kW (no energy rates in this tariff)
    assert res.energy_savings_usd_per_year == pytest.approx(0.0, abs=1e-9)
    shaved = sum(p["rate_usd_per_kw"] * len(p["months"]) * (p["baseline_peak_kw"] - p["peak_kw"])
                 for p in res.demand_peaks)
    assert res.demand_savings_usd_per_year == pytest.approx(shaved)
    # an evaluation of the baseline / predicted demands with the same pricing agrees
    base = nw.annual_cost_of_demand(inp, [inp.days[0].demand_kwh])
    assert base["demand_cost_usd_per_year"] == pytest.approx(
        sum(p["rate_usd_per_kw"] * len(p["months"]) * p["baseline_peak_kw"] for p in res.demand_peaks))


def test_step_aggregation_keeps_the_energy():
    day = synthetic_day([(5, 50, 0.0, 1e6)], [(0, 3600, 0, 1.5e6), (100, 200, 1, 0.5e6)])
    for step in (1.0, 30.0, 60.0, 900.0):
        d = nw.aggregate_day(day, (nw.Candidate("A", 0.0),), TRANSFER, step)
        assert d.demand_kwh.sum() == pytest.approx(1.5e6 * 3600 / 3.6e6 + 0.5e6 * 200 / 3.6e6)
        assert d.burnt_kwh_per_step.sum() == pytest.approx(50e6 / 3.6e6)
        again = nw.step_demand(d, day.time_s, day.substation_power_w, 1.0)
        assert np.allclose(again, d.demand_kwh)


def test_annual_weights_follow_the_calendar():
    """A weekday at 10:00: 4 summer months of weekdays at 0.35 and the rest at 0.17 (2022)."""
    day = synthetic_day([], [(0, 60, 0, 1e6)])
    inp = nw.network_inputs([day], (nw.Candidate("A", 0.0),), [CONED], CHEAP, TRANSFER, step_s=60.0)
    from netsim.foundation.calendar import dates_of_year, service_day_type
    wd = [d for d in dates_of_year(2022) if service_day_type(d) == "weekday"]
    summer = sum(1 for d in wd if 6 <= d.month <= 9)
    assert inp.days[0].n_days == len(wd) == 256
    assert inp.days[0].energy_weight[0] == pytest.approx(summer * 0.35 + (len(wd) - summer) * 0.17)


def test_design_file_is_a_valid_wess_file(tmp_path):
    import yaml

    from power.config import WessFile
    res = nw.solve_network(two_station_inputs()).result
    doc = nw.design_wess_yaml(res, nw.StoreSpec())
    WessFile.model_validate(doc)
    assert [w["name"] for w in doc["wess"]] == ["WESS A"]
    p = tmp_path / "d.yaml"
    p.write_text(yaml.safe_dump(doc))
    from power.config import load_wess
    assert load_wess(p).wess[0].power_kw == pytest.approx(res.sites[0].power_kw, rel=1e-6)


def test_candidates_file_and_errors(tmp_path):
    c = nw.load_candidates("candidates_babylon_stations")
    assert len(c) == 11 and c[0].name == "Jamaica" and c[-1].chainage_m == pytest.approx(30094.7)
    assert c[5].max_power_kw == 6000
    bad = tmp_path / "bad.yaml"
    bad.write_text("schema_version: 1\nsites:\n  - {name: X, chainage: 3}\n")
    with pytest.raises(InputError, match="bad.yaml"):
        nw.load_candidates(bad)
    inp = two_station_inputs()
    inp.candidates = (nw.Candidate("A", 0.0), nw.Candidate("A", 5.0))
    with pytest.raises(InputError, match="unique"):
        nw.validate(inp)


def test_loss_credit_scales_the_substation_saving():
    """alpha: a kWh delivered next to the trains spares 1 + alpha kWh of substation output."""
    plain = nw.solve_network(two_station_inputs()).result
    credit = nw.solve_network(two_station_inputs(avoided_loss=0.4)).result
    assert credit.site_names == ["A"]
    d0, d1 = plain.delivered_kwh_per_day["weekday"], credit.delivered_kwh_per_day["weekday"]
    assert d1 == pytest.approx(d0, rel=1e-6)           # demand (1 MW x 5 min) is not binding
    assert credit.energy_saved_kwh_per_day["weekday"] == pytest.approx(1.4 * d1, rel=1e-9)
    assert credit.energy_savings_usd_per_year == pytest.approx(1.4 * plain.energy_savings_usd_per_year, rel=1e-4)
    # from a ledger: 2 (line + substation losses) / substation energy
    assert nw.loss_credit_from_ledger({"substation_energy_kwh": 100.0, "line_loss_kwh": 12.0,
                                       "substation_loss_kwh": 10.0}) == pytest.approx(0.44)


def test_loss_credit_never_takes_more_than_the_demand():
    """Demand 2 MW for 60 s (33.3 kWh) < what the store holds: (1 + alpha) q <= D."""
    day = synthetic_day([(0, 60, 0.0, 3.0e6)], [(120, 60, 0, 2.0e6)], subs=(0.0,))
    free = SizingCostModel(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    inp = nw.network_inputs([day], (nw.Candidate("A", 0.0),), [CONED], free, TRANSFER, step_s=60.0,
                            avoided_loss=0.5)
    res = nw.solve_network(inp).result
    assert res.energy_saved_kwh_per_day["weekday"] == pytest.approx(2.0e6 * 60 / 3.6e6, rel=1e-6)
    assert res.delivered_kwh_per_day["weekday"] == pytest.approx(2.0e6 * 60 / 3.6e6 / 1.5, rel=1e-6)


def test_no_cycling_beyond_capacity_inside_a_step():
    """One 900 s step holds a 50 kWh burst and the demand after it: a 10 kWh store moves at most
    what fits above its starting level (8 kWh of its 0.1-0.9 window), not the whole burst."""
    day = synthetic_day([(0, 60, 0.0, 3.0e6)], [(120, 600, 0, 2.0e6)], subs=(0.0,))
    free = SizingCostModel(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    cands = (nw.Candidate("A", 0.0, max_energy_kwh=10.0),)
    inp = nw.network_inputs([day], cands, [CONED], free, TRANSFER, step_s=900.0)
    a = nw.solve_network(inp).result.sites[0]
    assert a.energy_kwh == pytest.approx(10.0)
    assert 0.95 * a.captured_kwh_per_day["weekday"] == pytest.approx(0.8 * 10.0, rel=1e-6)


def test_cli_rejects_a_step_that_does_not_divide_the_demand_interval(tmp_path, capsys):
    """Checked before the (long) simulations: one line on stderr, exit 2, no summary."""
    from netsim.cli import run
    out = tmp_path / "o"
    assert run(["optimise", "wess", "--timetable", "timetables/babylon_2022.csv",
                "--tariff", "lipa_285_2022", "--step-s", "7", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "demand interval" in err[0]
    assert not (out / "summary.json").exists()


def test_network_package_does_not_import_the_simulation():
    """The orchestration layer passes the simulated series in; optimise never imports them."""
    import subprocess
    import sys
    code = ("import sys, optimise.wess.network, optimise.wess.paper; "
            "print(sorted(m for m in sys.modules if m in "
            "('netsim.simulation', 'netsim.coupling', 'netsim.runner', 'netsim.workflows.wess')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
