"""The re-plan's search runs (netsim.tps.CoastTrials, issue #15): each trial of a coasting
point is, to the bit, the run a new SegmentRun of that plan makes from the same state
(netsim.driving._rest_time_s, what replan_rest called before), with the compiled and with
the Python kernel, on named states (mid-leg, accelerating, cruising, capped, held at a
signal then released; a coasting point behind, at, just ahead of and beyond the train; a
stall; a time limit too short) and on generated ones."""

from __future__ import annotations

import math

import random

import pytest

from netsim import tps
from netsim.driving import _rest_time_s, replan_rest, resume_run
from netsim.tps import CoastTrials, DrivingPlan, SegmentRun
from tests.netsim.bundled_cases import resolve

SEGS = [(("m7_10car", "peak"), ("babylon", "JAM", "LYN")),
        (("m7_10car", "offpeak"), ("babylon", "FPT", "MRK")),
        (("kim_chien_6car", "peak"), ("kim_chien_concave", "A", "B"))]


@pytest.fixture(autouse=True)
def _kernel_back():
    old = tps.KERNEL
    yield
    tps.KERNEL = old


def _state(kernel: str, seg: int, ticks: int, cap_w: float | None, regen: bool = True,
           dt: float = 1.0) -> SegmentRun:
    """A run of the flat-out plan (or a coasting one) stepped ``ticks`` ticks, capped."""
    tps.KERNEL = kernel            # (restored by the autouse fixture)
    tp, path = resolve(*SEGS[seg])
    run = SegmentRun(tp, path, DrivingPlan(regen=regen, braking="electric" if seg == 1 else "service"))
    for _ in range(ticks):
        if run.arrived:
            break
        run.advance(dt, cap_w)
    return run


def _check(state: SegmentRun, xs, dt: float = 2.0, horizon: float = 900.0) -> int:
    flat = DrivingPlan(regen=state.plan.regen, label="flat-out")
    trials = CoastTrials(resume_run(state, flat))
    fresh = CoastTrials(resume_run(state, flat))
    # first the run without a coasting point (as replan_rest): it keeps its tick-start states,
    # from which the later trials start where the coasting point cannot have mattered yet
    assert trials.time_s(None, dt, horizon) == _rest_time_s(state, flat, dt, horizon)
    if trials._kd is not None:
        assert trials._nrec >= 1
    n = 0
    for x in xs:
        ref = _rest_time_s(state, DrivingPlan(regen=state.plan.regen, coast_start_m=x), dt, horizon)
        got = trials.time_s(x, dt, horizon)
        assert got == ref, (x, got, ref)         # the same bits (or both None)
        assert fresh.time_s(x, dt, horizon) == ref     # (from the start: nothing kept)
        n += ref is not None
    if trials._kd is not None and max(xs) > state.s + 0.5 * (state.path.length_m - state.s) \
            and trials._nrec > 20:
        assert trials.skipped_ticks > 0            # (the kept states were used)
    return n


@pytest.mark.parametrize("kernel", ["compiled", "python"])
@pytest.mark.parametrize("seg,ticks,cap", [(0, 40, None), (0, 25, 1.5e6), (1, 70, None), (2, 30, 8e5)])
def test_trials_are_the_runs_of_new_plans(kernel, seg, ticks, cap):
    if kernel == "compiled" and tps.KERNEL != "compiled":
        pytest.skip("numba is not installed")
    state = _state(kernel, seg, ticks, cap)
    assert not state.arrived and state.v > 0
    trials = CoastTrials(resume_run(state, DrivingPlan()))
    assert (trials._kd is not None) == (kernel == "compiled")
    L = state.path.length_m
    s = state.s
    # behind, at, just ahead of the train, mid-rest, near the stop, beyond it
    assert _check(state, [0.0, s, s + 0.3, s + 5.0, 0.5 * (s + L), L - 20.0, L, L + 50.0]) >= 3


def test_a_stall_and_a_short_limit_are_none():
    # coasting from where it is at low speed on the concave alignment stops short: None
    state = _state("compiled" if tps.KERNEL == "compiled" else "python", 2, 4, None)
    trials = CoastTrials(resume_run(state, DrivingPlan()))
    assert trials.time_s(state.s, 2.0, 900.0) is None
    assert _rest_time_s(state, DrivingPlan(coast_start_m=state.s), 2.0, 900.0) is None
    # a limit shorter than the rest of the leg
    assert trials.time_s(None, 2.0, 5.0) is None
    assert trials.time_s(None, 2.0, 900.0) is not None
    # no limit: the kept states are as many as CoastTrials.REC_ROWS
    unbounded = CoastTrials(resume_run(state, DrivingPlan()))
    assert unbounded.time_s(None, 2.0, math.inf) == trials.time_s(None, 2.0, 900.0)


def test_held_then_released_state():
    # a train held at a signal, released: the re-plan's runs start from rest mid-leg
    state = _state("compiled" if tps.KERNEL == "compiled" else "python", 0, 0, None)
    state.set_movement_authority(state.curves.signal_curve(900.0))
    for _ in range(200):
        state.advance(1.0)
    assert state.held and state.v == 0.0
    state.set_movement_authority(None)
    L = state.path.length_m
    _check(state, [state.s, 1200.0, 0.5 * (state.s + L), L - 5.0])


def test_generated_states():
    rng = random.Random(15)
    kern = "compiled" if tps.KERNEL == "compiled" else "python"
    checked = 0
    for _ in range(25):
        seg, ticks = rng.randrange(3), rng.randrange(1, 120)
        cap, regen = rng.choice([None, 5e5, 2e6]), rng.random() < 0.5
        state = _state(kern, seg, ticks, cap, regen)
        if state.arrived:
            continue
        L = state.path.length_m
        fr = [rng.uniform(-0.1, 1.1) for _ in range(rng.randrange(1, 5))]
        _check(state, [state.s + f * (L - state.s) for f in fr], dt=rng.choice([1.0, 2.0, 3.0]))
        checked += 1
    assert checked >= 15


def test_replan_rest_is_unchanged_by_the_trials(monkeypatch):
    """replan_rest with the trials and with a new run per trial (the code before) choose the
    same plan, predicted time and number of runs."""
    import netsim.driving as driving

    def per_run(run):                  # a CoastTrials that makes a new SegmentRun per trial
        class Slow:
            def time_s(self, x, dt, horizon):
                return _rest_time_s(run, DrivingPlan(regen=run.plan.regen, coast_start_m=x), dt, horizon)
        return Slow()

    for seg, ticks, cap in [(0, 30, None), (0, 60, 1e6), (1, 50, None), (2, 20, None)]:
        state = _state("compiled" if tps.KERNEL == "compiled" else "python", seg, ticks, cap)
        flat_left = _rest_time_s(state, DrivingPlan(), 2.0, 900.0)
        for slack in (0.0, 3.0, 15.0, 60.0):
            left = flat_left + slack
            fast = replan_rest(state, left, 2.0, keep=True)
            with monkeypatch.context() as m:
                m.setattr(driving, "CoastTrials", per_run)
                slow = replan_rest(state, left, 2.0, keep=True)
            assert (fast.plan, fast.kind, fast.runs) == (slow.plan, slow.kind, slow.runs)
            assert fast.predicted_s == slow.predicted_s or (math.isnan(fast.predicted_s)
                                                            and math.isnan(slow.predicted_s))
