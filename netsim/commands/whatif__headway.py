"""``netsim whatif headway TIMETABLE``: peak headways and service scales, each a derived
timetable simulated on the coupled network (:func:`netsim.whatif.studies.headway_study`)."""

from __future__ import annotations

from netsim.commands._whatif_args import (add_run_args, add_sweep_args, number_list, print_study,
                                          run_options, sweep_options)

COLUMNS = ("trips", "substation_energy_kwh", "substation_peak_15min_kw", "energy_cost_usd_per_year",
           "receptivity", "regen_burnt_kwh", "min_train_voltage_v", "curtailed_traction_train_s",
           "mean_delay_s", "signal_wait_train_s")


def register(sub) -> None:
    p = sub.add_parser("headway", help="what if the peak headway or the service level changes",
                       description="Derive a timetable per peak headway / service scale from the "
                                   "base one (same stopping patterns and running times), simulate "
                                   "each on the coupled network, compare.")
    p.add_argument("timetable", help="base timetable CSV")
    p.add_argument("--peak-headway-min", type=number_list, default=[], metavar="H,...",
                   help="peak headways [min], e.g. 6,8,10,12")
    p.add_argument("--peak", action="append", default=None, metavar="HH:MM-HH:MM",
                   help="a peak window (repeat; default 06:00-09:00 and 16:00-19:00)")
    p.add_argument("--service-scale", type=number_list, default=[], metavar="F,...",
                   help="uniform thinning (<1) or densifying (>1) of every service day run")
    add_run_args(p)
    add_sweep_args(p, "out/whatif_headway")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.whatif.derive import DEFAULT_PEAKS, parse_peak
    from netsim.whatif.studies import headway_study
    peaks = [parse_peak(x) for x in args.peak] if args.peak else list(DEFAULT_PEAKS)
    res = headway_study(args.timetable, sweep_options(args), peak_headways_min=args.peak_headway_min,
                        service_scales=args.service_scale, peaks=peaks, opts=run_options(args))
    print_study(res, COLUMNS)
    return 0
