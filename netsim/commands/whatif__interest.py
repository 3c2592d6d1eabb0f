"""``netsim whatif interest --interest-rate 0.02,...,0.12 --tariff-scale 1.0,...,1.8``: the grid
of Figs. 5.13 and 5.14, WESS siting re-optimised per cell (paper mode, or network mode on one
shared simulation)."""

from __future__ import annotations

from netsim.commands._whatif_args import economics_command

register = economics_command(
    "interest", "what if interest rates (and tariffs) change (Figs. 5.13, 5.14)",
    ("--interest-rate", "rates", dict(required=True, metavar="R,...",
                  help="interest rates as fractions (0.02 = 2 %%)")),
    ("--tariff-scale", "tariff_scales", dict(default=[1.0], metavar="F,...",
                  help="factors on every energy rate (default 1)")),
)
