"""Driving strategies and single-train profiles over one path.

Strategies (all produce a :class:`~netsim.tps.DrivingPlan`):

* flat-out: accelerate, cruise at the highest allowed speed, brake (minimum time);
* coasting from a position or to a coasting-termination speed;
* the general five-regime control of Kim & Chien (``000_…`` Fig. 4, Table 1): accelerate,
  1st coast from V_c1, cruise at V_M, 2nd coast from a position, brake; TC1-TC3;
* the scenarios of Allen (``001_…`` §5.2.2): I flat-out without regeneration, II the most
  coasting that still meets a running time (no regeneration), III flat-out with
  regeneration (IV, optimal coasting with regeneration, is the optimiser's); given a running
  time with slack, III brakes with the electric brake alone, or at the gentlest rate that
  keeps the time, where that saves energy (issue #13).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from netsim.foundation.errors import InputError
from netsim import tps
from netsim.line import Path
from netsim.tps import (REGIMES, CoastTrials, DrivingPlan, PathCurves, SegmentRun, StallError)
from netsim.foundation.units import G_M_PER_S2, J_PER_KWH, KMH_M_PER_S
from netsim.vehicle import TrainParams

DEFAULT_DT_S = 0.5           # the seeds' tick (000 Table 2)

_STALL_S = 1e9               # the running time a stalled run counts as [s]

CONTROLS = ("TC1", "TC2", "TC3")
SCENARIOS = ("I", "II", "III")


@dataclass
class ProfileResult:
    """A finished station-to-station run: time series and integrated totals."""

    train: TrainParams
    path: Path
    plan: DrivingPlan
    dt_s: float
    run: SegmentRun
    note: str = ""

    @property
    def running_time_s(self) -> float:
        return self.run.totals.time_s

    @property
    def net_energy_kwh(self) -> float:
        t = self.run.totals
        return (t.traction_elec_j + t.aux_j - t.regen_elec_j) / J_PER_KWH

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series (one row per integration step, values at the step start, plus
        the final row at arrival); power is the step's average electrical power."""
        recs = self.run.records or []
        tp = self.train
        n = len(recs) + 1
        out = {k: np.zeros(n) for k in (
            "time_s", "position_m", "speed_m_per_s", "acceleration_m_per_s2", "tractive_force_n",
            "braking_force_n", "electric_braking_force_n", "resistance_n", "grade_permille",
            "power_w", "energy_kwh")}
        regime = []
        e = 0.0
        for i, r in enumerate(recs):
            out["time_s"][i] = r.t
            out["position_m"][i] = r.s
            out["speed_m_per_s"][i] = r.v
            out["acceleration_m_per_s2"][i] = r.a
            out["tractive_force_n"][i] = r.f_t
            out["braking_force_n"][i] = r.f_b
            out["electric_braking_force_n"][i] = r.f_e
            out["resistance_n"][i] = r.r
            out["grade_permille"][i] = r.grade * 1000.0
            p = (r.e_trac_j - r.e_regen_j) / r.dt + tp.auxiliary_power_w if r.dt > 0 else 0.0
            out["power_w"][i] = p
            out["energy_kwh"][i] = e
            e += (r.e_trac_j - r.e_regen_j + tp.auxiliary_power_w * r.dt) / J_PER_KWH
            regime.append(r.regime)
        run = self.run
        out["time_s"][-1] = run.t
        out["position_m"][-1] = run.s
        out["speed_m_per_s"][-1] = run.v
        out["grade_permille"][-1] = self.path.grade_at(min(run.s, self.path.length_m)) * 1000.0
        out["energy_kwh"][-1] = e
        regime.append("stopped")
        out["regime"] = np.array(regime, dtype=object)
        return out

    def summary(self) -> dict[str, Any]:
        t = self.run.totals
        tp, path = self.train, self.path
        kwh = 1.0 / J_PER_KWH
        pe = tp.mass_kg * G_M_PER_S2 * (path.elevation_m(path.length_m) - path.elevation_m(0.0))
        # mechanical ledger: traction = dKE + resistance + dPE + braking  (dKE = 0 stop to stop)
        dke = 0.5 * tp.effective_mass_kg * self.run.v ** 2
        lhs = t.traction_work_j
        rhs = dke + t.resistance_work_j + pe + t.braking_work_j
        scale = max(abs(lhs), abs(t.braking_work_j), 1.0)
        speeds = [r.v for r in (self.run.records or [])] + [self.run.v]
        return {
            "line_path": f"{path.origin}-{path.destination}",
            "vehicle": tp.name,
            "load": tp.load,
            "dt_s": self.dt_s,
            "plan": self.plan.describe(),
            "running_time_s": t.time_s,
            "distance_m": self.run.s,
            "path_length_m": path.length_m,
            "stop_error_m": self.run.s - path.length_m,
            "traction_energy_kwh": t.traction_elec_j * kwh,
            "regenerated_energy_kwh": t.regen_elec_j * kwh,
            "auxiliary_energy_kwh": t.aux_j * kwh,
            "net_energy_kwh": (t.traction_elec_j + t.aux_j - t.regen_elec_j) * kwh,
            "net_traction_energy_kwh": (t.traction_elec_j - t.regen_elec_j) * kwh,
            "max_speed_m_per_s": max(speeds) if speeds else 0.0,
            "time_in_regime_s": dict(t.regime_time_s),
            "distance_in_regime_m": dict(t.regime_dist_m),
            "mechanical": {
                "traction_work_kwh": t.traction_work_j * kwh,
                "resistance_work_kwh": t.resistance_work_j * kwh,
                "grade_work_kwh": t.grade_work_j * kwh,
                "potential_energy_change_kwh": pe * kwh,
                "braking_work_kwh": t.braking_work_j * kwh,
                "electric_braking_work_kwh": t.regen_work_j * kwh,
                "friction_braking_work_kwh": (t.braking_work_j - t.regen_work_j) * kwh,
                "energy_balance_error": (lhs - rhs) / scale,
            },
            "note": self.note,
        }


