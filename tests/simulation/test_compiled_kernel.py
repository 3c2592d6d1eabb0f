"""The compiled TPS kernel (netsim._tps_kernel) against the Python reference (issue #15, items
1 and 4): the same steps (position, speed, time, phase tick by tick, stalls with the same
message) and the same totals, to 1e-9 relative, on every bundled segment and plan, under
power caps, signals' movement authority and re-stepped ticks (snapshot/restore), on generated
lines, vehicles and plans, and on a morning peak of the coupled network (event traces, rows,
summaries and series)."""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys
from contextlib import contextmanager
from dataclasses import replace

import numpy as np
import pytest

from netsim import tps
from netsim.line import Path
from netsim.tps import DrivingPlan, PlanCommand, SegmentRun, StallError
from optimise.profiles.plans import plan_from_dict
from tests.netsim.bundled_cases import ROOT, bundled_plans, line, resolve, segments, vehicle

pytestmark = pytest.mark.skipif(tps.KERNEL != "compiled", reason="numba is not installed")

REL = 1e-9


@contextmanager
def kernel(name: str):
    old = tps.KERNEL
    tps.KERNEL = name
    try:
        yield
    finally:
        tps.KERNEL = old


def trace(name, tp, path, plan, dt=1.0, caps=(), signal=None, resteps=False, max_ticks=4000):
    """Run a segment with one kernel: per tick (time used, s, v, t, phase, held, v_target);
    ``caps`` cycles power caps [W] (None: none); ``signal`` = (from tick, to tick, s of the
    signal): a movement authority ending there meanwhile; ``resteps``: every third tick is
    first run uncapped, rewound and re-run at half power (the network's re-step)."""
    with kernel(name):
        run = SegmentRun(tp, path, plan)
    assert (run._kd is not None) == (name == "compiled")
    out: list = []
    k = 0
    try:
        while not run.arrived and k < max_ticks:
            if signal is not None:
                if k == signal[0]:
                    run.set_movement_authority(run.curves.signal_curve(signal[2]))
                elif k == signal[1]:
                    run.set_movement_authority(None)
            cap = caps[k % len(caps)] if caps else None
            if resteps and k % 3 == 1:
                # as the network's re-steps (mark/rewind) and a re-plan (snapshot/restore)
                snap = run.mark() if k % 2 else run.snapshot()
                run.advance(dt, cap)
                run.rewind(snap) if k % 2 else run.restore(snap)
                cap = 0.5 * tp.max_power_w if cap is None else 0.5 * cap
            used = run.advance(dt, cap)
            out.append((used, run.s, run.v, run.t, run.phase, run.held, run.v_target))
            k += 1
    except StallError as e:
        out.append(("stall", str(e)))
    t = run.totals
    totals = [t.time_s, t.traction_work_j, t.traction_elec_j, t.braking_work_j, t.regen_work_j,
              t.regen_elec_j, t.resistance_work_j, t.grade_work_j, t.aux_j,
              *t.regime_time_s.values(), *t.regime_dist_m.values()]
    return out, totals


def close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isfinite(a) and abs(a - b) <= REL * max(abs(a), abs(b), 1.0))
    return a == b


def assert_same(ref, got, what=""):
    (ra, ta), (ga, tg) = ref, got
    assert len(ra) == len(ga), f"{what}: {len(ra)} ticks in the reference, {len(ga)} compiled"
    for i, (x, y) in enumerate(zip(ra, ga)):
        assert len(x) == len(y) and all(close(p, q) for p, q in zip(x, y)), f"{what} tick {i}: {x} != {y}"
    assert all(close(p, q) for p, q in zip(ta, tg)), f"{what} totals: {ta} != {tg}"


def both(*args, **kw):
    ref = trace("python", *args, **kw)
    got = trace("compiled", *args, **kw)
    return ref, got


PLANS = (DrivingPlan(regen=True, label="flat-out"),
         DrivingPlan(regen=True, coast_end_speed_m_per_s=14.0, label="coast to 14 m/s"),
         DrivingPlan(target_speed_m_per_s=22.0, coast1_speed_m_per_s=18.0, label="coast1"),
         DrivingPlan(target_speed_m_per_s=25.0, cruise=False, coast_start_m=900.0, regen=False,
                     braking="electric", label="no cruise, coast from 900 m"))


