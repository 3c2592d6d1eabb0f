"""``netsim whatif wess TIMETABLE --design A.yaml,B.yaml``: storage designs compared on the
same timetable (and the timetable without storage)."""

from __future__ import annotations

from netsim.commands._whatif_args import add_run_args, add_sweep_args, print_study, run_options, sweep_options

COLUMNS = ("substation_energy_kwh", "substation_peak_15min_kw", "energy_cost_usd_per_year",
           "receptivity", "regen_burnt_kwh", "regen_to_wess_kwh", "wess_loss_kwh",
           "min_train_voltage_v", "mean_delay_s")


def register(sub) -> None:
    p = sub.add_parser("wess", help="compare WESS designs (sites, sizes, thresholds) on one timetable")
    p.add_argument("timetable", help="timetable CSV")
    p.add_argument("--design", required=True, metavar="A.yaml,B.yaml",
                   help="WESS design files (as netsim run --wess), comma-separated")
    p.add_argument("--no-baseline", action="store_true", help="leave out the run without WESS")
    add_run_args(p)
    add_sweep_args(p, "out/whatif_wess")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.whatif.studies import wess_study
    designs = [d for d in args.design.split(",") if d.strip()]
    res = wess_study(args.timetable, designs, sweep_options(args), run_options(args),
                     with_baseline=not args.no_baseline)
    print_study(res, COLUMNS)
    return 0
