"""Integration converges: the default tick against 0.01 s, and every stop on its platform."""

import pytest

from netsim.driving import DEFAULT_DT_S, kim_chien_plan, run_profile, scenario_plan
from netsim.line import load_line

CASES = [("jamaica_eny", "JAM", "ENY", "I"), ("jamaica_eny", "JAM", "ENY", "III"),
         ("babylon", "RVC", "BWN", "III"), ("babylon", "LYN", "JAM", "III")]


def _metrics(res):
    s = res.summary()
    return (s["running_time_s"], s["traction_energy_kwh"], s["regenerated_energy_kwh"])


@pytest.mark.parametrize("line_name,a,b,scenario", CASES)
def test_default_tick_within_half_percent_of_fine_tick(m7, line_name, a, b, scenario):
    path = load_line(f"data/lines/{line_name}.yaml").path(a, b)
    coarse = scenario_plan(scenario, m7, path, running_time_s=None, dt_s=DEFAULT_DT_S)
    fine = scenario_plan(scenario, m7, path, running_time_s=None, dt_s=0.01)
    for c, f in zip(_metrics(coarse), _metrics(fine)):
        assert c == pytest.approx(f, rel=5e-3, abs=1e-9)
    for r in (coarse, fine):
        assert abs(r.summary()["stop_error_m"]) < 0.05


@pytest.mark.parametrize("control", ["TC1", "TC2", "TC3"])
def test_kim_chien_controls_converge(kc6, control):
    path = load_line("data/lines/kim_chien_convex.yaml").path("A", "B")
    plan = kim_chien_plan(control, "convex")
    coarse, fine = run_profile(kc6, path, plan, DEFAULT_DT_S), run_profile(kc6, path, plan, 0.01)
    assert coarse.running_time_s == pytest.approx(fine.running_time_s, rel=5e-3)
    assert coarse.summary()["traction_energy_kwh"] == pytest.approx(
        fine.summary()["traction_energy_kwh"], rel=5e-3)
    assert abs(coarse.summary()["stop_error_m"]) < 0.05


def test_coasting_for_a_running_time_converges(m7):
    path = load_line("data/lines/jamaica_eny.yaml").path("JAM", "ENY")
    coarse = scenario_plan("II", m7, path, running_time_s=305.0, dt_s=DEFAULT_DT_S)
    fine = scenario_plan("II", m7, path, running_time_s=305.0, dt_s=0.05)
    assert coarse.running_time_s == pytest.approx(305.0, abs=0.5)
    assert coarse.summary()["traction_energy_kwh"] == pytest.approx(
        fine.summary()["traction_energy_kwh"], rel=5e-3)
