"""``netsim whatif interest --interest-rate 0.02,...,0.12 --tariff-scale 1.0,...,1.8``: the grid
of Figs. 5.13 and 5.14, WESS siting re-optimised per cell (paper mode, or network mode on one
shared simulation)."""

from __future__ import annotations

from netsim.commands._whatif_args import (add_economics_args, add_sweep_args, economics_options,
                                          number_list, print_study, sweep_options)
from netsim.commands.whatif__tariff import COLUMNS


def register(sub) -> None:
    p = sub.add_parser("interest", help="what if interest rates (and tariffs) change (Figs. 5.13, 5.14)")
    p.add_argument("--interest-rate", type=number_list, required=True, metavar="R,...",
                   help="interest rates as fractions (0.02 = 2 %%)")
    p.add_argument("--tariff-scale", type=number_list, default=[1.0], metavar="F,...",
                   help="factors on every energy rate (default 1)")
    add_economics_args(p)
    add_sweep_args(p, "out/whatif_interest")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.whatif.studies import economics_study
    res = economics_study("interest", economics_options(args), sweep_options(args),
                          rates=args.interest_rate, tariff_scales=args.tariff_scale)
    print_study(res, COLUMNS)
    return 0
