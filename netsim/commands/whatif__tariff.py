"""``netsim whatif tariff --tariff-scale 1.0,1.2,...``: every energy rate x F, WESS siting
re-optimised per scenario (paper mode, or network mode on one shared simulation)."""

from __future__ import annotations

from netsim.commands._whatif_args import (add_economics_args, add_sweep_args, economics_options,
                                          number_list, print_study, sweep_options)

COLUMNS = ("sites", "n_units", "net_benefit_usd_per_year", "predicted_net_benefit_usd_per_year",
           "simulated_net_benefit_usd_per_year", "wess_cost_usd_per_year")


def register(sub) -> None:
    p = sub.add_parser("tariff", help="what if electricity rates rise (Table 5.11)")
    p.add_argument("--tariff-scale", type=number_list, required=True, metavar="F,...",
                   help="factors on every energy rate (1.2 = +20 %%)")
    add_economics_args(p)
    add_sweep_args(p, "out/whatif_tariff")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.whatif.studies import economics_study
    res = economics_study("tariff", economics_options(args), sweep_options(args), scales=args.tariff_scale)
    print_study(res, COLUMNS)
    return 0
