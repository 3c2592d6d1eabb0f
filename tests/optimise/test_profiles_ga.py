"""The seed's GA baseline, and the DP never worse than it at the same running time."""

from __future__ import annotations

import pytest

from netsim.line import load_line
from netsim.foundation.paths import bundled_file
from netsim.vehicle import load_vehicle, train_params
from optimise.profiles import optimise_dp, optimise_ga
from optimise.profiles.theory import davis_train, flat_line

M7 = bundled_file("vehicles", "m7_10car.yaml")
KC = bundled_file("vehicles", "kim_chien_6car.yaml")


def _case(name):
    if name == "jam_eny":
        return train_params(load_vehicle(M7), "peak"), load_line(bundled_file("lines", "jamaica_eny.yaml")).path("JAM", "ENY")
    if name == "babylon_sab_vsm":
        return train_params(load_vehicle(M7), "offpeak"), load_line(bundled_file("lines", "babylon.yaml")).path("SAB", "VSM")
    if name == "kim_chien_convex":
        return train_params(load_vehicle(KC)), load_line(bundled_file("lines", "kim_chien_convex.yaml")).path("A", "B")
    return davis_train(), flat_line(6000.0).path("A", "B")


# (case, running time [s], receptivity); the DP gains over the GA are listed in docs/validation.md
CASES = [("jam_eny", 400.0, 1.0), ("jam_eny", 340.0, 0.0), ("babylon_sab_vsm", 290.0, 0.5),
         ("kim_chien_convex", 170.0, 0.0), ("flat", 300.0, 1.0)]


@pytest.mark.parametrize("case,T,rec", CASES)
def test_dp_no_worse_than_ga(case, T, rec):
    tp, path = _case(case)
    ga = optimise_ga(tp, path, T, rec)
    dp = optimise_dp(tp, path, T, rec)
    assert dp.running_time_s <= T + 1e-9
    assert ga.running_time_s <= T + 1e-9          # the GA's answer is on time
    assert dp.net_energy_kwh <= ga.net_energy_kwh + 1e-9, (dp.net_energy_kwh, ga.net_energy_kwh)


def test_ga_is_deterministic_with_its_seed_and_configured_as_the_seed():
    tp, path = _case("flat")
    a = optimise_ga(tp, path, 300.0, 1.0)
    b = optimise_ga(tp, path, 300.0, 1.0)
    assert a.net_energy_kwh == b.net_energy_kwh
    assert a.plan == b.plan
    cfg = a.info["config"]
    assert (cfg["population"], cfg["generations"], cfg["crossover_probability"],
            cfg["mutation_probability"], cfg["mutation_rate"], cfg["stall_generations"]) == (10, 20, 0.8, 0.1, 0.01, 8)
    hist = a.info["best_per_generation"]
    assert 1 <= len(hist) <= 20
    best = [h["best_cost"] for h in hist]
    assert all(y <= x + 1e-12 for x, y in zip(best, best[1:]))     # elitism: never worse
