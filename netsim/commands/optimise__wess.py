"""``netsim optimise wess``: WESS siting with a MILP (Pyomo + HiGHS).

Paper mode (``--paper TABLE``) reproduces the dissertation's siting model from a table of
per-segment energies (docs/wess.md). Outputs in ``--out DIR``: ``summary.json`` (written last,
atomically), ``by_number_of_units.csv`` (Table 5.10) and ``net_benefit_vs_units.png`` (Fig. 5.11).

Network mode (``--timetable T``) simulates a weekday and a weekend day on the coupled network
without WESS, sizes and sites stores with the MILP of :mod:`optimise.wess.network`, writes the
design as ``DIR/design_wess.yaml``, re-simulates the days with it and reports predicted vs
simulated annual savings (``DIR/summary.json``, ``DIR/wess_dispatch.png``).

An infeasible or unbounded model is reported in one line on stderr with exit code 2, and no
summary is written.
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from netsim.foundation.io import prepare_out_dir, write_json
from netsim.foundation.paths import DEFAULT_LINE, DEFAULT_NETWORK, bundled_file

DEFAULT_TRAINS = bundled_file("published", "allen2022_table5_5_trains.csv")
DEFAULT_TARIFF = "coned_tou_allen2022"
DEFAULT_COSTS = "allen2022_costs"


def _nonneg(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (x >= 0 and x != float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return x


def _positive(text: str) -> float:
    x = _nonneg(text)
    if x == 0:
        raise argparse.ArgumentTypeError("expected a number > 0")
    return x


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError("expected a whole number >= 0")
    return n


def _loss_credit(text: str) -> str | float:
    return "auto" if text == "auto" else _nonneg(text)


def register(sub) -> None:
    p = sub.add_parser("wess", help="choose WESS sites (MILP, Pyomo + HiGHS)",
                       description="Choose wayside energy storage sites that maximise the annual "
                                   "net benefit (paper mode: from per-segment energies).")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--paper", metavar="TABLE",
                      help="paper mode: CSV of per-segment energies per train without/with WESS "
                           "(e.g. data/published/allen2022_table5_8.csv)")
    mode.add_argument("--timetable", metavar="T",
                      help="network mode: timetable CSV simulated on the coupled network")
    p.add_argument("--trains", metavar="CSV", default=str(DEFAULT_TRAINS),
                   help="trains per year in each tariff period (default: Allen 2022 Table 5.5)")
    p.add_argument("--tariff", metavar="FILE", action="append", default=None,
                   help="tariff YAML (default: coned_tou_allen2022); network mode: repeat to add "
                        "tariffs (e.g. energy rates of one and demand charges of another)")
    p.add_argument("--costs", metavar="FILE", default=DEFAULT_COSTS,
                   help="WESS cost YAML (default: allen2022_costs)")
    p.add_argument("--tariff-scale", type=_nonneg, default=1.0, metavar="F",
                   help="multiplies every energy rate (1.6 = +60 %%)")
    p.add_argument("--frequency-scale", type=_nonneg, default=1.0, metavar="F",
                   help="multiplies every train count")
    p.add_argument("--budget-usd", type=_nonneg, default=None, metavar="B",
                   help="budget on the ANNUAL WESS cost [USD/yr] (as Table 5.12)")
    p.add_argument("--interest-rate", type=_nonneg, default=None, metavar="R",
                   help="interest rate as a fraction (default from the cost file, 0.02)")
    p.add_argument("--life-years", type=_positive, default=None, metavar="Q",
                   help="repayment period / life [years] (default from the cost file, 15)")
    p.add_argument("--units", type=_count, default=None, metavar="N",
                   help="force exactly N units")
    n = p.add_argument_group("network mode")
    n.add_argument("--network", metavar="N", default=None,
                   help="network YAML (default: data/networks/babylon.yaml)")
    n.add_argument("--line", metavar="FILE", default=None, help="line YAML (default: babylon)")
    n.add_argument("--candidates", metavar="FILE|stations", default="stations",
                   help="candidate sites: a YAML file, or 'stations' (every station of the line)")
    n.add_argument("--step-s", type=_positive, default=30.0, metavar="S",
                   help="MILP time step [s]: the 1 s ticks are summed into steps (default 30)")
    n.add_argument("--weekend", choices=("saturday", "sunday"), default="saturday",
                   help="the weekend day simulated; it stands for both weekend day types")
    n.add_argument("--cost-scale", type=_nonneg, default=1.0, metavar="F",
                   help="multiplies the per-kWh, per-kW and per-site capital costs")
    n.add_argument("--reach-m", type=_positive, default=3000.0, metavar="M",
                   help="charging reach along the line [m] (default 3000)")
    n.add_argument("--discharge-reach-m", type=_positive, default=1500.0, metavar="M",
                   help="discharge reach to a substation [m] (default 1500)")
    n.add_argument("--loss-credit", type=_loss_credit, default="auto", metavar="auto|F",
                   help="kWh of substation output spared per kWh a store delivers, minus 1 "
                        "(auto: 2 x (line + substation losses) / substation energy of the day)")
    n.add_argument("--time-limit-s", type=_positive, default=None, metavar="S",
                   help="solver time limit [s]")
    n.add_argument("--no-resimulate", action="store_true",
                   help="skip the re-simulation of the chosen design")
    p.add_argument("--out", default="out/wess", metavar="DIR", help="output directory")
    p.set_defaults(func=_run)


def _run(args) -> int:
    if args.timetable is not None:
        return _network(args)
    if args.tariff and len(args.tariff) > 1:
        from netsim.foundation.errors import InputError
        raise InputError("paper mode takes one tariff", where="--tariff")
    return _paper(args)


def _paper(args) -> int:
    from optimise.costs import load_wess_costs
    from optimise.tariffs import CO2_LB_PER_KWH, load_tariff
    from optimise.wess import paper as pm
    from optimise.wess.pipeline import require_solution

    segments = pm.load_segment_table(args.paper)
    trains = pm.load_trains_per_period(args.trains)
    tariff = load_tariff(args.tariff[0] if args.tariff else DEFAULT_TARIFF)
    costs = load_wess_costs(args.costs)
    unit = costs.unit_annual(args.interest_rate, args.life_years)
    inp = pm.paper_inputs(segments, trains, tariff, unit.annual_usd_per_year,
                          tariff_scale=args.tariff_scale, frequency_scale=args.frequency_scale,
                          budget_usd_per_year=args.budget_usd, n_units=args.units,
                          source={"segments": str(args.paper), "trains": str(args.trains)})
    out = prepare_out_dir(args.out)

    run = pm.solve_paper(inp)
    require_solution(run.outcome, "WESS siting", pm.infeasibility_hint(inp))
    best = run.result
    sweep = pm.sweep_units(replace(inp, n_units=None))
    rows = [_sweep_row(n, r) for n, r in sweep]

    _write_csv(out / "by_number_of_units.csv", rows)
    _plot(out / "net_benefit_vs_units.png", rows, best.n_units if args.units is None else None)
    summary: dict[str, Any] = {
        "mode": "paper",
        "inputs": {
            "segments_file": str(args.paper), "trains_file": str(args.trains),
            "tariff_file": tariff.file, "costs_file": costs.file,
            "tariff_scale": args.tariff_scale, "frequency_scale": args.frequency_scale,
            "budget_usd_per_year": args.budget_usd, "forced_units": args.units,
            "trains_per_period": dict(trains), "rates_usd_per_kwh": dict(inp.rates_usd_per_kwh),
            "value_usd_per_year_per_kwh_saved_per_train": inp.value_usd_per_kwh_saved,
        },
        "unit_cost": unit.as_dict(),
        "site_benefits_usd_per_year": {str(s.segment_id): b for s, b in
                                       zip(segments, inp.site_benefits_usd_per_year())},
        **best.as_dict(),
        "co2_lb_per_kwh": CO2_LB_PER_KWH,
        "solver": run.outcome.as_dict(),
        "by_number_of_units": rows,
    }
    write_json(out / "summary.json", summary)
    _print(best, rows, run.outcome)
    return 0


def _sweep_row(n: int, run) -> dict[str, Any]:
    r = run.result
    row: dict[str, Any] = {"n_units": n, "status": run.status}
    keys = ("wess_cost_usd_per_year", "energy_with_wess_mwh_per_year",
            "energy_without_wess_mwh_per_year", "total_benefit_usd_per_year",
            "net_benefit_usd_per_year")
    row["sites"] = list(r.sites) if r else None
    for k in keys:
        row[k] = getattr(r, k) if r else None
    return row


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    cols = ["n_units", "status", "sites", "wess_cost_usd_per_year", "energy_with_wess_mwh_per_year",
            "energy_without_wess_mwh_per_year", "total_benefit_usd_per_year", "net_benefit_usd_per_year"]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".csv")
    with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in rows:
            vals = []
            for c in cols:
                v = row[c]
                if c == "sites":
                    v = "" if v is None else ";".join(str(s) for s in v)
                elif isinstance(v, float):
                    v = f"{v:.3f}"
                vals.append("" if v is None else v)
            w.writerow(vals)
    os.replace(tmp, path)


def _plot(path: Path, rows: list[dict[str, Any]], best_n: int | None) -> None:
    from netsim.report import plt, save_figure

    ok = [r for r in rows if r["net_benefit_usd_per_year"] is not None]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=110)
    ax.plot([r["n_units"] for r in ok], [r["net_benefit_usd_per_year"] / 1e3 for r in ok],
            "o-", color="tab:blue", label="best net benefit for N units")
    if best_n:
        pk = next((r for r in ok if r["n_units"] == best_n), None)
        if pk:
            ax.plot([best_n], [pk["net_benefit_usd_per_year"] / 1e3], "*", ms=14, color="tab:red",
                    label=f"optimum: {best_n} units")
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel("number of WESS units")
    ax.set_ylabel("annual net benefit [k USD/yr]")
    ax.set_xticks([r["n_units"] for r in rows])
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path)


def _print(best, rows, outcome) -> None:
    sites = ", ".join(str(s) for s in best.sites) or "none"
    print(f"WESS sites (segment ids): {sites}   [{outcome.solver}: {outcome.status}, "
          f"{outcome.size.binary_variables} binaries, {outcome.size.constraints} constraints]")
    print(f"net benefit {best.net_benefit_usd_per_year:,.0f} USD/yr = total benefit "
          f"{best.total_benefit_usd_per_year:,.0f} - WESS cost {best.wess_cost_usd_per_year:,.0f}; "
          f"energy {best.energy_without_wess_mwh_per_year:,.1f} -> "
          f"{best.energy_with_wess_mwh_per_year:,.1f} MWh/yr; CO2 avoided "
          f"{best.co2_avoided_kg_per_year / 1000:,.0f} t/yr")
    print(f"{'units':>5} {'sites':<24} {'cost USD/yr':>13} {'benefit USD/yr':>15} {'net USD/yr':>13}")
    for r in rows:
        if r["net_benefit_usd_per_year"] is None:
            print(f"{r['n_units']:>5} {'(' + r['status'] + ')':<24}")
            continue
        print(f"{r['n_units']:>5} {','.join(map(str, r['sites'])):<24} "
              f"{r['wess_cost_usd_per_year']:>13,.0f} {r['total_benefit_usd_per_year']:>15,.0f} "
              f"{r['net_benefit_usd_per_year']:>13,.0f}")


# ============================================================================ network mode

def network_mode(timetable: str, out: Path, *, network: str | None = None, line: str | None = None,
                 tariffs: list[str] | None = None, costs_file: str = DEFAULT_COSTS,
                 candidates: str = "stations", step_s: float = 30.0, weekend: str = "saturday",
                 budget_usd: float | None = None, units: int | None = None,
                 interest_rate: float | None = None, life_years: float | None = None,
                 cost_scale: float = 1.0, reach_m: float = 3000.0, discharge_reach_m: float = 1500.0,
                 time_limit_s: float | None = None, resimulate: bool = True,
                 loss_credit: str | float = "auto",
                 baseline_run: Any = None) -> dict[str, Any]:
    """Simulate (no WESS) -> MILP -> design file -> re-simulate -> summary dict (also written).

    ``baseline_run``: a ``RunResult`` of the same days without WESS, to skip that simulation.
    """
    import time

    import yaml

    import power
    from netsim.foundation.errors import ConvergenceError, InputError
    from netsim.foundation.paths import resolve_data_file
    from netsim.runner import RunConfig, run_timetable
    from optimise.costs import load_wess_costs
    from optimise.tariffs import load_tariff
    from optimise.wess import network as nw
    from optimise.wess.pipeline import require_solution

    out = prepare_out_dir(out)
    tars = [load_tariff(t) for t in (tariffs or [DEFAULT_TARIFF])]
    sizing = load_wess_costs(costs_file).sizing(interest_rate, life_years)
    sizing = replace(sizing, capital_usd_per_kwh=sizing.capital_usd_per_kwh * cost_scale,
                     capital_usd_per_kw=sizing.capital_usd_per_kw * cost_scale,
                     capital_usd_per_site=sizing.capital_usd_per_site * cost_scale)
    net_path = resolve_data_file(network or DEFAULT_NETWORK, "networks")
    net_cfg = power.load_network(net_path)
    store = nw.StoreSpec()
    transfer = nw.TransferModel(
        loop_ohm_per_m=(net_cfg.conductors.third_rail_ohm_per_km + net_cfg.conductors.return_ohm_per_km) / 1e3,
        max_voltage_v=net_cfg.train_limits.max_voltage_v, charge_threshold_v=store.charge_threshold_v,
        nominal_voltage_v=float(np.mean([s.no_load_voltage_v for s in net_cfg.substations])),
        reach_m=reach_m, discharge_reach_m=discharge_reach_m)
    services = ("weekday", weekend)
    represents = {"weekday": ("weekday",), weekend: ("saturday", "sunday")}
    for t in tars:      # input errors before the (long) simulations
        if t.demand_interval_s and t.demand_interval_s % step_s:
            raise InputError(f"the step ({step_s:g} s) must divide the tariff's demand interval "
                             f"({t.demand_interval_s} s)", where="--step-s", file=t.file)
    if candidates == "stations":
        from netsim.line import load_line
        line_obj = load_line(resolve_data_file(line or DEFAULT_LINE, "lines"))
        cands = nw.station_candidates(line_obj.stations)
        cand_src = "stations of the line"
    else:
        cands = nw.load_candidates(candidates)
        cand_src = str(resolve_data_file(candidates, "wess"))
    base_cfg = dict(timetable=timetable, services=services, supply="network", network=str(net_path))
    if line:
        base_cfg["line"] = line
    t0 = time.perf_counter()
    base = baseline_run if baseline_run is not None else run_timetable(RunConfig(**base_cfg))
    sim_base_s = None if baseline_run is not None else time.perf_counter() - t0
    days = [nw.DaySeries.from_supply_series(d, base.days[d].supply_series, base.config.tick_s,
                                            represents[d]) for d in services if d in base.days]
    if loss_credit == "auto":
        alpha: float | dict[str, float] = {d.day_type: nw.loss_credit_from_ledger(base.days[d.day_type].summary)
                                           for d in days}
    else:
        alpha = float(loss_credit)
    t0 = time.perf_counter()
    inp = nw.network_inputs(days, cands, tars, sizing, transfer, store=store, step_s=step_s,
                            budget_usd_per_year=budget_usd, n_units=units, avoided_loss=alpha)
    prep_s = time.perf_counter() - t0
    run = nw.solve_network(inp, time_limit_s=time_limit_s)
    require_solution(run.outcome, "WESS network", nw.infeasibility_hint(inp))
    res = run.result
    design = nw.design_wess_yaml(res, store)
    design_path = out / "design_wess.yaml"
    header = ("# WESS design chosen by `netsim optimise wess --timetable` (network mode MILP).\n"
              "# Sizes: MILP optimum; efficiencies, SoC window and voltage thresholds: StoreSpec\n"
              "# defaults (ASSUMPTIONS, as data/networks/babylon_wess_example.yaml); soc_initial:\n"
              "# the MILP's state of charge at the start of the weekday.\n")
    design_path.write_text(header + yaml.safe_dump(design, sort_keys=False), encoding="utf-8")

    base_demand = [d.demand_kwh for d in inp.days]
    baseline = nw.annual_cost_of_demand(inp, base_demand)
    simulated: dict[str, Any] | None = None
    sim_wess_s = None
    if resimulate and design["wess"]:
        t0 = time.perf_counter()
        try:
            sim = run_timetable(RunConfig(**base_cfg, wess=str(design_path)))
        except ConvergenceError as e:   # reported, not hidden: the design stays in DIR
            sim = None
            simulated = {"error": f"the re-simulation with the design failed: {e}"}
        sim_wess_s = time.perf_counter() - t0
    if resimulate and design["wess"] and sim is not None:
        sim_demand = [nw.step_demand(d, sim.days[d.day_type].supply_series["time_s"],
                                     sim.days[d.day_type].supply_series["substation_power_w"],
                                     sim.config.tick_s) for d in inp.days]
        with_wess = nw.annual_cost_of_demand(inp, sim_demand)
        simulated = {
            "energy_saved_kwh_per_year": baseline["energy_kwh_per_year"] - with_wess["energy_kwh_per_year"],
            "energy_saved_kwh_per_day": {d.day_type: float(b.sum() - s.sum())
                                         for d, b, s in zip(inp.days, base_demand, sim_demand)},
            "energy_savings_usd_per_year": baseline["energy_cost_usd_per_year"] - with_wess["energy_cost_usd_per_year"],
            "demand_savings_usd_per_year": baseline["demand_cost_usd_per_year"] - with_wess["demand_cost_usd_per_year"],
            "total_savings_usd_per_year": baseline["total_cost_usd_per_year"] - with_wess["total_cost_usd_per_year"],
            "net_benefit_usd_per_year": baseline["total_cost_usd_per_year"] - with_wess["total_cost_usd_per_year"]
            - res.wess_cost_usd_per_year,
            "with_wess": with_wess,
            "gap_analysis": _gap_analysis(res, base, sim),
            "ledger": {d: {k: sim.days[d].summary.get(k) for k in _LEDGER_KEYS} for d in sim.days},
        }
    pred = res.as_dict()
    summary: dict[str, Any] = {
        "mode": "network",
        "inputs": {"timetable": timetable, "network": str(net_path), "tariffs": [t.file for t in tars],
                   "costs_file": costs_file, "cost_scale": cost_scale,
                   "sizing_usd_per_year": dict(zip(("per_kwh", "per_kw", "per_site"),
                                                   sizing.annual_coefficients())),
                   "candidates": cand_src, "step_s": step_s, "loss_credit": loss_credit,
                   "represented_days": {d.day_type: {"stands_for": list(represents[d.day_type]),
                                                     "days_per_year": d.n_days} for d in inp.days},
                   "budget_usd_per_year": budget_usd, "forced_units": units,
                   "transfer": transfer.__dict__, "store": store.__dict__},
        "sites": [s.name for s in res.sites],
        "design": pred["sites"],
        "design_file": str(design_path),
        "baseline": {**baseline, "ledger": {d: {k: base.days[d].summary.get(k) for k in _LEDGER_KEYS}
                                            for d in base.days}},
        "predicted": {k: v for k, v in pred.items() if k != "sites"},
        "simulated": simulated,
        "solver": run.outcome.as_dict(),
        "times_s": {"simulation_without_wess": sim_base_s, "milp_inputs": prep_s,
                    "milp_build": run.build_s, "milp_solve": run.outcome.solve_time_s,
                    "simulation_with_wess": sim_wess_s},
    }
    _plot_network(out / "wess_dispatch.png", inp, res)
    write_json(out / "summary.json", summary)
    return summary


def _gap_analysis(res, base, sim) -> dict[str, Any]:
    """Per day [kWh/day]: what the MILP booked beside what the simulation's ledger shows."""
    out = {}
    for d in sim.days:
        b, w = base.days[d].summary, sim.days[d].summary
        g = lambda s, k: float(s.get(k) or 0.0)  # noqa: E731
        cap = sum(x.captured_kwh_per_day.get(d, 0.0) for x in res.sites)
        dis = sum(x.discharged_kwh_per_day.get(d, 0.0) for x in res.sites)
        out[d] = {
            "captured_milp": cap, "charged_sim": g(w, "wess_charge_kwh"),
            "discharged_milp": dis, "discharged_sim": g(w, "wess_discharge_kwh"),
            "burnt_reduction_sim": g(b, "regen_burnt_kwh") - g(w, "regen_burnt_kwh"),
            "loss_credit_milp": res.energy_saved_kwh_per_day.get(d, 0.0) - res.delivered_kwh_per_day.get(d, 0.0),
            "line_and_substation_loss_reduction_sim": g(b, "line_loss_kwh") + g(b, "substation_loss_kwh")
            - g(w, "line_loss_kwh") - g(w, "substation_loss_kwh"),
            "substation_energy_reduction_milp": res.energy_saved_kwh_per_day.get(d, 0.0),
            "substation_energy_reduction_sim": g(b, "substation_energy_kwh") - g(w, "substation_energy_kwh"),
        }
    return out


