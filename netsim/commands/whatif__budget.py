"""``netsim whatif budget --budget-usd 600000,...``: the budget on the annual WESS cost, WESS
siting re-optimised per budget (Table 5.12; paper mode, or network mode on one shared
simulation)."""

from __future__ import annotations

from netsim.commands._whatif_args import economics_command

register = economics_command(
    "budget", "what if the WESS budget changes (Table 5.12)",
    ("--budget-usd", "budgets", dict(required=True, metavar="B,...",
                  help="budgets on the ANNUAL WESS cost [USD/yr]")),
)
