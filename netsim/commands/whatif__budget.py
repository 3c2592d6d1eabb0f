"""``netsim whatif budget --budget-usd 600000,...``: the budget on the annual WESS cost, WESS
siting re-optimised per budget (Table 5.12; paper mode, or network mode on one shared
simulation)."""

from __future__ import annotations

from netsim.commands._whatif_args import (add_economics_args, add_sweep_args, economics_options,
                                          number_list, print_study, sweep_options)
from netsim.commands.whatif__tariff import COLUMNS


def register(sub) -> None:
    p = sub.add_parser("budget", help="what if the WESS budget changes (Table 5.12)")
    p.add_argument("--budget-usd", type=number_list, required=True, metavar="B,...",
                   help="budgets on the ANNUAL WESS cost [USD/yr]")
    add_economics_args(p)
    add_sweep_args(p, "out/whatif_budget")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.whatif.studies import economics_study
    res = economics_study("budget", economics_options(args), sweep_options(args), budgets=args.budget_usd)
    print_study(res, COLUMNS)
    return 0