def run_profile(tp: TrainParams, path: Path, plan: DrivingPlan, dt_s: float = DEFAULT_DT_S,
                *, record: bool = True, curves: PathCurves | None = None,
                max_time_s: float = 4 * 3600.0) -> ProfileResult:
    """Simulate one station-to-station run under ``plan`` with an ideal supply."""
    if not dt_s > 0:
        raise InputError("the tick must be positive", where="--dt-s")
    run = SegmentRun(tp, path, plan, record=record, curves=curves)
    while not run.arrived:
        run.advance(dt_s)
        if run.t > max_time_s:
            raise InputError(f"the train did not arrive within {max_time_s:.0f} s "
                             f"(at {run.s:.0f} m of {path.length_m:.0f} m)")
    return ProfileResult(tp, path, plan, dt_s, run)


# --------------------------------------------------------------------------- strategies

def flat_out_plan(regen: bool = True, max_speed_m_per_s: float = math.inf) -> DrivingPlan:
    return DrivingPlan(target_speed_m_per_s=max_speed_m_per_s, regen=regen, label="flat-out")


def flat_out_run(tp: TrainParams, path: Path, regen: bool = True, dt_s: float = DEFAULT_DT_S,
                 record: bool = False) -> ProfileResult:
    """The minimum-time run (accelerate, cruise, brake)."""
    return run_profile(tp, path, flat_out_plan(regen), dt_s, record=record)


def first_reach_position(res: ProfileResult, v: float) -> float | None:
    """Where a recorded run first reaches speed v [m]."""
    for r in res.run.records or []:
        if r.v >= v - 1e-6:
            return r.s
    return None


