"""The plans shipped in data/plans cover every on-time leg of the bundled 2022 timetable, so
the README's first command computes none. (Changing the M7 file or the line changes the keys:
regenerate with `netsim plans timetables/babylon_2022.csv --out data/plans`.)"""

import pytest

from netsim.line import load_line
from netsim.plancache import needed_plans
from netsim.runner import BUNDLED_PLANS, NETWORK_PLAN_RECEPTIVITY, VehicleBook
from netsim.timetable import load_timetable
from optimise.profiles.plans import plan_key


@pytest.mark.parametrize("receptivity", [NETWORK_PLAN_RECEPTIVITY, 1.0])
def test_bundled_plans_cover_the_2022_timetable(receptivity):
    line = load_line("data/lines/babylon.yaml")
    tt = load_timetable("timetables/babylon_2022.csv", line)
    needed = list(needed_plans(tt, line, VehicleBook("data/vehicles/m7_10car.yaml")))
    missing = [f"{p.origin}-{p.destination} {tp.load} {t} s" for tp, p, t in needed
               if not (BUNDLED_PLANS / plan_key(line.name, p, tp, t, receptivity).file_name()).exists()]
    assert len(needed) > 20
    assert not missing, f"{len(missing)} of {len(needed)} plans missing: {missing[:5]}"
