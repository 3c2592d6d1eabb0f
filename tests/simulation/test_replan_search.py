"""The re-plan's compiled search (netsim._tps_kernel.replan_search via
netsim.driving._replan_compiled, issue #15) against its references: the run-by-run search
(driving._replan_runs) with the compiled kernel's runs and with the Python kernel (the
reference kernel, as NETSIM_NO_NUMBA runs it). Every re-plan must be the same to the bit: its
kind, plan (coasting point), predicted time and number of runs; on named states (kept,
coasting, coasting from where the train is, flat-out, a stall of the coast-from-here run, a
train held at a signal and released, a plan of commands, the electric braking law, no
regeneration, without the keep test) and on generated ones over several lines and both
vehicles. And resume_run's state is the one a snapshot/restore round trip gives."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from netsim import driving, tps
from netsim.driving import _rest_time_s, replan_rest, resume_run
from netsim.tps import DrivingPlan, PlanCommand, SegmentRun
from tests.netsim.bundled_cases import resolve

pytestmark = pytest.mark.skipif(tps.KERNEL != "compiled", reason="numba is not installed")

SEGS = [(("m7_10car", "peak"), ("babylon", "JAM", "LYN")),
        (("m7_10car", "offpeak"), ("babylon", "FPT", "MRK")),
        (("m7_10car", "peak"), ("jamaica_eny", "JAM", "ENY")),
        (("m7_10car", "offpeak"), ("babylon_allen2022", "LYN", "RVC")),
        (("kim_chien_6car", "peak"), ("kim_chien_concave", "A", "B")),
        (("kim_chien_6car", "peak"), ("kim_chien_convex", "A", "B"))]


@pytest.fixture(autouse=True)
def _kernel_back():
    old = tps.KERNEL
    yield
    tps.KERNEL = old


def _plans(path):
    L = path.length_m
    return [DrivingPlan(target_speed_m_per_s=24.0, label="capped"),
            DrivingPlan(coast_start_m=0.55 * L, label="coast from 55 %"),
            DrivingPlan(regen=False, target_speed_m_per_s=27.0, braking="electric", label="electric, no regen"),
            DrivingPlan(coast_end_speed_m_per_s=12.0, label="coast to 12 m/s"),
            DrivingPlan(commands=(PlanCommand(0.0, "power", 30.0), PlanCommand(0.35 * L, "coast"),
                                  PlanCommand(0.6 * L, "power", 22.0), PlanCommand(0.8 * L, "coast")),
                        label="commands"),
            DrivingPlan(braking="electric", label="flat-out, electric")]


def _states(seg: int, plan: DrivingPlan, ticks: int, cap_w: float | None, dt: float = 1.0,
            hold_m: float | None = None) -> tuple[SegmentRun, SegmentRun]:
    """The same run stepped in both kernels (``ticks`` ticks, capped; ``hold_m``: held at a
    signal there, then released): (compiled, python)."""
    tp, path = resolve(*SEGS[seg])
    out = []
    for kernel in ("compiled", "python"):
        tps.KERNEL = kernel
        run = SegmentRun(tp, path, plan)
        if hold_m is not None:
            run.set_movement_authority(run.curves.signal_curve(hold_m))
        for i in range(ticks):
            if run.arrived:
                break
            run.advance(dt, cap_w)
        run.set_movement_authority(None)
        out.append(run)
    tps.KERNEL = "compiled"
    c, p = out
    assert (c._kd is not None) and (p._kd is None)
    assert c.snapshot() == p.snapshot()          # (the kernels step alike)
    return c, p


def _same(a, b) -> bool:
    return (a.plan, a.kind, a.runs) == (b.plan, b.kind, b.runs) and (
        a.predicted_s == b.predicted_s or (math.isnan(a.predicted_s) and math.isnan(b.predicted_s)))


def _check(c: SegmentRun, p: SegmentRun, left: float, dt: float, keep: bool = True):
    """The compiled search, the run-by-run search on compiled runs and the Python kernel's
    re-plan agree; returns the re-plan."""
    flat = DrivingPlan(regen=c.plan.regen, label="flat-out")
    horizon = max(left, 0.0) * 2.0 + 600.0
    snap = c.snapshot()
    got = replan_rest(c, left, dt, keep=keep)
    if keep and driving._is_flat_out(c.plan):
        runs = got                               # (kept without a run: no search)
    else:
        assert _same(got, driving._replan_compiled(c, flat, left, dt, keep, horizon))
        runs = driving._replan_runs(c, flat, left, dt, keep, horizon)
    tps.KERNEL = "python"
    ref = replan_rest(p, left, dt, keep=keep)
    tps.KERNEL = "compiled"
    assert _same(got, ref), (got, ref)
    assert _same(got, runs), (got, runs)
    assert c.snapshot() == snap                  # (the state is not moved)
    # the flat-out data the search used is left without a coasting point
    curves = c.curves if c.curves.serves("service", c.plan.regen) else c.curves.for_law("service", c.plan.regen)
    df, _ = curves.search_data(c.tp, c.plan.regen)
    k = tps._kernel_module
    p0 = int(df[k.H_P])
    assert df[p0 + k.P_HAS_CS] == 0.0 and df[p0 + k.P_CS] == 0.0
    return got


def _t_rest(run: SegmentRun, plan: DrivingPlan, dt: float) -> float:
    t = _rest_time_s(run, plan, dt, 3600.0)
    assert t is not None
    return t


def test_kinds_on_named_states():
    kinds = set()
    c, p = _states(0, DrivingPlan(coast_start_m=7000.0), 40, None)
    t_cur = _t_rest(c, c.plan, 2.0)
    t_flat = _t_rest(c, DrivingPlan(), 2.0)
    assert t_flat < t_cur - 20.0
    for left, kind in ((t_cur + 2.0, "kept"), (t_cur - 7.0, None), (t_flat - 5.0, "flat-out"),
                       (t_flat + 0.2, "flat-out"), (t_cur + 40.0, "coasting"), (t_cur + 400.0, "coasting")):
        rp = _check(c, p, left, 2.0)
        assert kind is None or rp.kind == kind, (left, rp)
        kinds.add(rp.kind)
    assert kinds == {"kept", "coasting", "flat-out"}
    # (coasting 13 km from where it is stops short: that run counts as late)
    assert _rest_time_s(c, DrivingPlan(coast_start_m=c.s), 2.0, 3600.0) is None
    # a short leg and a lot of time left: coasting from where it is
    c, p = _states(1, DrivingPlan(coast_start_m=2000.0), 40, None)
    rp = _check(c, p, _t_rest(c, DrivingPlan(), 2.0) + 200.0, 2.0)
    assert rp.kind == "coasting" and rp.plan.coast_start_m == c.s
    # without the keep test the same time left is re-planned, not kept
    assert _check(c, p, t_cur + 2.0, 2.0, keep=False).kind != "kept"
    # a flat-out plan is kept without a run
    c, p = _states(0, DrivingPlan(), 30, 1.5e6)
    rp = _check(c, p, 500.0, 2.0)
    assert (rp.kind, rp.runs) == ("kept", 0)


def test_a_stall_of_the_coast_from_here_run():
    # slow on the concave alignment: coasting from here stops short (a run counted late), so
    # the iteration starts by halving the bracket
    c, p = _states(4, DrivingPlan(target_speed_m_per_s=20.0), 4, None)
    assert _rest_time_s(c, DrivingPlan(coast_start_m=c.s), 2.0, 900.0) is None
    t_flat = _t_rest(c, DrivingPlan(), 2.0)
    for slack in (3.0, 20.0, 60.0):
        rp = _check(c, p, t_flat + slack, 2.0)
        assert rp.kind in ("coasting", "kept", "flat-out")


def test_held_then_released_and_the_plans():
    c, p = _states(0, DrivingPlan(coast_start_m=2000.0), 160, None, hold_m=900.0)
    assert c.v < 1.0
    t_flat = _t_rest(c, DrivingPlan(), 2.0)
    for slack in (-3.0, 4.0, 25.0, 90.0):
        _check(c, p, t_flat + slack, 2.0)
    for seg in (0, 2, 3, 5):
        tp, path = resolve(*SEGS[seg])
        for plan in _plans(path):
            c, p = _states(seg, plan, 35, 2.0e6)
            if c.arrived:
                continue
            t_flat = _t_rest(c, DrivingPlan(regen=plan.regen), 2.0)
            for slack in (1.0, 12.0, 45.0):
                _check(c, p, t_flat + slack, 2.0)


def test_generated_states():
    rng = random.Random(1515)
    checked, kinds = 0, set()
    for _ in range(40):
        seg = rng.randrange(len(SEGS))
        tp, path = resolve(*SEGS[seg])
        plan = rng.choice(_plans(path))
        dt_run = rng.choice([0.5, 1.0, 2.0])
        c, p = _states(seg, plan, rng.randrange(1, 150), rng.choice([None, 4e5, 1.2e6, 3e6]), dt_run,
                       hold_m=rng.choice([None, None, rng.uniform(0.2, 0.9) * path.length_m]))
        if c.arrived:
            continue
        dt = rng.choice([1.0, 2.0, 3.0])
        t_flat = _rest_time_s(c, DrivingPlan(regen=plan.regen), dt, 3600.0)
        base = t_flat if t_flat is not None else 100.0
        rp = _check(c, p, base + rng.uniform(-30.0, 150.0), dt, keep=rng.random() < 0.8)
        kinds.add(rp.kind)
        checked += 1
    assert checked >= 25 and kinds == {"kept", "coasting", "flat-out"}


def test_resume_is_the_snapshot_round_trip():
    """resume_run's new run (the state's kernel array, unpacked) against a run resumed by
    snapshot and restore (the code before): the same attributes, and the same kernel state
    after a tick."""
    rng = random.Random(7)
    for _ in range(12):
        seg = rng.randrange(len(SEGS))
        tp, path = resolve(*SEGS[seg])
        c, p = _states(seg, rng.choice(_plans(path)), rng.randrange(1, 120), rng.choice([None, 8e5]))
        for state in (c, p):
            for plan in (DrivingPlan(coast_start_m=0.7 * path.length_m), state.plan):
                new = resume_run(state, plan)
                old = SegmentRun(state.tp, state.path, plan, curves=state.curves)
                snap = list(state.snapshot())
                snap[3], snap[5], snap[6] = "accelerate", old.v_target, False
                old.restore(tuple(snap))
                assert new.snapshot() == old.snapshot()
                assert (new.phase, new.held, new.ma_curve) == ("accelerate", False, None)
                if new._kd is not None:
                    ref = np.zeros(tps._kernel_module.NS)
                    old._pack_into(ref)
                    assert np.array_equal(new._st, ref)
                if not new.arrived:
                    assert new.advance(1.0, 1e6) == old.advance(1.0, 1e6)
                    assert new.snapshot() == old.snapshot()