def coast_for_running_time(tp: TrainParams, path: Path, running_time_s: float, *,
                           max_speed_m_per_s: float = math.inf, regen: bool = False,
                           dt_s: float = DEFAULT_DT_S, tolerance_m: float = 0.05,
                           curves: PathCurves | None = None,
                           lower_speed: bool = False) -> ProfileResult:
    """Scenario II of 001: cruise at the top speed, then coast as early as the running time
    allows (:func:`earliest_on_time` on the coasting point; running time falls as the point
    moves on).

    If even coasting from the top speed arrives early, ``lower_speed`` lowers the speed the
    train accelerates to before coasting until it arrives on time (accelerate, coast, brake);
    otherwise the early arrival is returned and said in the note."""
    base = DrivingPlan(target_speed_m_per_s=max_speed_m_per_s, regen=regen)
    if curves is None:
        curves = PathCurves(tp, path, v_cap=min(max_speed_m_per_s, tp.max_speed_m_per_s))
    fast = run_profile(tp, path, base, dt_s, curves=curves)
    if running_time_s <= fast.running_time_s + 1e-9:
        fast.note = (f"running time {running_time_s:.1f} s is not more than the flat-out time "
                     f"{fast.running_time_s:.1f} s: flat-out, no coasting")
        fast.plan = DrivingPlan(max_speed_m_per_s, regen=regen, label="scenario II (flat-out)")
        return fast
    v_top = fast.summary()["max_speed_m_per_s"]
    lo = first_reach_position(fast, v_top - 1e-3) or 0.0   # earliest sensible coasting point
    hi = path.length_m

    def attempt(x: float) -> ProfileResult | None:
        try:
            return run_profile(tp, path, DrivingPlan(max_speed_m_per_s, coast_start_m=x, regen=regen,
                                                     label="scenario II"), dt_s, curves=curves)
        except StallError:
            return None
    longest = attempt(lo)
    if longest is not None and longest.running_time_s <= running_time_s:
        if not lower_speed:
            longest.note = (f"coasting from {lo:.0f} m (as soon as the top speed is reached) takes "
                            f"{longest.running_time_s:.1f} s, within the {running_time_s:.1f} s allowed")
            return longest
        return _coast_from_lower_speed(tp, path, running_time_s, v_top, regen, dt_s, longest)
    found = earliest_on_time(attempt, lo, hi, running_time_s, xtol=tolerance_m, known={lo: longest})
    best = found[1] if found is not None else fast
    best.note = f"coasting from {best.plan.coast_start_m:.1f} m meets {running_time_s:.1f} s"
    return best


def earliest_on_time(run: Callable[[float], ProfileResult | None], lo: float, hi: float,
                     running_time_s: float, *, xtol: float, maxiter: int = 40,
                     known: dict[float, ProfileResult | None] | None = None
                     ) -> tuple[float, ProfileResult] | None:
    """The smallest x in [lo, hi] whose run arrives within ``running_time_s`` [s], for a run
    that gets slower as x falls (a coasting point or a speed; ``run`` returns None for a
    stall, which counts as late). Returns (x, its run) to ``xtol``, or None if even ``hi``
    is late.

    Brent's method (``scipy.optimize.brentq``) on t(x) - T; the on-time run with the smallest
    x it tried is returned, so the result never arrives late. scipy.optimize is imported here,
    not with the module (it takes 0.65 s, and a plain simulation never needs it)."""
    from scipy.optimize import brentq
    runs: dict[float, ProfileResult | None] = dict(known or {})

    def late_s(x: float) -> float:
        if x not in runs:
            runs[x] = run(x)
        r = runs[x]
        return (r.running_time_s if r is not None else _STALL_S) - running_time_s
    if late_s(hi) > 0:
        return None
    if late_s(lo) > 0:
        brentq(late_s, lo, hi, xtol=xtol, maxiter=maxiter, disp=False)
    x = min(x for x, r in runs.items() if r is not None and r.running_time_s <= running_time_s)
    return x, runs[x]


