"""A train that coasts to a standstill within the stop tolerance short of its stop arrives
(found by the optimiser's random cases, issue #14: before, it neither arrived nor stalled and
the run idled until its 4 h guard)."""

from __future__ import annotations

from netsim.driving import run_profile
from netsim.tps import DrivingPlan, PlanCommand
from optimise.profiles.cases import random_case


def test_coasting_uphill_to_a_halt_just_short_of_the_stop_arrives():
    c = random_case(4, (800.0, 10000.0))          # 8358.9 m, last grade +36.7 permille
    plan = DrivingPlan(target_speed_m_per_s=26.38888888888889, regen=False, commands=(
        PlanCommand(0.0, "power", 24.289772727272727), PlanCommand(2610.656447368421, "coast")))
    res = run_profile(c.tp, c.path, plan, 0.5, max_time_s=3000.0)
    assert res.run.arrived
    assert res.run.s == c.path.length_m
    assert res.running_time_s < 1500.0
