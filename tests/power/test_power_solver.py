"""The nodal solver: closed forms, Kirchhoff, element limits, ledger (both backends)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netsim.foundation.errors import ConvergenceError
from power import WessConfig, build_network, check_invariants, load_network, with_wess
from power import load_wess as power_wess
from power.results import ledger_terms
from power.solver import CLAMP_DROOP_OHM
from tests.power.conftest import make_cfg, net_of, wess_dict

E, RS = 820.0, 0.025
DROOP = CLAMP_DROOP_OHM
R_PER_M = (0.014 + 0.0075) / 1000.0


def closed_form_v(e, p, g):
    """V = (E + sqrt(E^2 - 4 P / G)) / 2: a constant-power load P behind (E, 1/G)."""
    return (e + math.sqrt(e * e - 4.0 * p / g)) / 2.0


def one(net, track, x, p, soc=None, dt=1.0):
    res = net.solve(np.array(track), np.array(x, float), np.array(p, float), soc, dt)
    check_invariants(res).assert_ok(1e-9)
    return res


# ---------------------------------------------------------------- closed forms
def test_midpoint_train_two_tracks_matches_closed_form(backend):
    L = 2500.0
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], tracks=2, line=(0, L)), backend)
    p = 3.0e6
    res = one(net, [0], [L / 2], [p])
    # identical substations and a train in the middle: V_a = V_b, so the other track
    # carries nothing and each side is E behind Rs + r L/2
    g = 2.0 / (RS + R_PER_M * L / 2)
    v = closed_form_v(E, p, g)
    assert res.train_voltage_v[0] == pytest.approx(v, rel=1e-9)
    assert res.granted_power_w[0] == pytest.approx(p, rel=1e-9)


@pytest.mark.parametrize("frac", [0.1, 0.37, 0.8])
def test_off_centre_train_single_track_matches_closed_form(backend, frac):
    L = 3000.0
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], tracks=1, line=(0, L)), backend)
    x, p = frac * L, 2.0e6
    res = one(net, [0], [x], [p])
    g = 1.0 / (RS + R_PER_M * x) + 1.0 / (RS + R_PER_M * (L - x))
    assert res.train_voltage_v[0] == pytest.approx(closed_form_v(E, p, g), rel=1e-9)


def test_off_centre_two_tracks_matches_hand_thevenin(backend):
    """Two tracks paralleled at both busbars: Thevenin from an independent 3-node analysis."""
    L, x, p = 2000.0, 500.0, 2.5e6
    e_a, e_b = 830.0, 810.0           # unequal no-load voltages
    net = net_of(make_cfg([(0, e_a, RS, True), (L, e_b, RS, True)], tracks=2, line=(0, L)),
                 backend)
    res = one(net, [0], [x], [p])
    # nodes: A, B busbars, T train; branches A-T, T-B (track 0), A-B (track 1)
    ga, gb = 1 / RS, 1 / RS
    g1, g2, g3 = 1 / (R_PER_M * x), 1 / (R_PER_M * (L - x)), 1 / (R_PER_M * L)
    y = np.array([[ga + g1 + g3, -g3, -g1], [-g3, gb + g2 + g3, -g2], [-g1, -g2, g1 + g2]])
    j = np.array([ga * e_a, gb * e_b, 0.0])
    zt = np.linalg.inv(y)
    v_th = (zt @ j)[2]
    g_th = 1.0 / zt[2, 2]
    assert res.train_voltage_v[0] == pytest.approx(closed_form_v(v_th, p, g_th), rel=1e-9)


# ---------------------------------------------------------------- invariants on many snapshots
def test_kcl_and_balance_hold_on_random_snapshots_and_backends_agree():
    cfg = with_wess(load_network("data/networks/babylon.yaml"),
                    [WessConfig(**wess_dict("W1", 11426.0, 40, 2400, 0.95, 0.95, 0.1, 0.9, 0.5)),
                     WessConfig(**wess_dict("W2", 24623.0, 40, 2400, 0.95, 0.95, 0.1, 0.9, 0.5))])
    nets = [build_network(cfg, backend=b) for b in ("numba", "numpy")]
    rng = np.random.default_rng(7)
    soc = nets[0].initial_state()
    for _ in range(60):
        n = int(rng.integers(0, 31))
        tr = rng.integers(0, 2, n)
        x = rng.uniform(0, 30095, n)
        p = rng.uniform(-4e6, 8e6, n)
        out = [net.solve(tr, x, p, soc, 1.0) for net in nets]
        for res in out:
            rep = check_invariants(res)
            rep.assert_ok(1e-9)
            src = res.substation_total_w + res.wess_discharge_w + res.regen_accepted_w
            assert abs(res.balance_error_w) <= 1e-9 * max(src, 1.0)
            # regenerating trains are held at the limit (with the bundled cross-bonded return
            # an idle or motoring train may see a little more, see power.invariants)
            assert (res.train_voltage_v[res.granted_power_w < 0] <= 900.0 + 1e-6).all()
        assert np.allclose(out[0].voltage_v, out[1].voltage_v, rtol=0, atol=1e-6)
        # the compiled ledger and its numpy reference agree
        a = out[0]
        ref = ledger_terms(a.requested_w, a.voltage_v, a.current_a, a.n_trains, a.net.sub_e,
                           a.substation_current_a, a.bus_voltage_v, a.net.sub_bus,
                           a.net.wess_eta_c, a.net.wess_eta_d, a.net.sub_r_loss,
                           a.net.sub_r_feed)
        assert np.allclose(a._terms(), ref, rtol=1e-12, atol=1e-6, equal_nan=True)
        assert np.allclose(out[0].soc, out[1].soc, rtol=0, atol=1e-12)
        soc = out[0].soc


def test_zero_trains_is_the_cached_no_load_snapshot(backend):
    net = build_network(load_network("data/networks/babylon.yaml"), backend=backend)
    res = net.solve(np.zeros(0, int), np.zeros(0), np.zeros(0))
    assert res.iterations == 0 and res.n_trains == 0
    assert np.allclose(res.substation_voltage_v, 820.0)
    assert abs(res.substation_total_w) < 1e-3 and abs(res.line_loss_w) < 1e-3
    check_invariants(res).assert_ok()


# ---------------------------------------------------------------- rectifiers
def test_diode_substation_never_conducts_backwards_reversible_one_does(backend):
    L = 3000.0
    subs = [(0, E, RS, False), (L, E, RS, False)]
    net = net_of(make_cfg(subs, line=(0, L)), backend)
    # a braking train next to S0 and a motoring one next to S1 that needs more than the
    # regeneration: S0 would have to take power back, S1 supplies the rest
    res = one(net, [0, 0], [100.0, 2900.0], [-1.5e6, 3.0e6])
    assert res.substation_current_a[0] == 0.0 and not res.substation_conducting[0]
    assert res.substation_current_a[1] > 0 and res.substation_voltage_v[0] > E
    assert res.regen_burnt_w < 1e-6 and res.regen_reused_w == pytest.approx(1.5e6, rel=1e-9)
    # the same with S0 reversible: it takes power back
    net_r = net_of(make_cfg([(0, E, RS, True), (L, E, RS, False)], line=(0, L)), backend)
    res_r = one(net_r, [0, 0], [100.0, 2900.0], [-1.5e6, 3.0e6])
    assert res_r.substation_current_a[0] < -10.0
    assert res_r.substation_power_w[0] < 0 and res_r.regen_returned_w > 0
    assert res_r.substation_voltage_v[0] > E
    # a surplus of regeneration: the diode network burns it, the reversible one returns it
    big = one(net, [0, 0], [100.0, 2900.0], [-3.0e6, 1.0e6])
    big_r = one(net_r, [0, 0], [100.0, 2900.0], [-3.0e6, 1.0e6])
    assert not big.substation_conducting.any() and big.regen_burnt_w > 1e5
    assert (big.substation_current_a == 0.0).all()
    assert big_r.regen_burnt_w < 1e-6 and big_r.substation_current_a[0] < -1000.0


def test_regeneration_with_no_receiver_is_burnt_at_the_voltage_limit(backend):
    L = 3000.0
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], line=(0, L)), backend)
    res = one(net, [0], [1200.0], [-2.0e6])
    # held at the limit (less its 1 uOhm droop times the injected current: < 1 mV)
    assert res.train_voltage_v[0] == pytest.approx(900.0 + DROOP * res.train_current_a[0],
                                                   abs=1e-9)
    assert 900.0 - 1e-3 < res.train_voltage_v[0] <= 900.0
    assert res.regen_clamped[0]
    # every rectifier is blocked (an island): nothing can take the power
    assert not res.substation_conducting.any() and (res.substation_current_a == 0).all()
    assert abs(res.regen_accepted_w) < 1e-3
    assert res.regen_burnt_w == pytest.approx(2.0e6, abs=1e-3)
    assert res.regen_offered_w == pytest.approx(res.regen_accepted_w + res.regen_burnt_w,
                                                rel=1e-12)


def test_no_train_voltage_exceeds_its_limit(backend):
    net = net_of(make_cfg([(0, E, RS, False), (3000, E, RS, False), (6000, E, RS, False)],
                          tracks=2, line=(0, 6000)), backend)
    rng = np.random.default_rng(3)
    for _ in range(25):
        n = int(rng.integers(1, 8))
        res = one(net, rng.integers(0, 2, n), rng.uniform(0, 6000, n), rng.uniform(-6e6, 1e6, n))
        assert res.max_train_voltage_v <= 900.0 + 1e-7
        assert (res.burnt_w >= 0).all()


# ---------------------------------------------------------------- reuse between trains
def test_regen_reused_by_a_train_at_the_same_place_matches_hand_calculation(backend):
    """A braking train beside a motoring one (same point, limiting case): the pair is one
    constant-power load P_a - P_b, so both snapshots have closed forms."""
    L, x = 3000.0, 1500.0
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], line=(0, L)), backend)
    pa, pb = 3.0e6, 1.2e6
    g = 2.0 / (RS + R_PER_M * L / 2)
    # hand: substation power = E * I, I = P / V(P)
    v1 = closed_form_v(E, pa, g)
    v2 = closed_form_v(E, pa - pb, g)
    s1, s2 = E * pa / v1, E * (pa - pb) / v2
    loss1, loss2 = (pa / v1) ** 2 / g, ((pa - pb) / v2) ** 2 / g
    alone = one(net, [0], [x], [pa])
    both = one(net, [0, 0], [x, x], [pa, -pb])
    assert alone.substation_total_w == pytest.approx(s1, rel=1e-9)
    assert both.substation_total_w == pytest.approx(s2, rel=1e-9)
    assert both.regen_reused_w == pytest.approx(pb, rel=1e-9)
    # substation power falls by the reused power minus the extra losses (here the losses
    # fall, so it falls by more than the reused power)
    drop = alone.substation_total_w - both.substation_total_w
    extra = (both.line_loss_w + both.substation_loss_total_w + both.feeder_loss_total_w) - (
        alone.line_loss_w + alone.substation_loss_total_w + alone.feeder_loss_total_w)
    assert drop == pytest.approx(pb - extra, rel=1e-9)
    assert extra == pytest.approx(loss2 - loss1, rel=1e-8)


def test_regen_shared_with_a_nearby_train_reduces_substation_power(backend):
    net = build_network(load_network("data/networks/babylon.yaml"), backend=backend)
    pa, pb = 4.0e6, 2.0e6
    alone = one(net, [0], [15000.0], [pa])
    both = one(net, [0, 1], [15000.0, 15400.0], [pa, -pb])
    assert both.regen_burnt_w < 1e-6 and both.regen_reused_w == pytest.approx(pb, rel=1e-9)
    drop = alone.substation_total_w - both.substation_total_w
    extra = (both.line_loss_w + both.substation_loss_total_w + both.feeder_loss_total_w) - (
        alone.line_loss_w + alone.substation_loss_total_w + alone.feeder_loss_total_w)
    assert drop == pytest.approx(pb - extra, rel=1e-9)
    assert 0.8 * pb < drop < 1.2 * pb


# ---------------------------------------------------------------- WESS
def _wess_net(backend, **kw):
    L = 4000.0
    return net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], line=(0, L),
                           wess=[wess_dict(chainage_m=2000.0, **kw)]), backend)


def test_wess_charges_at_its_threshold_with_its_efficiency(backend):
    net = _wess_net(backend, eta_c=0.9, power_kw=3000.0)
    soc0 = net.initial_state()
    res = one(net, [0], [2100.0], [-1.5e6], soc0, dt=2.0)
    pw = res.wess_power_w[0]
    # holds its threshold (plus its 1 uOhm droop times its current: ~2 mV here)
    assert res.wess_voltage_v[0] == pytest.approx(860.0 + DROOP * res.current_a[1], abs=1e-9)
    assert 0 < pw < 1.5e6 and res.regen_burnt_w < 1e-6
    assert res.wess_loss_w[0] == pytest.approx(0.1 * pw, rel=1e-12)
    e_j = 10.0 * 3.6e6
    assert res.soc[0] - soc0[0] == pytest.approx(0.9 * pw * 2.0 / e_j, rel=1e-12)
    assert res.regen_to_wess_w == pytest.approx(pw, rel=1e-12)


def test_wess_discharges_below_threshold_with_its_efficiency(backend):
    net = _wess_net(backend, eta_d=0.8, power_kw=500.0)
    soc0 = net.initial_state()
    res = one(net, [0], [2000.0], [4.0e6], soc0, dt=1.0)
    pw = res.wess_power_w[0]
    assert pw == pytest.approx(-500e3, rel=1e-9)   # power-limited: V stays below 780
    assert res.wess_voltage_v[0] < 780.0
    assert res.wess_loss_w[0] == pytest.approx(500e3 * (1 / 0.8 - 1), rel=1e-9)
    assert soc0[0] - res.soc[0] == pytest.approx(500e3 / 0.8 / (10 * 3.6e6), rel=1e-9)


def test_wess_never_leaves_its_soc_window(backend):
    net = _wess_net(backend, energy_kwh=0.5, power_kw=2000.0)
    soc = net.initial_state()
    socs = []
    for t in range(40):          # brake for 40 s, then motor for 40 s
        res = one(net, [0], [2100.0], [-1.5e6], soc, dt=1.0)
        soc = res.soc
        socs.append(soc[0])
    assert max(socs) <= 0.8 + 1e-12 and socs[-1] == pytest.approx(0.8, abs=1e-9)
    assert res.regen_burnt_w > 1e5          # full: the train burns what the WESS cannot take
    for t in range(40):
        res = one(net, [0], [2100.0], [3.0e6], soc, dt=1.0)
        soc = res.soc
        socs.append(soc[0])
    assert min(socs) >= 0.2 - 1e-12 and socs[-1] == pytest.approx(0.2, abs=1e-9)
    assert res.wess_power_w[0] == pytest.approx(0.0, abs=1e-3)


# ---------------------------------------------------------------- impossible demand
def test_impossible_demand_is_physically_curtailed(backend):
    L = 10000.0
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], line=(0, L)), backend)
    p = 40e6              # far above what the network can deliver at the middle
    res = one(net, [0], [5000.0], [p])
    v = res.train_voltage_v[0]
    assert 500.0 < v < 600.0
    granted = res.granted_power_w[0]
    assert granted == pytest.approx(p * (v - 500.0) / (600.0 - 500.0), rel=1e-9)
    assert res.curtailed_w[0] == pytest.approx(p - granted, rel=1e-9)
    # and it equals the network's deliverable power at that voltage (closed form)
    g = 2.0 / (RS + R_PER_M * L / 2)
    assert granted == pytest.approx(v * (E - v) * g, rel=1e-9)


def test_non_convergence_raises_with_a_diagnosis(backend):
    net = build_network(load_network("data/networks/babylon.yaml"), backend=backend,
                        max_iter=1)
    with pytest.raises(ConvergenceError) as e:
        net.solve(np.array([0, 1]), np.array([1000.0, 20000.0]), np.array([8e6, -3e6]))
    msg = str(e.value)
    assert "train" in msg and "iteration" in msg and "residual" in msg
    assert e.value.element in (0, 1) and e.value.iteration >= 1
    assert abs(e.value.residual_v) > net.tol_v


def test_bad_arguments_are_rejected():
    net = build_network(load_network("data/networks/babylon.yaml"))
    with pytest.raises(ValueError, match="track 2"):
        net.solve(np.array([2]), np.array([100.0]), np.array([1e6]))
    with pytest.raises(ValueError, match="outside the line"):
        net.solve(np.array([0]), np.array([-5.0]), np.array([1e6]))
    with pytest.raises(ValueError, match="state"):
        net.solve(np.array([0]), np.array([5.0]), np.array([1e6]), np.array([0.5]))


# ---------------------------------------------------------------- regressions (stress run)
def test_island_with_more_regeneration_than_load_finds_the_physical_root(backend):
    """Braking 1.40 MW near a train motoring 1.23 MW, far from any other load: every
    rectifier blocks, the braker holds 900 V and burns the surplus.  (The island also has
    a low-voltage root where line losses eat the surplus; it made the rectifier passes
    cycle before islands started from the clamped state.)"""
    net = build_network(load_network("data/networks/babylon.yaml"), backend=backend)
    res = one(net, [1, 1], [12006.21611041, 15152.99406363], [1226040.37243761,
                                                                -1396144.37330007])
    assert not res.substation_conducting.any()
    assert res.regen_clamped[1]
    assert res.train_voltage_v[1] == pytest.approx(900.0 + DROOP * res.train_current_a[1],
                                                   abs=1e-9)
    assert res.train_voltage_v[0] > 820.0
    assert res.granted_power_w[0] == pytest.approx(1226040.37243761, rel=1e-9)
    assert 0 < res.regen_burnt_w < 1396144.37330007
    assert res.regen_accepted_w == pytest.approx(1226040.37243761 + res.line_loss_w, rel=1e-9)


def test_braking_train_beside_a_charging_wess_converges(backend):
    """A braking train 222 m from a WESS holding its charge threshold: clamping both made
    them fight (8.9 kA between 900 V and 860 V) and the active set cycled."""
    cfg = with_wess(load_network("data/networks/babylon.yaml"),
                    power_wess("data/networks/babylon_wess_example.yaml"))
    net = build_network(cfg, backend=backend)
    soc = np.array([0.11583333, 0.16550626, 0.14939974])
    res = one(net, [1, 1, 0, 1, 0],
              [13589.73171429, 24845.66956124, 19630.60195352, 8339.02186017, 13085.9256614],
              [4171781.56851303, -638564.35020061, -500241.46977853, 7090008.69512558,
               -4319879.9660355], soc)
    assert res.regen_burnt_w < 1e-6
    # Merrick holds 860 V (plus its droop)
    assert res.wess_voltage_v[2] == pytest.approx(860.0 + DROOP * res.current_a[5 + 2],
                                                  abs=1e-9)
    assert 0 < res.wess_power_w[2] < 2.4e6


# ---------------------------------------------------------------- ledger over many ticks
def test_energy_ledger_of_a_braking_then_motoring_train_with_a_wess_closes(backend):
    from power import EnergyLedger
    net = _wess_net(backend, energy_kwh=0.5, power_kw=2000.0, eta_c=0.9, eta_d=0.8)
    led = EnergyLedger()
    soc = net.initial_state()
    soc0 = soc.copy()
    for t in range(60):
        p = -1.5e6 if t < 30 else 2.5e6
        res = one(net, [0], [2100.0], [p], soc, dt=0.5)
        led.add(res, 0.5)
        soc = res.soc
    s = led.summary()
    assert abs(s["network_balance_error"]) < 1e-12
    # stored energy change equals the SoC change, and the WESS losses show its efficiencies
    assert s["wess_stored_change_kwh"] == pytest.approx((soc[0] - soc0[0]) * 0.5, abs=1e-12)
    assert s["wess_loss_kwh"] == pytest.approx(0.1 * s["wess_charge_kwh"]
                                               + 0.25 * s["wess_discharge_kwh"], rel=1e-12)
    assert s["regen_to_wess_kwh"] > 0 and s["regen_burnt_kwh"] > 0      # it filled up
    assert s["regen_offered_kwh"] == pytest.approx(1.5e6 * 15 / 3.6e6, rel=1e-12)
    assert s["regen_accepted_kwh"] + s["regen_burnt_kwh"] == pytest.approx(
        s["regen_offered_kwh"], rel=1e-9)
    # the split of what was accepted closes (no reversible substation: nothing returned)
    assert s["regen_returned_to_substations_kwh"] == 0.0
    assert (s["regen_reused_by_trains_kwh"] + s["regen_to_wess_kwh"]
            + s["regen_returned_to_substations_kwh"]) == pytest.approx(s["regen_accepted_kwh"],
                                                                        rel=1e-12)
    assert 0 < s["receptivity"] < 1 and s["max_train_voltage_v"] <= 900.0 + 1e-9


def test_trains_on_stubs_at_busbars_and_at_the_line_ends(backend):
    """Open-ended stubs beyond the outer substations, trains exactly at busbars."""
    net = net_of(make_cfg([(1000, E, RS, False), (3000, E, RS, False)], tracks=2,
                          line=(0, 4000)), backend)
    x = [0.0, 500.0, 1000.0, 1000.0, 3000.0, 3500.0, 4000.0]
    tr = [0, 1, 0, 1, 1, 0, 0]
    p = [1.0e6, -0.5e6, 2.0e6, 1.5e6, -1.0e6, 0.8e6, 1.2e6]
    res = one(net, tr, x, p)
    # a stub is a radial feeder: the train at the end of the west stub sees the busbar
    # voltage minus r * 1000 m * (its own current), with the other stub train on track 1
    v_bus0 = res.substation_voltage_v[0]
    i0 = res.train_current_a[0]
    assert res.train_voltage_v[0] == pytest.approx(v_bus0 - R_PER_M * 1000.0 * i0, rel=1e-12)
    # trains at a busbar have its voltage
    assert res.train_voltage_v[2] == pytest.approx(v_bus0, abs=1e-9)
    assert res.train_voltage_v[3] == pytest.approx(v_bus0, abs=1e-9)
    assert res.train_voltage_v[4] == pytest.approx(res.substation_voltage_v[1], abs=1e-9)


def test_braking_trains_at_one_busbar_on_both_tracks_share_the_clamp(backend):
    """Two braking trains passing a substation on both tracks are one electrical node; with
    both clamped, the droop splits what the network accepts evenly (not a singular
    system)."""
    net = net_of(make_cfg([(0, E, RS, False), (3000, E, RS, False), (6000, E, RS, False)],
                          tracks=2, line=(0, 6000)), backend)
    res = one(net, [0, 1, 0], [3000.0, 3000.0, 4000.0], [-4e6, -4e6, 1e6])
    assert res.regen_clamped[:2].all()
    assert res.train_current_a[0] == pytest.approx(res.train_current_a[1], rel=1e-9)
    assert res.regen_burnt_w > 1e6


def test_clustered_snapshots_all_converge_with_kirchhoff(backend):
    """Trains bunched together, piled at the line ends and at busbars; heavy motoring,
    all braking, or mixed; on a network with WESS and some reversible substations."""
    base = load_network("data/networks/babylon.yaml")
    subs = [s.model_copy(update={"reversible": k % 4 == 1})
            for k, s in enumerate(base.substations)]
    cfg = with_wess(base.model_copy(update={"substations": subs}),
                    power_wess("data/networks/babylon_wess_example.yaml"))
    net = build_network(cfg, backend=backend)
    rng = np.random.default_rng(2024)
    soc = net.initial_state()
    for _ in range(120 if backend == "numba" else 30):
        n = int(rng.integers(1, 31))
        tr = rng.integers(0, 2, n)
        x = np.clip(rng.normal(rng.uniform(0, 30095), rng.uniform(50, 8000), n), 0, 30095)
        x[rng.random(n) < 0.1] = 11400.0                       # at Valley Stream busbar
        mode = rng.integers(0, 3)
        if mode == 0:
            p = rng.uniform(6e6, 10e6, n)
        elif mode == 1:
            p = -rng.uniform(1e6, 6e6, n)
        else:
            p = np.where(rng.random(n) < .5, -rng.uniform(.1e6, 5e6, n), rng.uniform(.1e6, 9e6, n))
        res = net.solve(tr, x, p, soc, 1.0)
        check_invariants(res).assert_ok(1e-9)
        assert (res.train_voltage_v[res.granted_power_w < 0] <= 900.0 + 1e-9).all()
        assert (res.curtailed_w >= 0).all() and (res.burnt_w >= 0).all()
        soc = res.soc
