"""``netsim run TIMETABLE``: simulate a timetable's service days and annualise them."""

from __future__ import annotations

import sys

from netsim.foundation.calendar import DAY_TYPES
from netsim.foundation.paths import DEFAULT_LINE, DEFAULT_VEHICLE
from netsim.runner import RunConfig, run_to_folder


def register(sub) -> None:
    p = sub.add_parser("run", help="simulate a timetable (many trains, signals, supply)")
    p.add_argument("timetable", help="timetable CSV (see timetables/README.md)")
    p.add_argument("--line", default=DEFAULT_LINE)
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE,
                   help="vehicle of trips that name none")
    p.add_argument("--service", choices=(*DAY_TYPES, "all"), default="all")
    p.add_argument("--supply", choices=("ideal", "network"), default="network",
                   help="network: DC power flow every tick (default); ideal: every train gets its power")
    p.add_argument("--network", help="network YAML (with --supply network)")
    p.add_argument("--wess", help="WESS YAML added to the network")
    p.add_argument("--railway", help="a railway network (data/railways, e.g. lirr_jamaica): the "
                   "timetable's trips run on its routes (docs/networks.md)")
    p.add_argument("--railway-supply", help="the railway's supply file (with --supply network; "
                   "default: <railway>_supply beside the railway file)")
    p.add_argument("--tariff", help="tariff YAML for energy cost")
    p.add_argument("--dt-s", "--dt", dest="dt_s", type=float, default=1.0,
                   help="tick [s] (default 1; --dt is an old spelling)")
    p.add_argument("--plans", choices=("optimal", "coasting"), default="optimal",
                   help="optimal: energy-optimal DP plans for the scheduled times (cached); "
                        "coasting: the kernel's own coasting to the scheduled time")
    p.add_argument("--plan-receptivity", type=float,
                   help="share of regeneration the optimal plans count as useful "
                        "(default 1 with the ideal supply, 0.2 with the network)")
    p.add_argument("--plan-cache", help="directory for computed plans (default ~/.cache/netsim/plans)")
    p.add_argument("--no-series", action="store_true", help="do not write the per-tick time series")
    p.add_argument("--perturb", metavar="SPEC",
                   help="seeded disturbances for delay studies: initial=P:MEAN_S[:exp|fixed] (a trip's "
                        "first departure is late with probability P, by an exponential delay of mean "
                        "MEAN_S, or exactly MEAN_S with fixed), dwell=P:MEAN_S[:exp|fixed] (each "
                        "intermediate dwell is extended likewise); e.g. initial=0.3:120,dwell=0.1:30")
    p.add_argument("--seed", type=int, default=0, help="seed of --perturb's draws (default 0)")
    p.add_argument("--out", default="out/run",
                   help="output folder (default out/run); replaced in one step when the run ends, "
                        "refused if it holds files netsim did not write")
    p.set_defaults(func=_run)


def _run(args) -> int:
    cfg = RunConfig(timetable=args.timetable, line=args.line, vehicle=args.vehicle,
                    services=DAY_TYPES if args.service == "all" else (args.service,),
                    supply=args.supply, network=args.network, wess=args.wess, tariff=args.tariff,
                    tick_s=args.dt_s, progress=True, record_series=not args.no_series,
                    plans=args.plans, plan_receptivity=args.plan_receptivity,
                    plan_cache_dir=args.plan_cache, perturb=args.perturb, seed=args.seed,
                    railway=args.railway, railway_supply=args.railway_supply)
    print(f"netsim run {args.timetable}: {', '.join(cfg.services)}, {cfg.supply} supply, "
          f"tick {cfg.tick_s:g} s", file=sys.stderr)
    res, _, out = run_to_folder(cfg, args.out,
                                warn=lambda m: print(f"netsim run: warning: {m}", file=sys.stderr))
    print_table(res, out)
    return 0


def print_table(res, out) -> None:
    keys = [("trips", "trips", "{:,.0f}"), ("train_km", "train-km", "{:,.0f}"),
            ("traction_energy_kwh", "traction [kWh]", "{:,.0f}"),
            ("regenerated_energy_kwh", "regenerated [kWh]", "{:,.0f}"),
            ("auxiliary_energy_kwh", "auxiliary [kWh]", "{:,.0f}"),
            ("net_energy_kwh", "net energy [kWh]", "{:,.0f}"),
            ("mean_delay_s", "mean delay [s]", "{:,.1f}"), ("max_delay_s", "max delay [s]", "{:,.1f}"),
            ("punctuality_3min", "within 3 min", "{:.1%}"), ("signal_wait_s", "signal waits [s]", "{:,.0f}")]
    cols = list(res.days) + ["year 2022"]
    print(f"{'':20s}" + "".join(f"{c:>14s}" for c in cols))
    for k, label, fmt in keys:
        vals = [d.summary.get(k) for d in res.days.values()] + [res.annual.get(k)]
        print(f"{label:20s}" + "".join(f"{fmt.format(v):>14s}" if v is not None else f"{'':>14s}"
                                       for v in vals))
    tar = res.annual.get("tariff")
    if tar:
        cost = tar.get("total_cost_usd")
        print(f"2022 under {tar['tariff']}: {tar['annual_energy_kwh']:,.0f} kWh from the supply"
              + (f", ${cost:,.0f}" if cost is not None else "")
              + (f" (demand charges ${tar['demand_cost_usd']:,.0f})" if "demand_cost_usd" in tar else "")
              + f", CO2 {tar['co2_kg'] / 1000:,.0f} t ({tar['co2_lb']:,.0f} lb)")
    wall = sum(d.wall_s for d in res.days.values())
    net_keys = [("substation_energy_kwh", "substations [kWh]"), ("line_loss_kwh", "line loss [kWh]"),
                ("substation_loss_kwh", "subst. loss [kWh]"), ("regen_burnt_kwh", "regen burnt [kWh]"),
                ("regen_reused_by_trains_kwh", "regen reused [kWh]"), ("regen_to_wess_kwh", "regen to WESS [kWh]")]
    if res.config.supply == "network":
        for k, label in net_keys:
            vals = [d.summary.get(k) for d in res.days.values()] + [res.annual.get(k)]
            print(f"{label:20s}" + "".join(f"{v:>14,.0f}" if v is not None else f"{'':>14s}" for v in vals))
        for k, label in (("receptivity", "receptivity"), ("min_train_voltage_v", "min voltage [V]"),
                         ("energy_balance_error", "balance error")):
            vals = [d.summary.get(k) for d in res.days.values()]
            print(f"{label:20s}" + "".join(f"{v:>14.3g}" if v is not None else f"{'':>14s}" for v in vals))
    print(f"simulated in {wall:.1f} s; wrote {out}/summary.json and the files it lists")
