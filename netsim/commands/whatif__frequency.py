"""``netsim whatif frequency --frequency-scale 0.6,...,1.4``: trains x F, WESS siting
re-optimised per scenario (paper mode: train counts x F; network mode: a service-scaled
timetable simulated per scenario)."""

from __future__ import annotations

from netsim.commands._whatif_args import economics_command

register = economics_command(
    "frequency", "what if trains run more or less often (Fig. 5.12)",
    ("--frequency-scale", "scales", dict(required=True, metavar="F,...",
                  help="factors on the number of trains (1.1 = 10 %% more)")),
)
