"""The DP speed-profile optimiser: known structure (Albrecht et al. 2016), running time,
limits, flat-out fallback, convergence of the default resolution."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netsim.driving import flat_out_run
from netsim.line import Line, LineFile, load_line
from netsim.foundation.paths import bundled_file
from netsim.vehicle import load_vehicle, train_params
from optimise.profiles import Resolution, optimise_dp
from optimise.profiles.theory import (coast_brake_speed, coast_brake_speed_no_regen, davis_train,
                                      flat_line, rho_of)


def _phases(res):
    a = res.arrays()
    reg = list(a["regime"])
    seq = [reg[0]] + [r for i, r in enumerate(reg[1:], 1) if r != reg[i - 1]]
    return a, seq


@pytest.fixture(scope="module")
def flat():
    return flat_line(12000.0).path("A", "B"), davis_train()


@pytest.mark.parametrize("receptivity", [0.0, 1.0])
def test_flat_track_structure_and_albrecht_coast_brake_speed(flat, receptivity):
    """Level track, Davis resistance, T = 560 s over 12 km: max power, hold, coast, brake, and
    U satisfies phi(V) + phi'(V)(U - V) = rho phi(U) within 2 %."""
    path, tp = flat
    o = optimise_dp(tp, path, 560.0, receptivity)
    a, seq = _phases(o.result)
    assert seq == ["accelerate", "cruise", "coast", "brake", "stopped"]
    v, reg = a["speed_m_per_s"], a["regime"]
    V = float(np.median(v[reg == "cruise"]))
    U = float(v[int(np.argmax(reg == "brake"))])
    rho = rho_of(tp, receptivity)
    u_theory = coast_brake_speed(tp, V, rho)
    assert abs(U / u_theory - 1.0) < 0.02, (V, U, u_theory)
    # accelerating at full power: the tractive force is the power limit (or the comfort cap);
    # the kernel's power limit binds on each step's energy, i.e. at the step's mean speed
    acc = reg == "accelerate"
    ft = a["tractive_force_n"][acc]
    idx = np.flatnonzero(acc)
    vm = 0.5 * (v[idx] + v[idx + 1])
    limit = np.minimum(tp.traction_efficiency * tp.max_power_w / np.maximum(vm, 1e-6), tp.max_tractive_force_n)
    comfort = tp.effective_mass_kg * tp.max_accel_m_per_s2 + tp.resistance_n(vm)
    # (a step an event ends early, e.g. the last one reaching the cruise speed, keeps the force
    # of the full step: its mean power is a little below the rating, never above)
    last = ~acc[idx + 1]
    assert np.all(ft[~last] >= np.minimum(limit, comfort)[~last] * 0.999)
    assert np.all(ft[last] >= np.minimum(limit, comfort)[last] * 0.99)
    assert 559.5 <= o.running_time_s <= 560.0


def test_albrecht_rho_zero_closed_form():
    tp = davis_train()
    for V in (15.0, 25.0, 35.0):
        assert coast_brake_speed(tp, V, 0.0) == pytest.approx(coast_brake_speed_no_regen(tp, V), rel=1e-9)
    # more regeneration value -> brake from a higher speed
    assert coast_brake_speed(tp, 25.0, 0.5) > coast_brake_speed(tp, 25.0, 0.0)


def test_running_time_met_on_real_segments():
    veh = load_vehicle(bundled_file("vehicles", "m7_10car.yaml"))
    tp = train_params(veh, "peak")
    line = load_line(bundled_file("lines", "jamaica_eny.yaml"))
    path = line.path("JAM", "ENY")
    for T, rec in ((340.0, 0.0), (400.0, 1.0)):
        o = optimise_dp(tp, path, T, rec, resolution=Resolution(40.0, 0.2))
        assert T - 0.5 <= o.running_time_s <= T
        assert o.result.run.s == pytest.approx(path.length_m, abs=0.05)
        assert not o.info["flat_out"]
        # the reported energy is the kernel's
        t = o.result.run.totals
        assert o.net_energy_j == pytest.approx(t.traction_elec_j - rec * t.regen_elec_j)


def test_shorter_than_flat_out_returns_flat_out(flat):
    path, tp = flat
    fast = flat_out_run(tp, path, regen=True)
    o = optimise_dp(tp, path, fast.running_time_s - 5.0, 1.0)
    assert o.info["flat_out"] is True
    assert "flat-out" in o.result.note
    assert o.running_time_s == pytest.approx(fast.running_time_s)


