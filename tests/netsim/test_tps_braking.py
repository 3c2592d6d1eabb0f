"""Braking commands and laws (issue #13 item 2): a target deceleration, the electric brake
alone, blended braking as a vehicle property, and their JSON form."""

import math
from dataclasses import replace

import pytest

from netsim import physics as ph
from netsim.driving import run_profile, scenario_plan
from netsim.tps import DrivingPlan, PlanCommand, SegmentRun
from optimise.profiles.plans import plan_from_dict, plan_to_dict, plan_key

from tests.netsim.bundled_cases import bundled_plans, line, vehicle


def _braking_train(ideal_train, **kw):
    """Constant-power electric braking all the way from 30 m/s to the brake's minimum speed:
    force and comfort limits out of reach (P_m / v_min = 1 MN < m_eff b_max), Davis A + B v."""
    base = dict(mass_kg=4.0e5, rotating_mass_factor=1.05, max_decel_m_per_s2=3.0,
                regen_max_power_w=1.6e6, regen_max_force_n=1e9, regen_min_speed_m_per_s=2.0,
                regen_efficiency=0.8, davis_a_n=5000.0, davis_b=300.0, max_speed_m_per_s=30.0)
    base.update(kw)
    return ideal_train(**base)


def _closed_form_regen_j(tp, v0, v1):
    """Electrical energy of braking from v0 to v1 at constant mechanical power P_m = P_e / eta_r
    against R = A + B v: m_eff v dv/dt = -(P_m + A v + B v^2), so the braking time is
    t = m_eff int_{v1}^{v0} v dv / (B v^2 + A v + P_m) (closed form, 4 B P_m > A^2) and the
    energy returned at the shoe is P_e t."""
    p, a, b, m = tp.regen_max_power_w / tp.regen_efficiency, tp.davis_a_n, tp.davis_b, tp.effective_mass_kg
    q = math.sqrt(4 * b * p - a * a)

    def prim(v):
        return math.log(b * v * v + a * v + p) / (2 * b) - a / (b * q) * math.atan((2 * b * v + a) / q)
    t = m * (prim(v0) - prim(v1))
    return tp.regen_max_power_w * t


@pytest.mark.parametrize("dt", [0.5, 1.0])
def test_electric_only_braking_from_30_m_per_s_matches_constant_power_closed_form(ideal_train, make_line, dt):
    tp = _braking_train(ideal_train)
    path = make_line(4000.0, [(0.0, 0.0)]).path("A", "B")
    res = run_profile(tp, path, DrivingPlan(target_speed_m_per_s=30.0, regen=True, braking="electric"), dt)
    t = res.run.totals
    want = _closed_form_regen_j(tp, 30.0, tp.regen_min_speed_m_per_s)
    assert t.regen_elec_j == pytest.approx(want, rel=5e-3)
    # friction only where the electric brake fades (below 2 m/s, and the step that slows
    # through it): 0.5 % of the braking work (1/2 m_eff v_min^2 is 0.44 %)
    friction = t.braking_work_j - t.regen_work_j
    assert 0.0 <= friction <= 0.01 * t.braking_work_j
    for r in res.run.records:
        assert r.e_regen_j <= tp.regen_max_power_w * r.dt * (1 + 1e-9)
    assert abs(res.summary()["stop_error_m"]) < 0.05
    # the service brake (comfort rate, 3 m/s^2) regenerates far less: friction takes the rest
    svc = run_profile(tp, path, DrivingPlan(target_speed_m_per_s=30.0, regen=True), dt).run.totals
    assert svc.regen_elec_j < 0.5 * t.regen_elec_j


def test_the_closed_form_is_not_the_kinetic_energy(ideal_train):
    """Guards the test above: with resistance the answer depends on the braking time."""
    tp = _braking_train(ideal_train)
    ke = 0.5 * tp.effective_mass_kg * (30.0 ** 2 - 2.0 ** 2) * tp.regen_efficiency
    assert _closed_form_regen_j(tp, 30.0, 2.0) < 0.95 * ke


