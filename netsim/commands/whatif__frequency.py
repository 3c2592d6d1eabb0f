"""``netsim whatif frequency --frequency-scale 0.6,...,1.4``: trains x F, WESS siting
re-optimised per scenario (paper mode: train counts x F; network mode: a service-scaled
timetable simulated per scenario)."""

from __future__ import annotations

from netsim.commands._whatif_args import (add_economics_args, add_sweep_args, economics_options,
                                          number_list, print_study, sweep_options)

COLUMNS = ("sites", "n_units", "net_benefit_usd_per_year", "predicted_net_benefit_usd_per_year",
           "simulated_net_benefit_usd_per_year", "wess_cost_usd_per_year")


def register(sub) -> None:
    p = sub.add_parser("frequency", help="what if trains run more or less often (Fig. 5.12)")
    p.add_argument("--frequency-scale", type=number_list, required=True, metavar="F,...",
                   help="factors on the number of trains (1.1 = 10 %% more)")
    add_economics_args(p)
    add_sweep_args(p, "out/whatif_frequency")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.whatif.studies import economics_study
    res = economics_study("frequency", economics_options(args), sweep_options(args),
                          scales=args.frequency_scale)
    print_study(res, COLUMNS)
    return 0