def test_speed_limits_and_gradients_honoured():
    """A 60 km/h limit in the middle of a line with a 1 % rise and fall."""
    spec = {"schema_version": 1, "name": "limit test", "stations": [
        {"code": "A", "name": "A", "chainage_m": 0.0}, {"code": "B", "name": "B", "chainage_m": 4000.0}],
        "gradients": [{"start_m": 0.0, "grade_permille": 10.0}, {"start_m": 2000.0, "grade_permille": -10.0}],
        "speed_limits": [{"start_m": 0.0, "limit_kmh": 100.0}, {"start_m": 1500.0, "limit_kmh": 60.0},
                         {"start_m": 2500.0, "limit_kmh": 100.0}]}
    path = Line(LineFile.model_validate(spec)).path("A", "B")
    tp = davis_train()
    fast = flat_out_run(tp, path, regen=True)
    o = optimise_dp(tp, path, fast.running_time_s + 30.0, 1.0, resolution=Resolution(40.0, 0.2))
    a = o.result.arrays()
    lim = np.array([path.limit_at(s) for s in a["position_m"]])
    assert np.all(a["speed_m_per_s"] <= lim + 1e-6)
    assert o.net_energy_j < (fast.run.totals.traction_elec_j - fast.run.totals.regen_elec_j)


def test_default_resolution_converged_on_a_small_segment():
    """Babylon WGH-SFD (1.9 km), M7 peak, T = 110 s, receptivity 1: default (20 m, 0.1 m/s)
    within 0.5 % of a 4 x finer grid (5 m, 0.025 m/s), with the DP's choice of braking law
    (electric here) and with the service brake alone."""
    tp = train_params(load_vehicle(bundled_file("vehicles", "m7_10car.yaml")), "peak")
    path = load_line(bundled_file("lines", "babylon.yaml")).path("WGH", "SFD")
    for braking, value in (("auto", 31.27), ("service", 42.70)):   # as in docs/validation.md
        o = optimise_dp(tp, path, 110.0, 1.0, braking=braking)
        e_def = o.net_energy_kwh
        e_fine = optimise_dp(tp, path, 110.0, 1.0, resolution=Resolution(5.0, 0.025),
                             braking=braking).net_energy_kwh
        assert abs(e_def / e_fine - 1.0) < 0.005, (braking, e_def, e_fine)
        assert e_def == pytest.approx(value, abs=0.2), braking
    assert o.info["braking"] == "service"


def test_dp_chooses_electric_braking_where_it_saves_energy():
    """Scenario IV (001: Jamaica - East New York, M7 peak, receptivity 1, 400 s): the M7's
    electric brake (8 MW) covers only part of the comfort-rate braking, so the DP's choice
    brakes with the electric brake alone and costs less than the DP restricted to the service
    brake (measured 88.66 against 95.27 kWh, regenerated 31.6 against 26.3 kWh); without a
    receiver (receptivity 0) only the service law is tried."""
    from netsim.studies import _jam_eny
    _, path, tp = _jam_eny("peak")
    auto = optimise_dp(tp, path, 400.0, 1.0)
    service = optimise_dp(tp, path, 400.0, 1.0, braking="service")
    assert auto.ok and service.ok
    assert auto.info["braking"] == "electric" and auto.plan.braking == "electric"
    assert auto.net_energy_kwh < 0.95 * service.net_energy_kwh
    assert auto.result.run.totals.regen_elec_j > 1.1 * service.result.run.totals.regen_elec_j
    assert {c["braking"] for c in auto.info["dp_candidates"]} == {"service", "electric"}
    o0 = optimise_dp(tp, path, 400.0, 0.0)
    assert o0.info["braking"] == "service" and {c["braking"] for c in o0.info["dp_candidates"]} == {"service"}


def test_receptivity_lowers_energy_and_more_time_lowers_energy():
    path, tp = flat_line(6000.0).path("A", "B"), davis_train()
    res = Resolution(60.0, 0.3)
    e0 = optimise_dp(tp, path, 280.0, 0.0, resolution=res).net_energy_j
    e1 = optimise_dp(tp, path, 280.0, 1.0, resolution=res).net_energy_j
    e1_long = optimise_dp(tp, path, 320.0, 1.0, resolution=res).net_energy_j
    assert e1 < e0
    assert e1_long < e1
    assert math.isfinite(e1_long)


