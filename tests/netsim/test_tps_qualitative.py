"""The seeds' qualitative results hold on their own inputs."""

from dataclasses import replace

import pytest

from netsim.driving import kim_chien_plan, run_profile, scenario_plan
from netsim.line import load_line
from netsim.tps import DrivingPlan

ALIGN = ("level", "convex", "concave")


@pytest.fixture(scope="module")
def paths():
    return {a: load_line(f"data/lines/kim_chien_{a}.yaml").path("A", "B") for a in ALIGN}


def test_fig8_convex_alignment_uses_least_energy(kc6, paths):
    """000 Fig. 8: the least energy is TC3 on the convex (dipped) alignment and the most TC1
    on the concave one; with coasting (TC2, TC3) convex beats level beats concave. (TC1 holds
    V_M down the dip by braking, so on convex it is not below level: the paper's figure does
    not claim it is.)"""
    energy = {(c, a): run_profile(kc6, paths[a], kim_chien_plan(c, a)).summary()["traction_energy_kwh"]
              for c in ("TC1", "TC2", "TC3") for a in ALIGN}
    for c in ("TC2", "TC3"):
        assert energy[(c, "convex")] < energy[(c, "level")] < energy[(c, "concave")]
    assert max(energy, key=energy.get) == ("TC1", "concave")
    assert min(energy, key=energy.get) == ("TC3", "convex")


@pytest.mark.parametrize("alignment", ["level", "convex"])
def test_fig9_earlier_coasting_less_energy_more_time(kc6, paths, alignment):
    results = [run_profile(kc6, paths[alignment], DrivingPlan(105 / 3.6, coast_start_m=x, regen=False))
               for x in (1400.0, 1800.0, 2200.0, 2600.0)]
    energies = [r.summary()["traction_energy_kwh"] for r in results]
    times = [r.running_time_s for r in results]
    assert energies == sorted(energies)             # later coasting -> more energy
    assert times == sorted(times, reverse=True)     # ... and less time


def test_fig6_higher_efficiency_less_energy(kc6, paths):
    e = [run_profile(replace(kc6, traction_efficiency=eta), paths["level"],
                     kim_chien_plan("TC2", "level")).summary()["traction_energy_kwh"]
         for eta in (0.78, 0.82, 0.85)]
    assert e[0] > e[1] > e[2]


def test_allen_scenarios_on_jamaica_east_new_york(m7):
    """001 Table 5.2: III has the running time of I and less net energy; II uses less energy
    and more time than I."""
    path = load_line("data/lines/jamaica_eny.yaml").path("JAM", "ENY")
    s1 = scenario_plan("I", m7, path, running_time_s=None).summary()
    s3 = scenario_plan("III", m7, path, running_time_s=None).summary()
    s2 = scenario_plan("II", m7, path, running_time_s=s1["running_time_s"] + 20).summary()
    assert s3["running_time_s"] == pytest.approx(s1["running_time_s"], abs=1e-9)
    assert s3["net_traction_energy_kwh"] < s1["net_traction_energy_kwh"]
    assert s3["regenerated_energy_kwh"] > 0 and s1["regenerated_energy_kwh"] == 0
    assert s2["traction_energy_kwh"] < s1["traction_energy_kwh"]
    assert s1["running_time_s"] < s2["running_time_s"] <= s1["running_time_s"] + 20.5