def test_brake_command_at_a_target_rate_then_holds_the_speed(m7):
    path = line("babylon").path("JAM", "LYN")
    plan = DrivingPlan(commands=(PlanCommand(0.0, "power", 30.0),
                                 PlanCommand(4000.0, "brake", 15.0, decel_m_per_s2=0.5),
                                 PlanCommand(6000.0, "power", 25.0)), label="brake test")
    res = run_profile(m7, path, plan, 0.5)
    braking = [r for r in res.run.records if 4000.0 <= r.s < 6000.0 and r.regime == "brake"]
    assert braking and all(r.a == pytest.approx(-0.5, rel=1e-6) for r in braking)
    held = [r for r in res.run.records if 5000.0 < r.s < 6000.0]
    assert all(abs(r.v - 15.0) < 1e-6 for r in held)
    assert res.summary()["mechanical"]["energy_balance_error"] == pytest.approx(0.0, abs=1e-12)


def test_electric_only_command_uses_no_friction_and_respects_the_power_limit(m7):
    path = line("babylon").path("JAM", "LYN")
    plan = DrivingPlan(commands=(PlanCommand(0.0, "power", 30.0),
                                 PlanCommand(4000.0, "brake", 12.0, electric_only=True),
                                 PlanCommand(7000.0, "power", 25.0)))
    res = run_profile(m7, path, plan, 0.5)
    cmd = [r for r in res.run.records if 4000.0 <= r.s < 7000.0 and r.regime == "brake"]
    assert cmd
    for r in cmd:
        assert r.f_b - r.f_e <= 1e-6 * r.f_b                   # all electric
        assert r.e_regen_j <= m7.regen_max_power_w * r.dt * (1 + 1e-9)
    # at the power limit the regenerated power is the limit (high speed), not less
    assert max(r.e_regen_j / r.dt for r in cmd) == pytest.approx(m7.regen_max_power_w, rel=1e-6)


def test_unblended_vehicle_brakes_by_friction_when_the_electric_brake_cannot_give_all(m7):
    un = replace(m7, blended_braking=False)
    cap = ph.electric_brake_capacity_n(m7, 25.0)
    assert ph.electric_brake_force_n(un, 25.0, 0.9 * cap) == pytest.approx(0.9 * cap)
    assert ph.electric_brake_force_n(un, 25.0, 1.1 * cap) == 0.0
    assert ph.electric_brake_force_n(m7, 25.0, 1.1 * cap) == pytest.approx(cap)
    path = line("babylon").path("JAM", "SAB")
    svc = [run_profile(tp, path, DrivingPlan(regen=True), 0.5).run.totals.regen_elec_j for tp in (m7, un)]
    ele = [run_profile(tp, path, DrivingPlan(regen=True, braking="electric"), 0.5).run.totals.regen_elec_j
           for tp in (m7, un)]
    assert svc[1] < svc[0]                      # service rate: unblended loses the electric share
    # electric-only braking rarely needs blending (only where the 1 m braking curve asks a
    # little more than the capacity): the unblended train keeps most of it
    assert ele[1] > 0.95 * ele[0] and ele[1] > svc[1]


def test_scenario_iii_brakes_electrically_where_the_running_time_allows(m7):
    path = line("babylon").path("JAM", "LYN")
    flat = scenario_plan("III", m7, path, running_time_s=None)
    assert flat.plan.braking == "service"
    for slack in (1.01, 1.05):
        t = flat.running_time_s * slack
        res = scenario_plan("III", m7, path, running_time_s=t)
        assert res.running_time_s <= t + 1e-9
        assert res.net_energy_kwh < flat.net_energy_kwh
        assert res.plan.braking != "service"
    # without slack it is the flat-out run
    same = scenario_plan("III", m7, path, running_time_s=flat.running_time_s)
    assert same.net_energy_kwh == pytest.approx(flat.net_energy_kwh, rel=1e-12)


