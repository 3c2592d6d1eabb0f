"""``netsim optimise wess``: WESS siting with a MILP (Pyomo + HiGHS).

Paper mode (``--paper TABLE``) reproduces the dissertation's siting model from a table of
per-segment energies (docs/wess.md). Network mode (``--timetable``) is reserved: it answers
that it is not yet available (exit 2).

Outputs in ``--out DIR``: ``summary.json`` (written last, atomically), ``by_number_of_units.csv``
(Table 5.10) and ``net_benefit_vs_units.png`` (Fig. 5.11). An infeasible or unbounded model is
reported in one line on stderr with exit code 2, and no summary is written.
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from netsim.commands._common import prepare_out_dir, write_json
from netsim.paths import DATA_DIR

DEFAULT_TRAINS = DATA_DIR / "published" / "allen2022_table5_5_trains.csv"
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


def register(sub) -> None:
    p = sub.add_parser("wess", help="choose WESS sites (MILP, Pyomo + HiGHS)",
                       description="Choose wayside energy storage sites that maximise the annual "
                                   "net benefit (paper mode: from per-segment energies).")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--paper", metavar="TABLE",
                      help="paper mode: CSV of per-segment energies per train without/with WESS "
                           "(e.g. data/published/allen2022_table5_8.csv)")
    mode.add_argument("--timetable", metavar="T", help="network mode (not yet available)")
    p.add_argument("--trains", metavar="CSV", default=str(DEFAULT_TRAINS),
                   help="trains per year in each tariff period (default: Allen 2022 Table 5.5)")
    p.add_argument("--tariff", metavar="FILE", default=DEFAULT_TARIFF,
                   help="tariff YAML with energy rates (default: coned_tou_allen2022)")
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
    p.add_argument("--out", default="out/wess", metavar="DIR", help="output directory")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import sys
    if args.timetable is not None:
        print("netsim optimise wess: network mode (--timetable) is not yet available; "
              "use --paper TABLE", file=sys.stderr)
        return 2
    return _paper(args)


def _paper(args) -> int:
    from optimise.costs import load_wess_costs
    from optimise.tariffs import CO2_LB_PER_KWH, load_tariff
    from optimise.wess import paper as pm
    from optimise.wess.pipeline import require_solution

    segments = pm.load_segment_table(args.paper)
    trains = pm.load_trains_per_period(args.trains)
    tariff = load_tariff(args.tariff)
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
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".png")
    os.close(fd)
    fig.savefig(tmp, format="png")
    plt.close(fig)
    os.replace(tmp, path)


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
