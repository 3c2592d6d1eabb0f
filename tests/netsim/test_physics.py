"""The scalar (kernel) and array (DP) forms of the force laws in netsim.physics agree.

For every bundled vehicle in data/vehicles/, every load level, and random states (speed,
grade, curvature, mass, braking force, supply caps), each ``*_array`` function must give what
its scalar twin gives, element by element, to 1e-12 relative. A variant of each vehicle with a
tractive-force cap and a speed-force curve covers the optional traction limits.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from netsim import physics as ph
from netsim.vehicle import load_vehicle, train_params

VEHICLES = sorted(Path("data/vehicles").glob("*.yaml"))
RTOL = 1e-12
N = 400


def _trains():
    out = []
    for f in VEHICLES:
        veh = load_vehicle(f)
        for load in sorted(veh.payload_kg):
            out.append(pytest.param(train_params(veh, load), id=f"{f.stem}-{load}"))
    return out


def _states(tp, rng):
    v = rng.uniform(0.0, 1.2 * tp.max_speed_m_per_s, N)
    v[:4] = [0.0, 1e-7, tp.regen_min_speed_m_per_s if math.isfinite(tp.regen_min_speed_m_per_s) else 1.0,
             tp.max_speed_m_per_s]
    grade = rng.uniform(-0.05, 0.05, N)
    grade[:2] = 0.0
    curv = np.where(rng.random(N) < 0.3, 0.0, rng.uniform(0.0, 12.0, N))
    f_brake = rng.uniform(-1e5, 1.5e6, N)
    f_brake[:3] = 0.0
    return v, grade, curv, f_brake


def _variants(tp, rng):
    """The vehicle as bundled, with a random mass, and with the optional traction limits."""
    heavy = replace(tp, mass_kg=tp.mass_kg * rng.uniform(0.5, 2.0))
    curve = ((0.0, 0.4 * tp.mass_kg * 9.8), (10.0, 0.3 * tp.mass_kg * 9.8), (40.0, 0.05 * tp.mass_kg * 9.8))
    limited = replace(tp, max_tractive_force_n=0.2 * tp.mass_kg * 9.8, force_curve=curve)
    unblended = replace(tp, blended_braking=False)
    return [tp, heavy, limited, unblended]


def _check(name, scalar_fn, array_out):
    ref = np.array(scalar_fn)
    np.testing.assert_allclose(array_out, ref, rtol=RTOL, atol=0.0, err_msg=name)


@pytest.mark.parametrize("tp0", _trains())
def test_scalar_and_array_forms_agree(tp0):
    rng = np.random.default_rng(20240609)
    for tp in _variants(tp0, rng):
        v, grade, curv, fb = _states(tp, rng)
        it = list(zip(v.tolist(), grade.tolist(), curv.tolist(), fb.tolist()))
        _check("adhesion_mu", [ph.adhesion_mu(tp, x) for x, *_ in it], ph.adhesion_mu_array(tp, v))
        _check("grade_force_n", [ph.grade_force_n(tp, g) for _, g, _, _ in it], ph.grade_force_n_array(tp, grade))
        _check("running_resistance_n", [ph.running_resistance_n(tp, x, c) for x, _, c, _ in it],
               ph.running_resistance_n_array(tp, v, curv))
        _check("running_resistance_n (no curvature)", [ph.running_resistance_n(tp, x) for x, *_ in it],
               ph.running_resistance_n_array(tp, v))
        for cap in (None, 0.0, 0.3 * tp.max_power_w, 2.0 * tp.max_power_w):
            _check(f"max_tractive_force_n cap={cap}", [ph.max_tractive_force_n(tp, x, g, cap) for x, g, _, _ in it],
                   ph.max_tractive_force_n_array(tp, v, grade, cap))
        r = ph.running_resistance_n_array(tp, v, curv)
        fg = ph.grade_force_n_array(tp, grade)
        _check("comfort_traction_limit_n", [ph.comfort_traction_limit_n(tp, a, b) for a, b in zip(r.tolist(), fg.tolist())],
               ph.comfort_traction_limit_n(tp, r, fg))
        _check("max_braking_force_n", [ph.max_braking_force_n(tp, x, g) for x, g, _, _ in it],
               ph.max_braking_force_n_array(tp, v, grade))
        passive = r + fg
        for law in ("service", "electric", 0.4, 5.0):
            for regen in (True, False):
                _check(f"braking_deceleration_m_per_s2 law={law} regen={regen}",
                       [ph.braking_deceleration_m_per_s2(tp, x, g, p, law, regen)
                        for (x, g, _, _), p in zip(it, passive.tolist())],
                       ph.braking_deceleration_m_per_s2_array(tp, v, grade, passive, law, regen))
        for cap in (None, 0.25 * max(tp.regen_max_power_w, 1.0)):
            _check(f"electric_brake_capacity_n cap={cap}", [ph.electric_brake_capacity_n(tp, x, cap) for x, *_ in it],
                   ph.electric_brake_capacity_n_array(tp, v, cap))
        for regen in (True, False):
            for cap in (None, 0.0, 0.25 * max(tp.regen_max_power_w, 1.0)):
                _check(f"electric_brake_force_n regen={regen} cap={cap}",
                       [ph.electric_brake_force_n(tp, x, f, regen, cap) for x, _, _, f in it],
                       ph.electric_brake_force_n_array(tp, v, fb, regen, cap))


@pytest.mark.parametrize("tp", _trains())
def test_laws_keep_the_terms_the_seeds_give(tp):
    """Guards against dropping a term from both forms at once: cos(theta) in adhesion, the
    regenerative brake's limits, the vehicle's own Davis polynomial and adhesion law."""
    g = 0.04
    w = tp.mass_kg * 9.80665
    v = 5.0
    mu = max(tp.mu_min, tp.mu0 - tp.mu_slope * v)
    assert ph.max_braking_force_n(tp, v, g) == pytest.approx(mu * w * math.cos(math.atan(g)), rel=1e-12)
    assert ph.max_braking_force_n_array(tp, np.array([v]), g)[0] == pytest.approx(mu * w * math.cos(math.atan(g)),
                                                                                rel=1e-12)
    assert ph.grade_force_n(tp, g) == pytest.approx(w * math.sin(math.atan(g)), rel=1e-12)
    for x in (0.0, 3.0, 17.0, 30.0):
        assert ph.running_resistance_n(tp, x) == pytest.approx(tp.resistance_n(x), rel=1e-14)
        assert ph.adhesion_mu(tp, x) == tp.adhesion_mu(x)
    if tp.regen_max_power_w > 0:
        vf = 2.0 * tp.regen_max_power_w / (tp.regen_efficiency * tp.regen_max_force_n)   # power-limited
        fe = ph.electric_brake_force_n(tp, vf, 10 * tp.regen_max_force_n)
        assert fe * vf * tp.regen_efficiency == pytest.approx(tp.regen_max_power_w, rel=1e-12)
        fe_cap = ph.electric_brake_force_n_array(tp, np.array([vf]), np.array([10 * tp.regen_max_force_n]),
                                                 True, 0.5 * tp.regen_max_power_w)[0]
        assert fe_cap == pytest.approx(0.5 * fe, rel=1e-12)
        assert ph.electric_brake_force_n(tp, 0.5 * tp.regen_min_speed_m_per_s, 1e5) == 0.0
    else:
        assert ph.electric_brake_force_n(tp, 10.0, 1e5) == 0.0
        assert not ph.electric_brake_force_n_array(tp, np.array([10.0]), np.array([1e5])).any()


def test_every_bundled_vehicle_is_covered():
    assert len(VEHICLES) >= 2