_LEDGER_KEYS = ("substation_energy_kwh", "substation_loss_kwh", "delivered_to_trains_kwh", "regen_offered_kwh", "regen_reused_by_trains_kwh",
                "regen_to_wess_kwh", "regen_burnt_kwh", "line_loss_kwh", "wess_charge_kwh",
                "wess_discharge_kwh", "wess_loss_kwh")


def _network(args) -> int:
    out = prepare_out_dir(args.out)
    s = network_mode(args.timetable, out, network=args.network, line=args.line, tariffs=args.tariff,
                     costs_file=args.costs, candidates=args.candidates, step_s=args.step_s,
                     weekend=args.weekend, budget_usd=args.budget_usd, units=args.units,
                     interest_rate=args.interest_rate, life_years=args.life_years,
                     cost_scale=args.cost_scale, reach_m=args.reach_m,
                     discharge_reach_m=args.discharge_reach_m, time_limit_s=args.time_limit_s,
                     loss_credit=args.loss_credit,
                     resimulate=not args.no_resimulate)
    print_network(s)
    return 0


def print_network(s: dict[str, Any]) -> None:
    o = s["solver"]
    ms = o["model_size"]
    print(f"WESS network mode [{o['solver']}: {o['status']}, {ms['variables']:,} variables "
          f"({ms['binary_variables']} binary), {ms['constraints']:,} constraints, "
          f"solve {o['solve_time_s']:.1f} s]")
    if not s["design"]:
        print("no store pays for itself: the optimum is no WESS")
    else:
        print(f"{'site':<18} {'chainage m':>10} {'kWh':>8} {'kW':>8} {'cost USD/yr':>12} "
              f"{'captured kWh/d':>15} {'delivered kWh/d':>16}")
        for d in s["design"]:
            cap = "/".join(f"{v:,.0f}" for v in d["captured_kwh_per_day"].values())
            dlv = "/".join(f"{v:,.0f}" for v in d["delivered_kwh_per_day"].values())
            print(f"{d['name']:<18} {d['chainage_m']:>10,.0f} {d['energy_kwh']:>8.1f} "
                  f"{d['power_kw']:>8,.0f} {d['annual_cost_usd_per_year']:>12,.0f} {cap:>15} {dlv:>16}")
    p, m = s["predicted"], s["simulated"]
    if m is not None and "error" in m:
        print(m["error"])
        m = None
    rows = [("energy saved [MWh/yr]", p["energy_saved_kwh_per_year"] / 1e3,
             None if m is None else m["energy_saved_kwh_per_year"] / 1e3),
            ("energy savings [USD/yr]", p["energy_savings_usd_per_year"],
             None if m is None else m["energy_savings_usd_per_year"]),
            ("demand savings [USD/yr]", p["demand_savings_usd_per_year"],
             None if m is None else m["demand_savings_usd_per_year"]),
            ("WESS cost [USD/yr]", p["wess_cost_usd_per_year"], None if m is None else p["wess_cost_usd_per_year"]),
            ("net benefit [USD/yr]", p["net_benefit_usd_per_year"],
             None if m is None else m["net_benefit_usd_per_year"])]
    print(f"{'':<26} {'predicted (MILP)':>17} {'simulated':>12} {'gap':>8}")
    for name, a, b in rows:
        gap = "" if b is None or abs(a) < 1e-9 else f"{(b - a) / abs(a) * 100:+.1f}%"
        bs = "-" if b is None else f"{b:,.0f}"
        print(f"{name:<26} {a:>17,.0f} {bs:>12} {gap:>8}")