def _coast_from_lower_speed(tp, path, running_time_s, v_top, regen, dt_s, fallback) -> ProfileResult:
    """Accelerate to v, coast, brake: the lowest v (to 0.02 m/s) that arrives on time."""
    def attempt(v: float) -> ProfileResult | None:
        try:
            return run_profile(tp, path, DrivingPlan(v, cruise=False, regen=regen, label="coast from speed"),
                               dt_s, record=False)
        except StallError:
            return None
    found = earliest_on_time(attempt, 1.0, v_top, running_time_s, xtol=0.02)
    best = found[1] if found is not None else fallback
    best.note = (f"accelerate to {best.plan.target_speed_m_per_s * 3.6:.1f} km/h, coast and brake: "
                 f"{best.running_time_s:.1f} s of {running_time_s:.1f} s")
    return best


def scenario_plan(scenario: str, tp: TrainParams, path: Path, *, running_time_s: float | None,
                  max_speed_m_per_s: float = math.inf, dt_s: float = DEFAULT_DT_S) -> ProfileResult:
    """Scenarios I, II, III of 001 §5.2.2 (III with a running time: the gentlest on-time
    braking, :func:`_gentlest_on_time_braking`)."""
    if scenario == "I":
        return run_profile(tp, path, DrivingPlan(max_speed_m_per_s, regen=False, label="scenario I"), dt_s)
    if scenario == "III":
        flat = run_profile(tp, path, DrivingPlan(max_speed_m_per_s, regen=True, label="scenario III"), dt_s)
        if running_time_s is None or running_time_s <= flat.running_time_s + 1e-9 or tp.regen_max_power_w <= 0:
            return flat
        return _gentlest_on_time_braking(tp, path, running_time_s, max_speed_m_per_s, dt_s, flat)
    if scenario == "II":
        if running_time_s is None:
            raise InputError("scenario II (the most coasting that meets a running time) needs "
                             "the running time", where="--running-time-s")
        return coast_for_running_time(tp, path, running_time_s, max_speed_m_per_s=max_speed_m_per_s,
                                      regen=False, dt_s=dt_s)
    raise InputError(f"unknown scenario '{scenario}' (expected one of {', '.join(SCENARIOS)}; "
                     "IV is `netsim optimise profile`)", where="--scenario")


def _gentlest_on_time_braking(tp, path, running_time_s, max_speed_m_per_s, dt_s, flat) -> ProfileResult:
    """Scenario III with time to spare: flat-out driving, braking as electrically as the
    running time allows (issue #13). The electric brake alone if that arrives on time, else
    the lowest constant rate (blended, electric first; to 0.01 m/s^2) that does; kept only
    where it saves net energy (traction + auxiliaries - regenerated) over the flat-out run."""
    def attempt(law) -> ProfileResult:
        return run_profile(tp, path, DrivingPlan(max_speed_m_per_s, regen=True, braking=law,
                                                 label="scenario III (electric braking)"), dt_s)
    best = attempt("electric")
    if best.running_time_s > running_time_s:
        found = earliest_on_time(attempt, 0.05, tp.max_decel_m_per_s2, running_time_s, xtol=0.01)
        best = found[1] if found is not None else flat
    if best is flat or best.net_energy_kwh >= flat.net_energy_kwh:
        return flat
    law = best.plan.braking
    best.note = (f"braking {'with the electric brake alone' if law == 'electric' else f'at {law:.2f} m/s^2'}: "
                 f"{best.running_time_s:.1f} s of {running_time_s:.1f} s, "
                 f"{flat.net_energy_kwh - best.net_energy_kwh:.2f} kWh less than flat-out")
    return best


