"""Arguments and the printed table shared by the ``netsim whatif ...`` commands (not a
command itself: the leading underscore keeps it out of the CLI's command list)."""

from __future__ import annotations

import argparse
import sys
from typing import Any, Sequence

from netsim.foundation.calendar import DAY_TYPES
from netsim.foundation.paths import DEFAULT_LINE, DEFAULT_VEHICLE


def number_list(text: str) -> list[float]:
    """``6,8,10`` -> [6.0, 8.0, 10.0] (argparse type: exit 2 with one message if malformed)."""
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not vals or any(not (v >= 0 and v != float("inf")) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite numbers >= 0, got {text!r}")
    return vals


def add_sweep_args(p, default_out: str) -> None:
    g = p.add_argument_group("sweep")
    g.add_argument("--out", default=default_out, metavar="DIR",
                   help=f"study folder (default {default_out}); a sweep started again in the same "
                        "folder reuses every finished scenario")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local Dask cluster (default: one per core; "
                        "0: run the scenarios one after another in this process)")
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="submit to an existing Dask cluster (e.g. tcp://host:8786) instead")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")


def sweep_options(args):
    from netsim.foundation.errors import InputError
    from netsim.whatif.studies import SweepOptions
    if args.workers is not None and args.workers < 0:
        raise InputError("must be >= 0", where="--workers")
    return SweepOptions(args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress)


def add_run_args(p) -> None:
    g = p.add_argument_group("simulation (as netsim run)")
    g.add_argument("--service", choices=(*DAY_TYPES, "all"), default="weekday",
                   help="service day(s) simulated (default weekday)")
    g.add_argument("--line", default=DEFAULT_LINE)
    g.add_argument("--vehicle", default=DEFAULT_VEHICLE, help="vehicle of trips that name none")
    g.add_argument("--network", help="network YAML")
    g.add_argument("--wess", help="WESS YAML added to the network")
    g.add_argument("--tariff", default="coned_tou_allen2022",
                   help="tariff YAML pricing the supply's energy (default coned_tou_allen2022)")
    g.add_argument("--dt-s", type=float, default=1.0, help="tick [s] (default 1)")
    g.add_argument("--plans", choices=("optimal", "coasting"), default="optimal")
    g.add_argument("--plan-receptivity", type=float)
    g.add_argument("--plan-cache", help="directory for computed plans")


def run_options(args):
    from netsim.whatif.studies import RunOptions
    return RunOptions(line=args.line, vehicle=args.vehicle,
                      services=DAY_TYPES if args.service == "all" else (args.service,),
                      network=args.network, wess=args.wess, tariff=args.tariff, tick_s=args.dt_s,
                      plans=args.plans, plan_receptivity=args.plan_receptivity,
                      plan_cache_dir=args.plan_cache)


def add_economics_args(p) -> None:
    from netsim.workflows.wess import DEFAULT_COSTS, DEFAULT_TARIFF
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--paper", metavar="TABLE",
                      help="paper mode: per-segment energies (e.g. data/published/allen2022_table5_8.csv)")
    mode.add_argument("--timetable", metavar="T",
                      help="network mode: the timetable simulated on the coupled network")
    p.add_argument("--trains", metavar="CSV", default=None, help="paper mode: trains per tariff period")
    p.add_argument("--tariff", default=DEFAULT_TARIFF, help=f"tariff YAML (default {DEFAULT_TARIFF})")
    p.add_argument("--costs", default=DEFAULT_COSTS, help=f"WESS cost YAML (default {DEFAULT_COSTS})")
    p.add_argument("--life-years", type=float, default=None, metavar="Q")
    n = p.add_argument_group("network mode")
    n.add_argument("--network", default=None)
    n.add_argument("--line", default=None)
    n.add_argument("--step-s", type=float, default=30.0, metavar="S", help="MILP step [s] (default 30)")
    n.add_argument("--cost-scale", type=float, default=1.0, metavar="F",
                   help="multiplies the WESS capital costs")
    n.add_argument("--time-limit-s", type=float, default=None, metavar="S")
    n.add_argument("--no-resimulate", action="store_true", help="skip re-simulating each design")


def economics_options(args):
    from netsim.whatif.studies import EconomicsOptions
    return EconomicsOptions(paper=args.paper, timetable=args.timetable, trains_file=args.trains,
                            tariff=args.tariff, costs_file=args.costs, life_years=args.life_years,
                            network=args.network, line=args.line, step_s=args.step_s,
                            cost_scale=args.cost_scale, time_limit_s=args.time_limit_s,
                            resimulate=not args.no_resimulate)


ECONOMICS_COLUMNS = ("sites", "n_units", "net_benefit_usd_per_year", "predicted_net_benefit_usd_per_year",
                     "simulated_net_benefit_usd_per_year", "wess_cost_usd_per_year")


def economics_command(name: str, help_text: str, *scenario_args: tuple[str, str, dict]):
    """The ``register`` of a ``netsim whatif NAME`` economics study (WESS siting re-optimised
    per scenario, :func:`netsim.whatif.studies.economics_study`): its scenario arguments
    ``(flag, keyword of economics_study, argparse options)`` (parsed as number lists), then the
    economics and sweep arguments every such study has."""
    def register(sub) -> None:
        p = sub.add_parser(name, help=help_text)
        for flag, _, opts in scenario_args:
            p.add_argument(flag, type=number_list, **opts)
        add_economics_args(p)
        add_sweep_args(p, f"out/whatif_{name}")
        p.set_defaults(func=run)

    def run(args) -> int:
        from netsim.whatif.studies import economics_study
        kw = {key: getattr(args, flag.lstrip("-").replace("-", "_")) for flag, key, _ in scenario_args}
        res = economics_study(name, economics_options(args), sweep_options(args), **kw)
        print_study(res, ECONOMICS_COLUMNS)
        return 0
    return register


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:,.4g}" if abs(v) < 10 else f"{v:,.0f}"
    return str(v)


def print_study(res, columns: Sequence[str]) -> None:
    cols = ["scenario"] + [c for c in columns if any(c in r for r in res.rows)]
    cells = [[_cell(r.get(c)) for c in cols] for r in res.rows]
    w = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    print("  ".join(c.rjust(w[i]) if i else c.ljust(w[i]) for i, c in enumerate(cols)))
    for row in cells:
        print("  ".join(x.rjust(w[i]) if i else x.ljust(w[i]) for i, x in enumerate(row)))
    failed = [r for r in res.rows if r.get("status") == "failed"]
    for r in failed:
        print(f"scenario {r['scenario']} failed: {r['error']}", file=sys.stderr)
    s = res.sweep
    where = f"{s.workers} Dask workers" if s.workers else "this process"
    print(f"{len(s.computed)} scenarios run ({where}), {len(s.reused)} reused, {s.wall_s:.1f} s; "
          f"wrote {res.out}/scenarios.csv and {res.out}/report.html")