def _plot_network(path: Path, inp, res, window_h: tuple[float, float] = (7.0, 9.0)) -> None:
    """Top: per candidate and day, the burnt regeneration it could reach (alone) and what the
    chosen store captures [kWh/day]. Bottom: the chosen stores' SoC over a morning window."""
    from netsim.report import plt, save_figure

    days = inp.days
    names = [c.name for c in inp.candidates]
    fig, axes = plt.subplots(2, len(days), figsize=(6.4 * len(days), 7.0), dpi=100, squeeze=False)
    for j, d in enumerate(days):
        ax = axes[0, j]
        reach = np.bincount(d.ch_site, weights=d.ch_cap_kwh, minlength=len(names))
        got = {s.name: s.captured_kwh_per_day.get(d.day_type, 0.0) for s in res.sites}
        x = np.arange(len(names))
        ax.bar(x - 0.2, reach, 0.4, color="0.75", label="burnt within reach (each site alone)")
        ax.bar(x + 0.2, [got.get(n, 0.0) for n in names], 0.4, color="tab:green",
               label="captured by the chosen store")
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
        ax.set_ylabel("regeneration [kWh/day]")
        ax.set_title(f"{d.day_type}: {d.burnt_kwh_per_step.sum():,.0f} kWh burnt without WESS")
        ax.legend(fontsize=8)
        ax = axes[1, j]
        hours = (d.t0_s + np.arange(d.n_steps + 1) * d.step_s) / 3600.0
        sel = (hours >= window_h[0]) & (hours <= window_h[1])
        for name, soc in res.soc_series[d.day_type].items():
            ax.step(hours[sel], soc[sel], where="post", lw=0.9, label=name)
        ax.set_xlabel("time of day [h]")
        ax.set_ylabel("state of charge [kWh]")
        ax.set_title(f"SoC of the chosen stores, {window_h[0]:g}-{window_h[1]:g} h "
                     f"({d.step_s:g} s steps)")
        if res.soc_series[d.day_type]:
            ax.legend(fontsize=7, loc="upper right", ncol=2)
    fig.tight_layout()
    save_figure(fig, path)
