"""Braking and accelerating trains close to a WESS (both backends).

A braking train a few metres from a WESS holding its charge threshold is the hardest
case of the solver: two voltage clamps 40 V apart across ~0.1 mOhm, a WESS that is
power- or energy-limited, and a busbar with no other receiver (its diode substations
block, the network is an island).  The physical solution has the WESS at its charge
threshold if it can take the surplus, else at its charge limit with its voltage
floating and the train clamped at its maximum voltage, burning the rest.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.power.conftest import babylon_recorded
from power import WessConfig, build_network, check_invariants, with_wess
from power.solver import CLAMP_DROOP_OHM
from tests.power.conftest import wess_dict

DROOP = CLAMP_DROOP_OHM
V_MAX = 900.0
V_CH, V_DIS = 860.0, 780.0
SOC_MIN, SOC_MAX = 0.1, 0.9
# (Newton's tolerance is 1e-8 V; at kA that is ~1e-5 W of line loss, which against a
# line loss of a few kW is a relative 1e-8, so the invariants are checked at 1e-8)
RTOL = 1e-8


def _net(backend, site_m, power_kw=2400.0, energy_kwh=40.0):
    w = wess_dict("W", site_m, energy_kwh, power_kw, 0.95, 0.9, SOC_MIN, SOC_MAX, 0.5,
                  V_CH, V_DIS)
    cfg = with_wess(babylon_recorded(), [WessConfig(**w)])
    return build_network(cfg, backend=backend)


def _check(net, res, soc, dt):
    """Every law of the solved snapshot: Kirchhoff, the trains' and the WESS's."""
    check_invariants(res).assert_ok(RTOL)
    v, i = res.train_voltage_v, res.train_current_a
    assert (v <= V_MAX + 1e-7).all()
    assert (res.burnt_w >= -1e-6).all() and (res.curtailed_w >= -1e-6).all()
    clamped = res.burnt_w > 1e-3
    # a train that burns part of its regeneration holds V_max (less its droop)
    np.testing.assert_allclose(v[clamped], V_MAX + DROOP * i[clamped], atol=1e-7)
    pc, pd = net.wess_available(np.array([soc]), dt)
    pw, vw, iw = res.wess_power_w[0], res.wess_voltage_v[0], res.current_a[-1]
    tol = 1e-3                                          # [W]
    assert -pd[0] - tol <= pw <= pc[0] + tol
    if tol < pw < pc[0] - tol:                          # charging below its limit: clamped
        assert vw == pytest.approx(V_CH + DROOP * iw, abs=1e-7)
    elif pw >= pc[0] - tol and pw > tol:                # at its charge limit: at or above
        assert vw >= V_CH - 1e-7
    elif -pd[0] + tol < pw < -tol:                      # discharging below its limit
        assert vw == pytest.approx(V_DIS + DROOP * iw, abs=1e-7)
    elif pw < -tol:                                     # at its discharge limit
        assert vw <= V_DIS + 1e-7
    else:                                               # idle: between the thresholds
        assert (V_DIS - 1e-7 if pd[0] > 0 else 0.0) <= vw <= (V_CH + 1e-7 if pc[0] > 0
                                                              else np.inf)
    assert SOC_MIN - 1e-12 <= res.soc[0] <= SOC_MAX + 1e-12


def test_braking_train_5_m_from_a_power_limited_wess_converges(backend):
    """The snapshot of the coupled run that failed (ConvergenceError after 203
    iterations): 3.2 MW of regeneration 5 m from a 2.4 MW WESS at its 860 V threshold,
    the Rockville Centre substation 0.2 m from the WESS."""
    net = _net(backend, 16576.2)
    soc, dt = 0.4324999999999999, 1.0
    res = net.solve(np.array([0]), np.array([16571.12664587721]),
                    np.array([-3211160.6087691784]), np.array([soc]), dt,
                    rating_w=np.array([8204419.0]))
    _check(net, res, soc, dt)
    assert not res.substation_conducting.any()          # an island
    # the WESS takes its 2.4 MW limit at a floating voltage above its threshold ...
    assert res.wess_power_w[0] == pytest.approx(2.4e6, rel=1e-9)
    assert V_CH < res.wess_voltage_v[0] < V_MAX
    # ... the train holds 900 V and burns what the WESS and the line cannot take
    assert res.regen_clamped[0]
    assert res.train_voltage_v[0] == pytest.approx(V_MAX + DROOP * res.train_current_a[0],
                                                   abs=1e-9)
    assert res.burnt_w[0] == pytest.approx(3211160.6087691784 - 2.4e6 - res.line_loss_w,
                                           rel=1e-9)
    assert 0.80e6 < res.burnt_w[0] < 0.82e6


def test_surplus_equal_to_the_wess_limit_within_the_line_losses(backend):
    """Braking 5.06 MW 1 m from the WESS, motoring 2.60 MW 426 m away: the surplus less
    the line losses (75 kW) is 2.383 MW, just under the 2.4 MW limit, so the WESS holds
    its threshold and nothing is burnt.  (Released to its limit on an unconverged
    iterate, the WESS could not come back and the active set cycled.)"""
    net = _net(backend, 15300.0)
    soc, dt = 0.1001, 0.5
    res = net.solve(np.array([0, 1]), np.array([14873.427616299345, 15299.011509993268]),
                    np.array([2602248.326283896, -5060076.810522857]), np.array([soc]), dt)
    _check(net, res, soc, dt)
    assert not res.substation_conducting.any()
    assert res.regen_burnt_w == pytest.approx(0.0, abs=1e-6)
    assert res.wess_voltage_v[0] == pytest.approx(V_CH + DROOP * res.current_a[-1], abs=1e-9)
    assert res.wess_power_w[0] == pytest.approx(5060076.810522857 - 2602248.326283896
                                                - res.line_loss_w, rel=1e-9)
    assert 2.37e6 < res.wess_power_w[0] < 2.4e6


@pytest.mark.parametrize("site", [16576.2, 15300.0])   # beside a substation / mid-section
def test_one_train_at_any_distance_from_a_wess(backend, site):
    """A braking or an accelerating train 0-500 m either side of a WESS, both tracks,
    with the WESS power- or energy-limited and its SoC at either end of its window."""
    net = _net(backend, site)
    n = 0
    for d in (0.0, 0.5, 1.0, 5.0, 20.0, 100.0, 500.0, -1.0, -5.0, -20.0, -100.0, -500.0):
        for p in (-0.3e6, -2.4e6, -3.2e6, -6e6, 1e6, 6e6):
            for soc in (SOC_MIN, SOC_MIN + 1e-4, 0.4325, SOC_MAX - 1e-4, SOC_MAX):
                for tr in (0, 1):
                    res = net.solve(np.array([tr]), np.array([site + d]), np.array([p]),
                                    np.array([soc]), 1.0)
                    _check(net, res, soc, 1.0)
                    n += 1
    assert n == 12 * 6 * 5 * 2


def test_wess_takes_all_it_can_then_the_train_burns_the_rest(backend):
    """Sweep of the offered power 5 m from the WESS: accepted regeneration grows with the
    offer until the WESS is at its limit; burning starts only then."""
    net = _net(backend, 15300.0)
    prev_w = 0.0
    for p in np.linspace(-0.2e6, -5e6, 25):
        res = net.solve(np.array([0]), np.array([15305.0]), np.array([p]),
                        np.array([0.5]), 1.0)
        _check(net, res, 0.5, 1.0)
        pw = res.wess_power_w[0]
        assert pw >= prev_w - 1e-6
        prev_w = pw
        if res.burnt_w[0] > 1e-3:
            assert pw == pytest.approx(2.4e6, rel=1e-9)
        else:
            assert pw < 2.4e6 + 1e-3
    assert prev_w == pytest.approx(2.4e6, rel=1e-9)


def test_clusters_of_trains_around_a_wess(backend):
    """2-6 trains within 500 m of a WESS (braking and accelerating, coincident positions,
    both tracks), the WESS with all SoC ends and ticks of 0.5-2 s."""
    rng = np.random.default_rng(7)
    nets = {s: _net(backend, s) for s in (16576.2, 15300.0)}
    socs = (SOC_MIN, SOC_MIN + 1e-4, 0.4325, SOC_MAX - 1e-4, SOC_MAX)
    for _ in range(300 if backend == "numba" else 100):
        site = float(rng.choice(list(nets)))
        n = int(rng.integers(2, 7))
        x = site + rng.choice([-1, 1], n) * rng.choice([0, 0, 1, 5, 20, 100, 300, 500], n) \
            * rng.random(n) ** 0.3
        tr = rng.integers(0, 2, n)
        p = np.where(rng.random(n) < 0.6, -rng.uniform(0.2e6, 6e6, n),
                     rng.uniform(0.2e6, 8e6, n))
        soc = float(rng.choice(socs))
        dt = float(rng.choice([0.5, 1.0, 2.0]))
        res = nets[site].solve(tr, x, p, np.array([soc]), dt)
        _check(nets[site], res, soc, dt)


def test_backends_agree_beside_a_wess():
    a, b = _net("numba", 16576.2), _net("numpy", 16576.2)
    rng = np.random.default_rng(11)
    for _ in range(40):
        n = int(rng.integers(1, 5))
        x = 16576.2 + rng.uniform(-300, 300, n)
        tr = rng.integers(0, 2, n)
        p = np.where(rng.random(n) < 0.6, -rng.uniform(0.2e6, 6e6, n),
                     rng.uniform(0.2e6, 8e6, n))
        soc = np.array([rng.choice([SOC_MIN, 0.5, SOC_MAX - 1e-4])])
        ra, rb = a.solve(tr, x, p, soc, 1.0), b.solve(tr, x, p, soc, 1.0)
        np.testing.assert_allclose(ra.train_voltage_v, rb.train_voltage_v, atol=1e-8)
        np.testing.assert_allclose(ra.wess_power_w, rb.wess_power_w, atol=1e-3)


def test_braking_train_far_from_three_wess_charges_the_nearest(backend):
    """One braking train near St. Albans with the three example WESS 6-19 km away: the
    nearest (Valley Stream) holds 860 V and takes what 40 V across 5.7 km of rail can
    carry (~0.56 MW); the train holds 900 V and burns the rest.  (A restart of the
    island at low voltage, meant for a deficit, once threw this surplus case away.)"""
    from power import load_wess
    cfg = with_wess(babylon_recorded(), load_wess("data/networks/babylon_wess_example.yaml"))
    net = build_network(cfg, backend=backend)
    res = net.solve(np.array([1]), np.array([5694.7176232]), np.array([-2713171.70272871]),
                    None, 1.0)
    check_invariants(res).assert_ok(RTOL)
    assert res.max_train_voltage_v <= V_MAX + 1e-7
    assert res.regen_clamped[0]
    assert res.wess_voltage_v[0] == pytest.approx(V_CH + DROOP * res.current_a[1], abs=1e-9)
    assert 0.5e6 < res.wess_power_w[0] < 0.6e6
    assert res.wess_power_w[1:].sum() < 1e3             # beyond it, (almost) no current
    assert res.regen_burnt_w + res.wess_power_w.sum() + res.line_loss_w == pytest.approx(
        2713171.70272871, rel=1e-9)