def kim_chien_plan(control: str, alignment: str, *, v_m: float = 105 * KMH_M_PER_S,
                   v_c1: float | None = None, coast2_start_m: float = 1828.0,
                   regen: bool = False) -> DrivingPlan:
    """The train controls of 000 Table 1 for a level, convex or concave alignment.

    Defaults are Table 2: V_M 105 km/h, 1st coast at 89 km/h (97 km/h on concave), 2nd coast
    from 1,828 m. Convex here is the dipped profile (d > 0: down first), concave the hump.
    """
    if control not in CONTROLS:
        raise InputError(f"unknown control '{control}' (expected TC1, TC2 or TC3)", where="--control")
    if alignment not in ("level", "convex", "concave"):
        raise InputError(f"unknown alignment '{alignment}'", where="alignment")
    if v_c1 is None:
        v_c1 = (97 if alignment == "concave" else 89) * KMH_M_PER_S
    label = f"{control} {alignment}"
    if control == "TC1":                                   # Ma + Mv + Mb
        return DrivingPlan(v_m, regen=regen, label=label)
    if control == "TC2":
        if alignment == "level":                           # Ma + Mv + Mc2 + Mb
            return DrivingPlan(v_m, coast_start_m=coast2_start_m, regen=regen, label=label)
        if alignment == "convex":                          # Ma + Mc1 + Mv + Mc2 + Mb
            return DrivingPlan(v_m, coast1_speed_m_per_s=v_c1, coast_start_m=coast2_start_m,
                               regen=regen, label=label)
        return DrivingPlan(v_m, coast1_speed_m_per_s=v_c1, regen=regen, label=label)  # Ma+Mc1+Mv+Mb
    # TC3 has no cruising: the train coasts from V_M (or from the 2nd coasting point if it
    # comes first); at V_M on a down-grade it brakes to hold the limit
    if alignment == "level":                               # Ma + Mc2 + Mb
        return DrivingPlan(v_m, coast_start_m=coast2_start_m, cruise=False, regen=regen, label=label)
    if alignment == "convex":                              # Ma + Mc1 + Mc2 + Mb
        return DrivingPlan(v_m, coast1_speed_m_per_s=v_c1, coast_start_m=coast2_start_m,
                           cruise=False, regen=regen, label=label)
    return DrivingPlan(v_m, coast1_speed_m_per_s=v_c1, cruise=False,   # Ma + Mc1 + Mb
                       regen=regen, label=label)


__all__ = ["ProfileResult", "run_profile", "flat_out_plan", "flat_out_run", "coast_for_running_time",
           "scenario_plan", "kim_chien_plan", "earliest_on_time", "DEFAULT_DT_S", "REGIMES"]


# --------------------------------------------------------------------------- re-planning
# The simulation's driver re-decides the rest of a leg after a disturbance (held at a signal,
# traction curtailed by the network, a late departure): the rest is planned from the train's
# current position, speed and time. A full optimisation (the DP) from an arbitrary mid-leg
# state costs seconds; the rule used instead is the coasting family of the kernel (power at
# full effort, cruise, coast from x, brake), which is the structure of the energy-optimal
# control on a level line (power - hold - coast - brake, Howlett & Pudney), searched for the
# most coasting that still meets the time left. It needs one run of the rest of the leg to
# know the flat-out time and about ten more for the coasting point (a few ms in all).

REPLAN_XTOL_M = 10.0         # coasting-point tolerance of a re-plan [m]
REPLAN_EARLY_TOL_S = 1.0     # a re-plan may arrive this much early [s]


def resume_run(state: SegmentRun, plan: DrivingPlan, curves: PathCurves | None = None) -> SegmentRun:
    """A new run of ``state``'s path under ``plan`` that continues from ``state``'s position,
    speed, time and totals (the kernel's snapshot/restore), starting in the powering phase
    (the driver has just re-decided); no movement authority is set."""
    run = SegmentRun(state.tp, state.path, plan, curves=curves or state.curves)
    run.resume_from(state)
    return run


def _rest_time_s(state: SegmentRun, plan: DrivingPlan, dt_s: float, max_time_s: float) -> float | None:
    """Time from ``state`` to the stop under ``plan`` (ideal supply, no signals) [s];
    None if the train would stall short of the platform or takes longer than max_time_s."""
    run = resume_run(state, plan)
    t0 = run.t
    try:
        if not run.run_to_arrival(dt_s, max_time_s):      # (one compiled call for the rest)
            return None
    except StallError:
        return None
    return run.t - t0


