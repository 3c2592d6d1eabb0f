"""``netsim optimise wess``: WESS siting with a MILP (Pyomo + HiGHS).

Paper mode (``--paper TABLE``) reproduces the dissertation's siting model from a table of
per-segment energies; network mode (``--timetable T``) sizes and sites stores from coupled
simulations of a timetable. The workflows and their outputs are in :mod:`netsim.workflows.wess`
(docs/wess.md); this module parses the arguments, calls one of them and prints.

An infeasible or unbounded model is reported in one line on stderr with exit code 2, and no
summary is written.
"""

from __future__ import annotations

import argparse
from typing import Any

from netsim.workflows.wess import DEFAULT_COSTS, DEFAULT_TARIFF, DEFAULT_TRAINS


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
    from netsim.workflows.wess import PaperConfig, paper_study

    cfg = PaperConfig(args.paper, trains_file=args.trains,
                      tariff=args.tariff[0] if args.tariff else DEFAULT_TARIFF,
                      costs_file=args.costs, tariff_scale=args.tariff_scale,
                      frequency_scale=args.frequency_scale, budget_usd_per_year=args.budget_usd,
                      interest_rate=args.interest_rate, life_years=args.life_years,
                      n_units=args.units)
    study = paper_study(cfg, args.out)
    _print(study.best, study.rows, study.run.outcome)
    return 0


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


def _network(args) -> int:
    from netsim.workflows.wess import NetworkConfig, network_study

    cfg = NetworkConfig(args.timetable, network=args.network, line=args.line, tariffs=args.tariff,
                        costs_file=args.costs, candidates=args.candidates, step_s=args.step_s,
                        weekend=args.weekend, budget_usd=args.budget_usd, units=args.units,
                        interest_rate=args.interest_rate, life_years=args.life_years,
                        cost_scale=args.cost_scale, reach_m=args.reach_m,
                        discharge_reach_m=args.discharge_reach_m, time_limit_s=args.time_limit_s,
                        loss_credit=args.loss_credit, resimulate=not args.no_resimulate)
    print_network(network_study(cfg, args.out).summary)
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
