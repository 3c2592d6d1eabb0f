"""Closed form of the five-regime control, Kim & Chien (000) Eq. 21-27.

With power and adhesion unlimited and no resistance, every regime has a constant rate:
acceleration a (comfort), 1st coast c1 on a down-grade, cruise at V_M, 2nd coast c2 on an
up-grade, braking b (comfort). The line is built so that the 1st coast ends exactly at V_M
and the 2nd coast meets the braking curve; the simulated regime times and distances must
match Eq. 22-27 within 0.1 %.
"""

import math

import pytest

from netsim.driving import run_profile
from netsim.tps import DrivingPlan
from netsim.foundation.units import G_M_PER_S2



def _rate(grade_tan: float, rho: float) -> float:
    return G_M_PER_S2 * grade_tan / math.sqrt(1 + grade_tan ** 2) / rho


@pytest.mark.parametrize("dt", [0.5, 1.0])
def test_regime_times_and_distances_match_eq_21_27(dt, ideal_train, make_line):
    tp = ideal_train()
    a, b, rho = tp.max_accel_m_per_s2, tp.max_decel_m_per_s2, tp.rotating_mass_factor
    v_c1, v_m = 15.0, 25.0
    c1 = _rate(0.04, rho)          # gained per second coasting down 4 %
    c2 = _rate(0.03, rho)          # lost per second coasting up 3 %
    S, x_c2 = 3000.0, 2400.0
    s_a = v_c1 ** 2 / (2 * a)                                   # Eq. 24a
    s_c1 = (v_m ** 2 - v_c1 ** 2) / (2 * c1)                    # Eq. 24b
    # 2nd coast from x_c2 meets the braking curve at V_b
    s_b_start = (2 * b * S - v_m ** 2 - 2 * c2 * x_c2) / (2 * b - 2 * c2)
    v_b = math.sqrt(2 * b * (S - s_b_start))
    line = make_line(S, [(0.0, 0.0), (s_a, -40.0), (s_a + s_c1, 0.0), (x_c2, 30.0)])
    plan = DrivingPlan(target_speed_m_per_s=v_m, coast1_speed_m_per_s=v_c1, coast_start_m=x_c2,
                       regen=False)
    res = run_profile(tp, line.path("A", "B"), plan, dt)
    t = res.run.totals
    # Eq. 22a-e (SI: the 1.47 mph -> ft/s factor drops out)
    t_a, t_c1, t_c2, t_b = v_c1 / a, (v_m - v_c1) / c1, (v_m - v_b) / c2, v_b / b
    s_c2 = 0.5 * (v_m + v_b) * t_c2                              # Eq. 24d
    s_bk = 0.5 * b * t_b ** 2                                    # Eq. 24e
    s_v = S - (s_a + s_c1 + s_c2 + s_bk)                         # Eq. 26
    t_v = s_v / v_m                                              # Eq. 22c
    # Eq. 27 gives the same cruise time from the rates alone
    t_v27 = (S / v_m - v_m / 2 * (1 / c1 + 1 / c2) - v_c1 ** 2 / (2 * v_m) * (1 / a - 1 / c1)
             - v_b ** 2 / (2 * v_m) * (1 / b - 1 / c2))
    assert t_v27 == pytest.approx(t_v, rel=1e-9)
    expected_t = {"accelerate": t_a, "coast1": t_c1, "cruise": t_v, "coast": t_c2, "brake": t_b}
    expected_s = {"accelerate": s_a, "coast1": s_c1, "cruise": s_v, "coast": s_c2, "brake": s_bk}
    for regime, want in expected_t.items():
        assert t.regime_time_s[regime] == pytest.approx(want, rel=1e-3), regime
    for regime, want in expected_s.items():
        assert t.regime_dist_m[regime] == pytest.approx(want, rel=1e-3), regime
    # Eq. 21/23: total running time
    assert res.running_time_s == pytest.approx(sum(expected_t.values()), rel=1e-3)
    assert abs(res.run.s - S) < 0.05