@dataclass
class Replan:
    plan: DrivingPlan
    kind: str                  # "flat-out" | "coasting"
    predicted_s: float         # predicted time to the stop [s]
    runs: int                  # rest-of-leg runs it took


REPLAN_KEEP_LATE_S = 5.0     # the current plan is kept if it arrives at most this late [s]
REPLAN_KEEP_EARLY_S = 10.0   # ... and at most this early [s]


_FLAT = {regen: DrivingPlan(regen=regen, label="flat-out") for regen in (False, True)}   # (frozen)


def replan_rest(state: SegmentRun, time_left_s: float, dt_s: float, *, keep: bool = False) -> Replan:
    """Re-plan the rest of ``state``'s leg to arrive within ``time_left_s`` [s]: flat-out
    when that is not more than the flat-out time left (late: recover as much as possible),
    otherwise the latest-arriving on-time coasting point (the most coasting); a plan that
    would coast to a stop short of the platform is never chosen (such runs count as late).

    ``keep``: first try the train's current plan from its state; if it still reaches the
    platform within [-REPLAN_KEEP_EARLY_S, +REPLAN_KEEP_LATE_S] of the time left, keep it
    (kind "kept"; one run instead of about ten)."""
    flat = _FLAT[bool(state.plan.regen)]
    horizon = max(time_left_s, 0.0) * 2.0 + 600.0
    if keep and _is_flat_out(state.plan):
        # a disturbance only ever makes a train later, and flat-out is already the fastest
        return Replan(state.plan, "kept", math.nan, 0)
    if state._kd is not None and tps.KERNEL == "compiled" and tps._kernel_module is not None:
        return _replan_compiled(state, flat, time_left_s, dt_s, keep, horizon)
    return _replan_runs(state, flat, time_left_s, dt_s, keep, horizon)


def _replan_runs(state: SegmentRun, flat: DrivingPlan, time_left_s: float, dt_s: float, keep: bool,
                 horizon: float) -> Replan:
    """replan_rest's search run by run (the Python kernel's, and the reference of
    :func:`_replan_compiled`)."""
    if keep:
        t_cur = _rest_time_s(state, state.plan, dt_s, horizon)
        if t_cur is not None and -REPLAN_KEEP_EARLY_S <= t_cur - time_left_s <= REPLAN_KEEP_LATE_S:
            return Replan(state.plan, "kept", t_cur, 1)
    # the flat-out run and the coasting runs differ only in the coasting point: one set-up
    trials = CoastTrials(resume_run(state, flat))
    t_flat = trials.time_s(None, dt_s, horizon)
    n0 = 2 if keep else 1
    if t_flat is None:         # cannot happen on a sound line; keep the kernel's message
        return Replan(flat, "flat-out", math.nan, n0)
    if time_left_s <= t_flat + 0.5 * dt_s:
        return Replan(flat, "flat-out", t_flat, n0)
    # the coasting point x in [s, L]: t(x) falls as x moves on (t(L) = t_flat <= time left);
    # Illinois regula falsi on t(x) - T, stopped once a run arrives no more than
    # REPLAN_EARLY_TOL_S early (a driver's precision; 3-5 runs) or the bracket is REPLAN_XTOL_M;
    # a stall counts as late and halves the bracket
    regen = state.plan.regen
    mk = lambda x: DrivingPlan(regen=regen, coast_start_m=x, label="re-plan")   # noqa: E731
    lo, hi = state.s, state.path.length_m
    n = n0
    t_lo = trials.time_s(lo, dt_s, horizon)
    n += 1
    if t_lo is not None and t_lo <= time_left_s:
        return Replan(mk(lo), "coasting", t_lo, n)
    f_hi = t_flat - time_left_s
    best = (hi, t_flat)
    f_lo = (t_lo - time_left_s) if t_lo is not None else None
    side = 0
    for _ in range(30):
        if hi - lo <= REPLAN_XTOL_M or time_left_s - best[1] <= REPLAN_EARLY_TOL_S:
            break
        if f_lo is None or f_lo == f_hi:
            x = 0.5 * (lo + hi)
        else:
            x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
            x = min(max(x, lo + 0.5 * REPLAN_XTOL_M), hi - 0.5 * REPLAN_XTOL_M)
        t = trials.time_s(x, dt_s, horizon)
        n += 1
        if t is not None and t <= time_left_s:
            hi, f_hi = x, t - time_left_s
            best = (x, t)
            if side == -1 and f_lo is not None:
                f_lo *= 0.5
            side = -1
        else:
            lo, f_lo = x, (t - time_left_s) if t is not None else None
            if side == 1:
                f_hi *= 0.5
            side = 1
    x, t = best
    if x >= state.path.length_m:
        return Replan(flat, "flat-out", t_flat, n)
    return Replan(mk(x), "coasting", t, n)