@pytest.mark.parametrize("sid,veh,seg", segments(), ids=[s[0] for s in segments()])
def test_every_bundled_segment(sid, veh, seg):
    tp, path = resolve(veh, seg)
    for plan in PLANS:
        assert_same(*both(tp, path, plan), f"{sid} {plan.label}")
    # a supply that caps, a signal that holds the train, re-stepped ticks
    n = len(trace("python", tp, path, PLANS[0])[0])
    sig = (n // 4, n // 2, 0.6 * path.length_m)
    ref, got = both(tp, path, PLANS[1], caps=(None, 2.0e6, 0.0, 4.5e5), signal=sig, resteps=True)
    assert_same(ref, got, f"{sid} caps, signal, re-steps")
    assert any(r[4] == "stopped" for r in ref[0]) or any(r[0] == "stall" for r in ref[0]) \
        or ref[0][-1][1] >= 0.6 * path.length_m - 1.0


def test_bundled_plans():
    """The DP plans of data/plans (power and coast commands, the service or electric law)."""
    by_name = {line(n).name: n for n in ("babylon", "babylon_allen2022", "jamaica_eny")}
    for name, load, a, b, d in bundled_plans():
        k = json.loads((ROOT / "data" / "plans" / name).read_text())["key"]
        tp, path = vehicle("m7_10car", load), line(by_name[k["line"]]).path(a, b)
        assert_same(*both(tp, path, plan_from_dict(d)), name)


def test_brake_commands():
    """Brake commands at a target rate and electric only (the kernel's plan-command paths)."""
    tp, path = resolve(("m7_10car", "peak"), ("babylon", "LYN", "RVC"))
    L = path.length_m
    plans = [
        DrivingPlan(commands=(PlanCommand(0.0, "power", 30.0), PlanCommand(0.3 * L, "brake", 18.0, 0.4),
                              PlanCommand(0.45 * L, "power", 26.0), PlanCommand(0.6 * L, "coast"),
                              PlanCommand(0.8 * L, "brake", 5.0, 0.0, True))),
        DrivingPlan(regen=False, commands=(PlanCommand(0.0, "power", 35.0),
                                           PlanCommand(0.5 * L, "brake", 10.0, 0.0, True))),
        DrivingPlan(braking=0.5, commands=(PlanCommand(0.0, "power", 28.0),
                                           PlanCommand(0.4 * L, "brake", 20.0, 0.9, True),
                                           PlanCommand(0.5 * L, "power", 28.0))),
    ]
    for i, plan in enumerate(plans):
        assert_same(*both(tp, path, plan), f"brake plan {i}")
        assert_same(*both(tp, path, plan, dt=0.37, caps=(None, 1.5e6)), f"brake plan {i} at 0.37 s")


def test_stall_and_fallback():
    """A plan that stalls stalls at the same place with the same message; without numba (or
    with NETSIM_NO_NUMBA=1) the Python kernel steps."""
    tp, path = resolve(("m7_10car", "peak"), ("babylon", "JAM", "SAB"))
    ref, got = both(tp, path, DrivingPlan(coast1_speed_m_per_s=9.0, target_speed_m_per_s=30.0, cruise=False))
    assert ref[0][-1][0] == "stall"
    assert_same(ref, got, "stall")
    code = "import netsim.tps as t; print(t.KERNEL)"
    env = dict(os.environ, NETSIM_NO_NUMBA="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "python", out.stderr


# ------------------------------------------------------------------ generated cases

def generated_case(seed: int):
    """A random line (grades, limits, a curve), vehicle variant (a speed-force curve, blended
    braking or not, wind) and plan (phases, or power/coast/brake commands), tick and caps."""
    rng = random.Random(seed)
    L = rng.uniform(800.0, 6000.0)
    gs = sorted({0.0, *(rng.uniform(10.0, L - 10.0) for _ in range(rng.randint(0, 5)))})
    grade = [rng.uniform(-0.025, 0.025) for _ in gs]
    ls = sorted({0.0, *(rng.uniform(50.0, L - 50.0) for _ in range(rng.randint(0, 3)))})
    lim = [rng.uniform(8.0, 40.0) for _ in ls]
    path = Path("A", "B", L, 1, 0.0, tuple(gs), tuple(grade), tuple(ls), tuple(lim),
                (0.0, rng.uniform(0.0, L)), (0.0, rng.choice([0.0, 1.5, 4.0])))
    tp = vehicle(rng.choice(["m7_10car", "kim_chien_6car"]), "peak")
    if rng.random() < 0.5:
        tp = replace(tp, force_curve=((0.0, 3.0e5), (10.0, 2.6e5), (25.0, 1.2e5), (50.0, 5.0e4)))
    tp = replace(tp, blended_braking=rng.random() < 0.5, wind_along_m_per_s=rng.choice([0.0, 4.0]))
    if rng.random() < 0.5:
        plan = DrivingPlan(target_speed_m_per_s=rng.uniform(10.0, 45.0),
                           coast1_speed_m_per_s=rng.choice([None, rng.uniform(8.0, 30.0)]),
                           coast_start_m=rng.choice([None, rng.uniform(0.3 * L, L)]),
                           coast_end_speed_m_per_s=rng.choice([None, rng.uniform(5.0, 20.0)]),
                           regen=rng.random() < 0.7, cruise=rng.random() < 0.7,
                           braking=rng.choice(["service", "electric", 0.6]))
    else:
        cmds = []
        for s0 in sorted(rng.uniform(0.0, L) for _ in range(rng.randint(1, 6))):
            mode = rng.choice(["power", "coast", "brake"])
            eo = mode == "brake" and rng.random() < 0.5
            dec = rng.uniform(0.1, 1.2) if mode == "brake" and (not eo or rng.random() < 0.5) else 0.0
            cmds.append(PlanCommand(s0, mode, rng.uniform(3.0, 40.0), dec, eo))
        plan = DrivingPlan(commands=tuple(cmds), regen=rng.random() < 0.7)
    caps = tuple(rng.choice([None, rng.uniform(0.0, 4e6)]) for _ in range(rng.randint(1, 4)))
    return tp, path, plan, rng.choice([0.25, 1.0, 2.0]), caps, rng.random() < 0.5


@pytest.mark.parametrize("seed", range(60))
def test_generated_lines_vehicles_and_plans(seed):
    tp, path, plan, dt, caps, resteps = generated_case(seed)
    assert_same(*both(tp, path, plan, dt=dt, caps=caps, resteps=resteps, max_ticks=1500), f"case {seed}")


# ------------------------------------------------------------------ a coupled morning peak

def test_morning_peak_on_the_network(tmp_path):
    """Trains the network caps and re-steps, followers at red signals, re-plans: the day's
    event trace, rows, summary and series are the reference's."""
    from netsim.line import load_line
    from netsim.runner import RunConfig, VehicleBook, make_planner, make_supply
    from netsim.simulation import DaySimulation, SimOptions
    from netsim.timetable import load_timetable

    ln = load_line(ROOT / "data" / "lines" / "babylon.yaml")
    tt = load_timetable(ROOT / "timetables" / "babylon_2022.csv", ln)
    trips = [t for t in tt.by_service("weekday") if 7.0 * 3600 <= t.first_departure_s < 8.0 * 3600]
    trips += [t.shifted(240.0, f"{t.trip_id}+4") for t in trips]
    cfg = RunConfig(timetable="-", supply="network", plan_cache_dir=str(tmp_path))
    planner = make_planner(cfg, ln)
    book = VehicleBook("m7_10car")

    def day(name):
        with kernel(name):
            sim = DaySimulation(ln, trips, lambda t: book.get(t.vehicle, t.load),
                                SimOptions(trace=True, batch=False), supply=make_supply(cfg, ln),
                                planner=planner, service_id="weekday")
            return sim.run()
    ref, got = day("python"), day("compiled")
    kinds = {e[2] for e in ref.events}
    assert {"curtailed", "signal_red"} <= kinds, kinds       # the network caps, signals hold
    assert got.events == ref.events
    assert got.stop_rows == ref.stop_rows and got.trip_rows == ref.trip_rows
    for k, v in ref.summary.items():
        if k != "replan_wall_s":
            assert close(got.summary[k], v) if isinstance(v, float) else got.summary[k] == v, k
    for k in ref.series:
        np.testing.assert_allclose(got.series[k], ref.series[k], rtol=REL, atol=0)


def test_run_to_arrival_is_the_tick_loop():
    """SegmentRun.run_to_arrival (one compiled call; a re-plan's trial runs) ends where the
    loop of advance calls ends: arrived, stalled or out of time, same state and totals."""
    lyn = resolve(("m7_10car", "peak"), ("babylon", "LYN", "RVC"))
    sab = resolve(("m7_10car", "peak"), ("babylon", "JAM", "SAB"))
    stall = DrivingPlan(coast1_speed_m_per_s=9.0, target_speed_m_per_s=30.0, cruise=False)
    kinds = []
    for (tp, path), plan, limit in ((lyn, PLANS[0], math.inf), (lyn, PLANS[1], 60.0),
                                    (lyn, PLANS[2], math.inf), (sab, stall, math.inf)):
        outs = []
        for name in ("python", "compiled"):
            with kernel(name):
                run = SegmentRun(tp, path, plan)
            run.advance(1.0)
            try:
                ok = run.run_to_arrival(0.5, limit)
            except StallError as e:
                ok = str(e)
            outs.append((ok, run.s, run.v, run.t, run.phase, run.arrived, list(vars(run.totals).values())))
        assert outs[0] == outs[1], plan.label
        kinds.append(outs[0][0] if isinstance(outs[0][0], bool) else "stall")
    assert kinds == [True, False, True, "stall"]


def _curves(name, tp, path, law, regen):
    with kernel(name):
        try:
            c = tps.Curve.braking(tp, path, path.length_m, 0.0, None, law, regen)
            return c.s0, c.h, c.s_end, c.v2
        except ValueError as e:
            return str(e)


@pytest.mark.parametrize("seed", list(range(1000, 1016)) + [1245])
def test_braking_curves_compiled_are_the_python_ones(seed):
    """tps.Curve.braking integrated by the compiled kernel gives the Python reference's points
    exactly, for the three kinds of law with and without regeneration, on generated trains and
    lines (seed 1245: a 34 permille descent into the stop that the electric brake cannot hold,
    where friction blends in), on a Babylon leg and a limit drop's curve, and on a grade no
    brake holds (the same error)."""
    from optimise.profiles.cases import random_case
    c = random_case(seed, (800.0, 5000.0))
    for law in ("service", "electric", 0.45 * c.tp.max_decel_m_per_s2):
        for regen in (True, False):
            a = _curves("compiled", c.tp, c.path, law, regen)
            assert a == _curves("python", c.tp, c.path, law, regen), (law, regen)
            assert isinstance(a, tuple) and len(a[3]) > 10 and a[3][-1] == 0.0
    tp = vehicle("m7_10car", "peak")
    path = line("babylon").path("JAM", "SAB")
    assert _curves("compiled", tp, path, "electric", True) == _curves("python", tp, path, "electric", True)
    with kernel("compiled"):
        pc = tps.PathCurves(tp, path, braking="electric")
    with kernel("python"):
        assert [(k.s0, k.v2) for k in pc.curves] == [(k.s0, k.v2) for k in tps.PathCurves(tp, path, braking="electric").curves]


def test_a_grade_no_brake_holds_is_the_same_error_in_both():
    """A descent steeper than adhesion can brake on (mu 0.02): both integrations refuse it at
    the same place, with the same message."""
    from tests.netsim.conftest import _ideal_train, _make_line
    tp = _ideal_train(mu0=0.02, mu_slope=0.0, mu_min=0.02)
    path = _make_line(2000.0, [(0.0, 0.0), (1000.0, -40.0)]).path("A", "B")
    a = _curves("compiled", tp, path, "service", True)
    assert isinstance(a, str) and "cannot brake at" in a and "-40.0 permille" in a
    assert a == _curves("python", tp, path, "service", True)
