"""The supply model's elements (issue 13 item 3): rectifier regulation vs loss, feeders,
the cross-bonded return, track-paralleling huts, and the trains' line-current limit and
low-voltage cutout. Each against a closed form (1e-6 relative or better) and against an
independent nodal rebuild of the whole network (``check_invariants(..., nodal=True)``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

from netsim.foundation.errors import InputError
from power import build_network, check_invariants
from power.config import load_network
from tests.power.conftest import make_cfg, net_of

E, RS = 820.0, 0.025
R3, RR = 0.014e-3, 0.015e-3          # third rail, return of one track [Ohm/m]
REL = 1e-9


def v_behind(e, p, r):
    """Constant power P behind (E, R): V = (E + sqrt(E^2 - 4 P R)) / 2 [V]."""
    return (e + math.sqrt(e * e - 4.0 * p * r)) / 2.0


def solve(net, track, x, p, **kw):
    res = net.solve(np.array(track), np.array(x, float), np.array(p, float), None, 1.0, **kw)
    check_invariants(res).assert_ok(1e-9)
    check_invariants(res, nodal=True).assert_ok(1e-9)
    return res


# ---------------------------------------------------------------- rectifier: regulation vs loss
def test_rectifier_with_regulation_but_no_loss_drops_voltage_and_loses_no_energy(backend):
    d, p = 500.0, 2.0e6
    net = net_of(make_cfg([(0, E, RS, False)], line=(0, 3000), third=R3 * 1e3,
                          ret=RR * 1e3, loss=0.0), backend)
    res = solve(net, [0], [d], [p])
    r_line = (R3 + RR) * d
    v = v_behind(E, p, RS + r_line)
    i = p / v
    assert res.train_voltage_v[0] == pytest.approx(v, rel=REL)
    assert res.substation_voltage_v[0] == pytest.approx(E - RS * i, rel=REL)   # regulation
    t = res.terms()
    assert t.substation_loss_w == 0.0                                          # no loss
    assert t.line_loss_w == pytest.approx(r_line * i * i, rel=REL)
    # the supply gives exactly what the train and the rails take (not E I)
    assert t.substation_w == pytest.approx(p + r_line * i * i, rel=REL)
    assert t.substation_w < E * i * (1 - 1e-3)


def test_rectifier_loss_resistance_is_the_only_dissipating_part(backend):
    d, p, rl = 1000.0, 2.0e6, 0.01
    net = net_of(make_cfg([(0, E, RS, False)], line=(0, 3000), ret=RR * 1e3, loss=rl), backend)
    res = solve(net, [0], [d], [p])
    v = v_behind(E, p, RS + (R3 + RR) * d)
    i = p / v
    assert res.train_voltage_v[0] == pytest.approx(v, rel=REL)   # the voltage ignores the split
    assert res.substation_loss_w[0] == pytest.approx(rl * i * i, rel=REL)
    assert res.substation_power_w[0] == pytest.approx((E - (RS - rl) * i) * i, rel=REL)
    # loss = regulation (the older model): the supply gives E I
    full = solve(net_of(make_cfg([(0, E, RS, False)], line=(0, 3000), ret=RR * 1e3), backend),
                 [0], [d], [p])
    assert full.substation_power_w[0] == pytest.approx(E * i, rel=1e-12)
    assert full.substation_loss_w[0] == pytest.approx(RS * i * i, rel=1e-12)


def test_loss_resistance_above_the_regulation_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="loss_resistance_ohm"):
        make_cfg([(0, E, RS, False)], loss=2 * RS)


# ---------------------------------------------------------------- feeder
def test_feeder_is_a_resistance_between_rectifier_and_busbar(backend):
    d, p, rf = 400.0, 2.5e6, 0.004
    net = net_of(make_cfg([(0, E, RS, False)], line=(0, 3000), ret=RR * 1e3, feeder=rf,
                          loss=0.005), backend)
    res = solve(net, [0], [d], [p])
    r_line = (R3 + RR) * d
    v = v_behind(E, p, RS + rf + r_line)
    i = p / v
    assert res.train_voltage_v[0] == pytest.approx(v, rel=REL)
    assert res.substation_voltage_v[0] == pytest.approx(E - (RS + rf) * i, rel=REL)  # busbar
    assert res.rectifier_voltage_v[0] == pytest.approx(E - RS * i, rel=REL)
    assert res.feeder_loss_w[0] == pytest.approx(rf * i * i, rel=REL)
    t = res.terms()
    assert t.feeder_loss_w == pytest.approx(rf * i * i, rel=REL)
    assert t.line_loss_w == pytest.approx(r_line * i * i, rel=REL)       # rails only
    assert t.substation_w == pytest.approx(p + (r_line + rf + 0.005) * i * i, rel=REL)
    assert abs(t.balance_error_w) <= 1e-9 * t.substation_w


# ---------------------------------------------------------------- TPH and the bonded return
@pytest.mark.parametrize("bonded", [False, True])
def test_train_beside_a_tph_between_two_substations(backend, bonded):
    L, xh, p = 3000.0, 1100.0, 5.0e6
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], tracks=2, line=(0, L),
                          ret=RR * 1e3, tph=[xh], cross_bonded=bonded), backend)
    res = solve(net, [1], [xh], [p])
    # the hut ties both tracks (conductors and returns): each side is two loops in parallel
    ra = RS + (R3 + RR) * xh / 2
    rb = RS + (R3 + RR) * (L - xh) / 2
    rth = ra * rb / (ra + rb)
    v = v_behind(E, p, rth)
    i = p / v
    assert res.train_voltage_v[0] == pytest.approx(v, rel=REL)
    assert res.substation_current_a[0] == pytest.approx(i * rb / (ra + rb), rel=REL)
    assert res.substation_current_a[1] == pytest.approx(i * ra / (ra + rb), rel=REL)
    # without the hut the train (on one track) sees a higher resistance
    plain = solve(net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], tracks=2,
                                  line=(0, L), ret=RR * 1e3, cross_bonded=bonded), backend),
                  [1], [xh], [p])
    assert plain.train_voltage_v[0] < v - 1.0


def test_cross_bonded_return_halves_the_return_drop_of_a_lone_train(backend):
    """Midway between identical substations each side supplies I/2; the lone train's own
    third rail carries it, the return of both tracks together carries it back."""
    L, p = 2800.0, 4.0e6
    subs = [(0, E, RS, False), (L, E, RS, False)]
    for bonded, rret in ((False, RR), (True, RR / 2)):
        net = net_of(make_cfg(subs, tracks=2, line=(0, L), ret=RR * 1e3, cross_bonded=bonded),
                     backend)
        res = solve(net, [0], [L / 2], [p])
        req = RS / 2 + (R3 + rret) * L / 4
        assert res.train_voltage_v[0] == pytest.approx(v_behind(E, p, req), rel=REL)


def test_cross_bonded_return_couples_trains_on_different_tracks(backend):
    """Two trains side by side midway (different powers): each substation supplies half of
    both; each third rail carries its own train, the common return both. Closed form: two
    equations V_k = E - R_s (I0 + I1)/2 - r3 L I_k / 4 - (rr/2) L (I0 + I1) / 4."""
    L, p0, p1 = 2600.0, 3.5e6, 1.2e6
    net = net_of(make_cfg([(0, E, RS, False), (L, E, RS, False)], tracks=2, line=(0, L),
                          ret=RR * 1e3, cross_bonded=True), backend)
    res = solve(net, [0, 1], [L / 2, L / 2], [p0, p1])

    def f(v):
        i0, i1 = p0 / v[0], p1 / v[1]
        common = RS * (i0 + i1) / 2 + (RR / 2) * L * (i0 + i1) / 4
        return [v[0] - (E - common - R3 * L * i0 / 4), v[1] - (E - common - R3 * L * i1 / 4)]

    v = fsolve(f, [700.0, 700.0], xtol=1e-14)
    assert v.min() > 600.0                         # full power: no ramp
    assert res.train_voltage_v == pytest.approx(v, rel=1e-10)


# ---------------------------------------------------------------- train limits
def test_current_limited_train_behind_a_thevenin_source(backend):
    d, p, imax = 1200.0, 8.0e6, 3000.0
    net = net_of(make_cfg([(0, E, RS, False)], line=(0, 3000), ret=RR * 1e3), backend)
    res = solve(net, [0], [d], [p], max_current_a=np.array([imax]))
    r = RS + (R3 + RR) * d
    v = E - r * imax
    assert v > 600.0                                  # above the power ramp: only I_max binds
    assert res.train_current_a[0] == pytest.approx(imax, rel=REL)
    assert res.train_voltage_v[0] == pytest.approx(v, rel=REL)
    assert res.granted_power_w[0] == pytest.approx(imax * v, rel=REL)
    assert res.curtailed_w[0] == pytest.approx(p - imax * v, rel=REL)
    # a limit the train does not reach changes nothing
    free = solve(net, [0], [d], [1.5e6], max_current_a=np.array([imax]))
    assert free.granted_power_w[0] == pytest.approx(1.5e6, rel=REL)


def test_low_voltage_cutout_of_the_train_sets_where_its_power_reaches_zero(backend):
    """A train far out on a stub, its traction falling linearly from V_cl = 600 V to its own
    cutout V_c: p = P (V - V_c) / (V_cl - V_c) and V = E - R p / V (solved by brentq)."""
    d, p = 2900.0, 7.0e6
    net = net_of(make_cfg([(0, E, 0.06, False)], line=(0, 3000), ret=RR * 1e3), backend)
    r = 0.06 + (R3 + RR) * d
    for vc in (500.0, 560.0):
        res = solve(net, [0], [d], [p], cutout_v=np.array([vc]))
        v = brentq(lambda v: v - (E - r * p * (v - vc) / (600.0 - vc) / v), vc + 1e-9, 600.0,
                   xtol=1e-13, rtol=1e-15)
        assert vc < v < 600.0
        assert res.train_voltage_v[0] == pytest.approx(v, rel=1e-10)
    with pytest.raises(ValueError, match="cutout_v"):
        net.solve(np.array([0]), np.array([d]), np.array([p]), cutout_v=np.array([650.0]))


# ---------------------------------------------------------------- generated cases
@pytest.mark.parametrize("seed", range(24))
def test_generated_networks_close_and_backends_agree(seed):
    rng = np.random.default_rng(seed)
    bonded, ntph = bool(seed % 2), int(rng.integers(0, 4))
    feeder, loss_frac = float(rng.uniform(0, 0.01)), float(rng.uniform(0, 1))
    L = 9000.0
    cfg = make_cfg([(0, E, RS, False), (4500, 815.0, 0.03, False), (L, E, RS, False)],
                   tracks=2, line=(0, L), ret=RR * 1e3, cross_bonded=bonded,
                   tph=sorted(rng.uniform(200, L - 200, ntph).round(1)), feeder=feeder,
                   loss=loss_frac * RS)
    n = 12
    track = rng.integers(0, 2, n)
    x = rng.uniform(0, L, n)
    p = np.where(rng.random(n) < 0.7, rng.uniform(0.3e6, 6e6, n), -rng.uniform(0.3e6, 4e6, n))
    imax = np.where(rng.random(n) < 0.5, rng.uniform(3000, 12000, n), np.inf)
    vcut = rng.uniform(450, 550, n)
    out = []
    for be in ("numba", "numpy"):
        res = build_network(cfg, backend=be).solve(track, x, p, None, 1.0, max_current_a=imax,
                                                   cutout_v=vcut)
        check_invariants(res).assert_ok(1e-9)
        check_invariants(res, nodal=True).assert_ok(1e-8)
        t = res.terms()
        assert abs(t.balance_error_w) <= 1e-9 * t.substation_w
        trac = p > 0
        assert (res.train_current_a[trac] <= imax[trac] * (1 + 1e-9)).all()
        assert (res.granted_power_w[trac] <= p[trac] * (1 + 1e-9)).all()
        out.append(res)
    assert np.allclose(out[0].voltage_v, out[1].voltage_v, rtol=0, atol=1e-6)
    assert np.allclose(out[0].ledger_array(), out[1].ledger_array(), rtol=1e-9, atol=1e-3,
                       equal_nan=True)


# ---------------------------------------------------------------- the bundled network
def test_bundled_babylon_network_uses_the_new_elements():
    cfg = load_network("data/networks/babylon.yaml")
    assert cfg.conductors.return_cross_bonded
    assert cfg.conductors.return_ohm_per_km == pytest.approx(0.015)
    assert all(s.loss_ohm < s.source_resistance_ohm for s in cfg.substations)
    net = build_network(cfg)
    res = net.solve(np.array([0, 1]), np.array([1400.0, 12000.0]), np.array([6e6, 3e6]))
    check_invariants(res).assert_ok(1e-9)


def test_tph_outside_the_line_is_an_input_error(tmp_path):
    text = open("data/networks/babylon.yaml").read()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("track_paralleling_huts: []", "track_paralleling_huts:\n"
                                "  - {name: Nowhere, chainage_m: 99999}", 1))
    with pytest.raises(InputError, match="track_paralleling_huts"):
        load_network(bad)