_SEARCH_REC: list[np.ndarray] = []    # the compiled search's buffer of kept states (one, reused)
_SEARCH_SIGNATURE = ("void(float64[::1], float64[::1], float64, float64[::1], float64, float64, float64, float64, "
                     "boolean, float64, float64, float64, float64[:, ::1], float64, float64, float64[::1])")
_search_entry: list = []


def _search_call(*args) -> None:
    """netsim._tps_kernel.replan_search through its entry point for the one signature it is
    called with (:func:`netsim.tps._entry_point`: the dispatcher's type checks of its 16
    arguments were a tenth of a kept re-plan's time); the arguments are made here, in that
    signature's types."""
    if not _search_entry:
        _search_entry.append(tps._entry_point(tps._kernel_module.replan_search, _SEARCH_SIGNATURE))
    _search_entry[0](*args)


def _replan_compiled(state: SegmentRun, flat: DrivingPlan, time_left_s: float, dt_s: float, keep: bool,
                     horizon: float) -> Replan:
    """:func:`_replan_runs` in one compiled call (netsim._tps_kernel.replan_search): the same
    runs from the same states, the same arithmetic and stopping rules, so the same plan,
    predicted time and number of runs (tests/simulation/test_replan_search.py); no
    SegmentRun or CoastTrials is built for it. ``state`` steps in the compiled kernel."""
    k = tps._kernel_module
    regen = state.plan.regen
    curves = state.curves
    if not curves.serves(flat.braking, regen):
        curves = curves.for_law(flat.braking, regen)
    tp = state.tp
    df, a_hi = curves.search_data(tp, regen)
    if state._synced:
        st = state._st
    else:
        st = np.empty(k.NS)
        state._pack_into(st)
    if not _SEARCH_REC:
        _SEARCH_REC.append(np.empty((CoastTrials.REC_ROWS, k.NS)))
    out = np.empty(6)
    _search_call(state._kd, st, state.v_cap, df, min(flat.target_speed_m_per_s, tp.max_speed_m_per_s), dt_s,
                 horizon, time_left_s, keep, REPLAN_KEEP_EARLY_S, REPLAN_KEEP_LATE_S, a_hi, _SEARCH_REC[0],
                 REPLAN_XTOL_M, REPLAN_EARLY_TOL_S, out)
    kind, x, t, runs = int(out[k.R_KIND]), float(out[k.R_X]), float(out[k.R_T]), int(out[k.R_RUNS])
    if kind == k.R_NO_PROGRESS:
        raise RuntimeError(f"TPS made no progress at s={float(out[k.R_S])} v={float(out[k.R_V])}")
    if kind == k.R_KEPT:
        return Replan(state.plan, "kept", t, runs)
    if kind == k.R_FLAT:
        return Replan(flat, "flat-out", t, runs)
    return Replan(DrivingPlan(regen=regen, coast_start_m=x, label="re-plan"), "coasting", t, runs)


def _is_flat_out(plan: DrivingPlan) -> bool:
    return (not plan.commands and plan.coast_start_m is None and plan.coast_end_speed_m_per_s is None
            and plan.coast1_speed_m_per_s is None and plan.cruise and math.isinf(plan.target_speed_m_per_s))


