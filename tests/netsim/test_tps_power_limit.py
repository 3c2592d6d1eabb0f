"""The power drawn never exceeds the rating (issue #13 item 1).

The kernel's step makes the power limit bind on the step's energy, so over every step (and
so over every tick) the traction power at the shoe is at most the rating, and at most the
supply's cap when one is given. Checked on every bundled profile: scenarios I-III and the
train controls TC1-TC3 on every bundled segment, and every bundled DP plan; and on generated
trains, grades and ticks."""

from dataclasses import replace

import pytest
import numpy as np

from netsim.driving import SCENARIOS, kim_chien_plan, run_profile, scenario_plan
from netsim.tps import DrivingPlan, SegmentRun
from optimise.profiles.plans import plan_from_dict

from tests.netsim.bundled_cases import KC_ALIGNMENTS, bundled_plans, line, resolve, segments, vehicle

REL = 1e-9


def _assert_within_rating(records, tp, cap_w=None):
    limit = tp.max_power_w if cap_w is None else min(cap_w, tp.max_power_w)
    worst = 0.0
    for r in records:
        if r.dt > 0:
            assert r.e_trac_j <= limit * r.dt * (1 + REL) + 1e-9, (r.t, r.s, r.e_trac_j / r.dt)
            worst = max(worst, r.e_trac_j / r.dt)
    return worst / limit


@pytest.mark.parametrize("case", segments(loads=("peak",)), ids=lambda c: c[0])
def test_scenarios_never_draw_above_the_rating(case):
    _, veh, seg = case
    tp, path = resolve(veh, seg)
    worst = 0.0
    for sc in SCENARIOS:
        flat = scenario_plan("I", tp, path, running_time_s=None)
        res = scenario_plan(sc, tp, path, running_time_s=flat.running_time_s * 1.08 if sc == "II" else None)
        worst = max(worst, _assert_within_rating(res.run.records, tp))
    # the rating binds somewhere (else this test could not fail)
    assert worst > 0.999


@pytest.mark.parametrize("alignment", KC_ALIGNMENTS)
@pytest.mark.parametrize("control", ["TC1", "TC2", "TC3"])
def test_controls_never_draw_above_the_rating(control, alignment):
    tp = vehicle("kim_chien_6car", "peak")
    path = line(f"kim_chien_{alignment}").path("A", "B")
    res = run_profile(tp, path, kim_chien_plan(control, alignment), 0.5)
    assert _assert_within_rating(res.run.records, tp) > 0.999


def test_bundled_plans_never_draw_above_the_rating():
    worst = 0.0
    for name, load, a, b, plan in bundled_plans():
        tp = vehicle("m7_10car", load)
        res = run_profile(tp, line("babylon").path(a, b), plan_from_dict(plan), 0.5)
        worst = max(worst, _assert_within_rating(res.run.records, tp))
    assert worst > 0.999


@pytest.mark.parametrize("tick", [0.5, 1.0])
def test_every_tick_within_the_supply_cap(tick):
    """The multi-train simulation steps whole ticks with a cap from the supply."""
    tp = vehicle("m7_10car", "peak")
    path = line("babylon").path("JAM", "LYN")
    for cap in (2.0e6, 5.0e6, None):
        run = SegmentRun(tp, path, DrivingPlan(regen=True), record=True)
        limit = tp.max_power_w if cap is None else cap
        while not run.arrived:
            e0 = run.totals.traction_elec_j
            used = run.advance(tick, cap)
            assert run.totals.traction_elec_j - e0 <= limit * used * (1 + REL) + 1e-9
        _assert_within_rating(run.records, tp, cap)


_RNG = np.random.default_rng(13)
GENERATED = [dict(power_mw=float(_RNG.uniform(0.5, 20.0)), grade_permille=float(_RNG.uniform(-25.0, 25.0)),
                  dt=float(_RNG.uniform(0.05, 2.0)), mu0=float(_RNG.uniform(0.12, 0.4))) for _ in range(30)]


@pytest.mark.parametrize("case", GENERATED, ids=lambda c: "P{power_mw:.1f}MW_g{grade_permille:.0f}_dt{dt:.2f}".format(**c))
def test_generated_trains_never_draw_above_the_rating(make_line, case):
    """Generated cases (seeded): rating, grade, tick and adhesion drawn at random."""
    tp = replace(vehicle("m7_10car", "peak"), max_power_w=case["power_mw"] * 1e6, mu0=case["mu0"])
    path = make_line(3000.0, [(0.0, 0.0), (800.0, case["grade_permille"])], 120.0).path("A", "B")
    res = run_profile(tp, path, DrivingPlan(regen=True), case["dt"])
    _assert_within_rating(res.run.records, tp)
    assert res.summary()["mechanical"]["energy_balance_error"] == pytest.approx(0.0, abs=1e-9)
    assert abs(res.summary()["stop_error_m"]) < 0.05