def test_brake_commands_and_laws_round_trip_through_json():
    plan = DrivingPlan(commands=(PlanCommand(0.0, "power", 30.0), PlanCommand(10.0, "brake", 12.0, 0.4),
                                 PlanCommand(20.0, "brake", 5.0, 0.0, True), PlanCommand(30.0, "coast")),
                       braking=0.7, label="x")
    assert plan_from_dict(plan_to_dict(plan)) == plan
    for law in ("electric", "service"):
        p = replace(plan, braking=law)
        assert plan_from_dict(plan_to_dict(p)) == p
    d = plan_to_dict(plan)
    assert set(d["commands"][0]) == {"start_m", "mode", "speed_m_per_s"}     # old commands unchanged
    for bad in ("gentle", -1.0, 0.0):
        with pytest.raises(ValueError):
            plan_from_dict({**d, "braking": bad})


def test_bad_brake_commands_are_refused(m7):
    path = line("babylon").path("JAM", "SAB")
    with pytest.raises(ValueError, match="decel_m_per_s2"):
        SegmentRun(m7, path, DrivingPlan(commands=(PlanCommand(0.0, "brake", 5.0),)))
    with pytest.raises(ValueError, match="braking"):
        SegmentRun(m7, path, DrivingPlan(braking="hard"))


def test_bundled_plans_load_as_before_and_keep_their_cache_keys():
    """Plans written before braking commands existed: service braking, same commands, and
    the same cache key (the train hash leaves the new vehicle field out at its default). The
    bundled plans now name the braking law the DP chose (issue #13); without the key a plan
    is a service-braking one."""
    for name, load, a, b, d in bundled_plans():
        plan = plan_from_dict(d)
        assert plan.braking == d.get("braking", "service") and plan.braking in ("service", "electric")
        assert plan_from_dict({k: v for k, v in d.items() if k != "braking"}).braking == "service"
        assert all(c.mode in ("power", "coast") and c.decel_m_per_s2 == 0.0 for c in plan.commands)
        assert plan_from_dict(plan_to_dict(plan)) == plan
    import json
    from tests.netsim.bundled_cases import ROOT
    f = next((ROOT / "data" / "plans").glob("JAM-LYN_*.json"))
    entry = json.loads(f.read_text())
    k = entry["key"]
    tp = vehicle("m7_10car", k["load"])
    key = plan_key(k["line"], line("babylon").path(k["origin"], k["destination"]), tp,
                   k["running_time_ds"] / 10.0, k["receptivity_milli"] / 1000.0, k["method"])
    assert key.train_hash == k["train_hash"]
    assert key.file_name() == f.name
    assert plan_key(k["line"], line("babylon").path("JAM", "LYN"), replace(tp, blended_braking=False),
                    50.0, 0.2).train_hash != k["train_hash"]


def test_electric_stopping_curve_down_a_grade_the_electric_brake_cannot_hold(ideal_train, make_line):
    """A 40 permille descent into the stop, an electric brake of 0.2 m/s^2 (grade force
    0.39 m/s^2): under the electric law alone the train would speed up, and the backward
    integration of the stopping curve took the root of a negative v^2 (a generated DP case,
    seed 1245, crashed in Curve.braking). There the friction brake blends in at the service
    rate: the curve falls monotonically to the stop, and a train following it stops at the
    platform with the electric brake taking what it can."""
    tp = _braking_train(ideal_train, regen_max_force_n=0.2 * 4.0e5 * 1.05, max_decel_m_per_s2=0.8)
    path = make_line(3000.0, [(0.0, 0.0), (1500.0, -40.0)]).path("A", "B")
    res = run_profile(tp, path, DrivingPlan(target_speed_m_per_s=25.0, regen=True, braking="electric"), 0.5)
    curve = res.run.curves.curves[0]
    assert all(b <= a for a, b in zip(curve.v2, curve.v2[1:])) and curve.v2[-1] == 0.0
    # on the descent the curve's slope is the service rate's, not the electric brake's
    g = ph.grade_force_n(tp, -0.04) / tp.effective_mass_kg
    k = len(curve.v2) // 2
    assert (curve.v2[k - 1] - curve.v2[k]) / (2 * curve.h) > -g
    assert abs(res.summary()["stop_error_m"]) < 0.05
    t = res.run.totals
    assert 0.0 < t.regen_work_j < t.braking_work_j
