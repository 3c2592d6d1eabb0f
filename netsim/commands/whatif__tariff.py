"""``netsim whatif tariff --tariff-scale 1.0,1.2,...``: every energy rate x F, WESS siting
re-optimised per scenario (paper mode, or network mode on one shared simulation)."""

from __future__ import annotations

from netsim.commands._whatif_args import economics_command

register = economics_command(
    "tariff", "what if electricity rates rise (Table 5.11)",
    ("--tariff-scale", "scales", dict(required=True, metavar="F,...",
                  help="factors on every energy rate (1.2 = +20 %%)")),
)