@pytest.mark.parametrize("seed,rec", [(2, 1.0), (1017, 1.0), (1001, 0.0)])
def test_compiled_backward_pass_equals_the_numpy_reference(seed, rec):
    """The numba backward pass gives the numpy recursion's value functions (same finite set,
    same values to 1e-12) on generated cases with several stage kinds, at three lambdas."""
    from optimise.profiles import dp
    from optimise.profiles.cases import random_case
    c = random_case(seed, (800.0, 5000.0))
    prob = dp.build_problem(c.tp, c.path, rec)
    kern = dp._compiled_backward()
    assert kern is not None
    pk = dp._packed(prob)
    for lam in (10.0, 1e4, 1e6):
        cost = [kt.energy + lam * kt.time for kt in prob.kinds]
        ocost = [[en + lam * tt for _, tt, en in kt.offgrid] for kt in prob.kinds]
        ref = dp._backward_numpy(prob, cost, ocost)
        got = np.empty_like(ref)
        kern(pk.stage_kind, pk.pair_off, pk.start, pk.jidx, pk.energy + lam * pk.time,
             pk.oenergy + lam * pk.otime, pk.idx, pk.wc, pk.w, pk.edge, pk.at_lo, pk.at_hi, got)
        fin = np.isfinite(ref)
        assert fin.sum() > prob.n_stages and np.array_equal(fin, np.isfinite(got))
        np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-12, atol=1e-6)


@pytest.mark.parametrize("seed,rec,law", [(2, 1.0, "electric"), (1017, 1.0, "service"), (1001, 0.0, "service"),
                                          (1127, 0.5, "electric")])
def test_forward_pass_scalar_moves_equal_the_array_transitions(seed, rec, law):
    """The compiled forward pass costs moves from an exact speed with its scalar forms
    (optimise.profiles._forward.pair_cost / offgrid_move, the physics cores compiled); on the
    grid levels they must give the backward pass's transition arrays (dp._pair_costs,
    dp._offgrid_moves: the array forms of netsim.physics) for every pair and decision."""
    from optimise.profiles import _forward as fw
    from optimise.profiles import dp
    from optimise.profiles.cases import random_case
    c = random_case(seed, (800.0, 5000.0))
    prob = dp.build_problem(c.tp, c.path, rec, braking=law)
    pk = dp._packed(prob)
    for q, kt in enumerate(prob.kinds):
        pr = prob.pairs[prob.kind_h[q]]
        vi, vj = prob.v[pr.i_idx], prob.v[pr.j_idx]
        got = np.array([fw.pair_cost(pk.train, pk.fc_v, pk.fc_f, pk.kparams[q], a, b) for a, b in zip(vi, vj)])
        fin = np.isfinite(kt.energy)
        assert fin.any() and not fin.all()
        assert np.array_equal(np.isfinite(got[:, 0]), fin)
        np.testing.assert_allclose(got[fin, 0], kt.energy[fin], rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(got[fin, 1], kt.time[fin], rtol=1e-12)
        np.testing.assert_allclose(got[:, 2], kt.force, rtol=1e-12, atol=1e-6)
        for d, (nv, tt, en) in enumerate(kt.offgrid):
            o = np.array([fw.offgrid_move(pk.train, pk.fc_v, pk.fc_f, pk.kparams[q], v, d) for v in prob.v])
            ok = np.isfinite(tt)
            assert np.array_equal(np.isfinite(o[:, 1]), ok)
            np.testing.assert_allclose(o[ok], np.column_stack([nv, tt, en])[ok], rtol=1e-12, atol=1e-6)


def test_forward_pass_in_plain_python_gives_the_compiled_path():
    """With NETSIM_NO_NUMBA=1 the forward pass's one source runs as plain Python; it must
    rebuild the same path (speeds, time, energy) as the compiled pass."""
    import os
    import subprocess
    import sys
    code = ("from optimise.profiles import dp\nfrom optimise.profiles.cases import random_case\n"
            "c = random_case(1127, (800.0, 3000.0))\nprob = dp.build_problem(c.tp, c.path, 0.5, braking='electric')\n"
            "s = dp.solve_fixed_lambda(prob, 3e5)\nprint(repr(s.time_s), repr(s.energy_j), repr(float(s.v.sum())))")
    env = dict(os.environ, NETSIM_NO_NUMBA="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    from optimise.profiles import dp
    from optimise.profiles.cases import random_case
    c = random_case(1127, (800.0, 3000.0))
    s = dp.solve_fixed_lambda(dp.build_problem(c.tp, c.path, 0.5, braking="electric"), 3e5)
    t, e, vsum = (float(x) for x in out.stdout.split())
    assert (t, e) == (s.time_s, s.energy_j) and vsum == float(s.v.sum())
