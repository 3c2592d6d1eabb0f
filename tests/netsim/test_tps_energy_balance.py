"""Every profile's mechanical ledger closes: traction work = change of kinetic energy
(rotating mass included) + resistance work + change of potential energy + braking work;
the braking work splits into electric and friction, and the regenerated electrical energy is
the electric braking work times the regeneration efficiency."""

import pytest

from netsim.driving import run_profile, scenario_plan
from netsim.line import load_line
from netsim.tps import DrivingPlan, SegmentRun
from netsim.foundation.units import G_M_PER_S2, J_PER_KWH


@pytest.mark.parametrize("line_name,a,b,plan", [
    ("jamaica_eny", "JAM", "ENY", DrivingPlan(regen=True)),
    ("jamaica_eny", "JAM", "ENY", DrivingPlan(coast_start_m=2500.0, regen=True)),
    ("babylon", "SAB", "VSM", DrivingPlan(coast_end_speed_m_per_s=20.0, regen=True)),
    ("babylon", "SFD", "JAM", DrivingPlan(target_speed_m_per_s=25.0, regen=True)),
])
def test_mechanical_ledger_closes(m7, line_name, a, b, plan):
    path = load_line(f"data/lines/{line_name}.yaml").path(a, b)
    res = run_profile(m7, path, plan, 0.5)
    t = res.run.totals
    pe = m7.mass_kg * G_M_PER_S2 * (path.elevation_m(path.length_m) - path.elevation_m(0))
    rhs = t.resistance_work_j + pe + t.braking_work_j
    assert t.traction_work_j == pytest.approx(rhs, rel=5e-3)
    assert abs(res.summary()["mechanical"]["energy_balance_error"]) < 5e-3
    assert t.regen_elec_j == pytest.approx(t.regen_work_j * m7.regen_efficiency, rel=1e-12)
    assert 0 <= t.regen_work_j <= t.braking_work_j
    assert t.traction_elec_j == pytest.approx(t.traction_work_j / m7.traction_efficiency, rel=1e-12)


def test_ledger_closes_mid_run_with_kinetic_energy(m7):
    """Part-way through a run the kinetic energy term is not zero."""
    path = load_line("data/lines/jamaica_eny.yaml").path("JAM", "ENY")
    run = SegmentRun(m7, path, DrivingPlan(regen=True))
    for _ in range(120):
        run.advance(0.5)
    t = run.totals
    ke = 0.5 * m7.effective_mass_kg * run.v ** 2
    pe = m7.mass_kg * G_M_PER_S2 * path.elevation_m(run.s)
    assert run.v > 10
    assert t.traction_work_j == pytest.approx(ke + t.resistance_work_j + pe + t.braking_work_j, rel=5e-3)


def test_electric_power_at_the_shoe(m7):
    res = scenario_plan("III", m7, load_line("data/lines/jamaica_eny.yaml").path("JAM", "ENY"),
                        running_time_s=None)
    arr = res.arrays()
    s = res.summary()
    # the cumulative energy column ends at the net energy, auxiliaries included
    assert arr["energy_kwh"][-1] == pytest.approx(s["net_energy_kwh"], rel=1e-9)
    assert (arr["power_w"] < 0).any() and (arr["power_w"] > 0).any()
    assert s["auxiliary_energy_kwh"] == pytest.approx(
        m7.auxiliary_power_w * s["running_time_s"] / J_PER_KWH, rel=1e-9)


def test_regeneration_respects_its_limits(m7):
    res = scenario_plan("III", m7, load_line("data/lines/jamaica_eny.yaml").path("JAM", "ENY"),
                        running_time_s=None)
    for r in res.run.records:
        assert r.f_e <= m7.regen_max_force_n + 1e-6
        assert r.e_regen_j <= m7.regen_max_power_w * r.dt * (1 + 1e-9)
        if r.v < m7.regen_min_speed_m_per_s:
            assert r.f_e == 0.0
        assert r.a >= -m7.max_decel_m_per_s2 * (1 + 1e-4)     # comfort limit while braking
        assert r.a <= m7.max_accel_m_per_s2 * (1 + 1e-4)
        assert r.v <= 33.0 + 1e-9
