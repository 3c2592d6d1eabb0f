"""The time-driven train performance simulation (TPS) kernel.

Pure physics over two narrow protocols: :class:`~netsim.vehicle.TrainParams` (rolling
stock, SI) and :class:`~netsim.line.Path` (one direction between two stations). No SimPy,
pandas or matplotlib here.

Equations (Kim & Chien 2010, seed ``000_…``; SI throughout); the force laws themselves live
in :mod:`netsim.physics` (one source, shared with the optimiser), this module integrates them:

* tractive effort  F_t = min(eta P / v, mu(v) m g cos(theta), F_max, F_curve(v))  (Eq. 2-5),
  and the comfort limit  m_eff a <= m_eff a_max  (Eq. 12);
* resistance  R = A + B v + C v_r|v_r| (modified Davis Eq. 6-7, see :mod:`netsim.vehicle`)
  plus curvature; grade force  F_g = m g sin(theta);
* motion  m_eff a = F_t - F_b - R - F_g,  m_eff = rho m  (Eq. 8-9);
* integration  v' = v + a dt,  s' = s + (v + v') dt / 2  (Eq. 14-15), forces held over a
  step; steps are split at events (a target speed reached, a coasting point, the braking
  curve met) so regime changes land exactly where they should;
* braking follows a braking curve from backward integration (:meth:`Curve.braking`),
  at the comfort deceleration (Eq. 10-11, 13) unless adhesion limits it, so a stop lands
  on its point to rounding;
* electrical power at the shoe: traction  F_t v / eta + auxiliaries;  regeneration
  -F_e v eta_r (seed ``001_…`` Eq. 4.19, regeneration coefficient), where F_e is the part of
  the braking force the electric brake takes (force, power and minimum-speed limited); the
  rest is friction.

Energies are integrated per step as work over the step distance (F ds), so the mechanical
ledger traction = d(kinetic, rotating mass included) + resistance + grade + braking closes
to rounding; electrical energy is traction work / eta and regenerated work x eta_r.
"""

from __future__ import annotations

import bisect
import importlib.util
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from netsim.foundation.units import G_M_PER_S2
from netsim.line import Path
from netsim.physics import (ELECTRIC, SERVICE, braking_deceleration_m_per_s2, braking_rate_m_per_s2,
                            check_braking_law, comfort_traction_limit_n, electric_brake_force_n, grade_force_n,
                            max_braking_force_n, max_tractive_force_n, running_resistance_n)
from netsim.vehicle import CURVATURE_N_PER_KG_DEG, TrainParams

GRID_M = 1.0            # resolution of braking curves [m]
_EPS_V = 1e-9

# regimes (labels in outputs)
ACCELERATE, COAST1, CRUISE, COAST, BRAKE, STOPPED = (
    "accelerate", "coast1", "cruise", "coast", "brake", "stopped")
REGIMES = (ACCELERATE, COAST1, CRUISE, COAST, BRAKE)
_PHASES = REGIMES + (STOPPED,)                       # the compiled kernel's phase codes
_PHASE_CODE = {ph: float(i) for i, ph in enumerate(_PHASES)}

# Which kernel steps a SegmentRun (read when the run is made): "compiled" (numba,
# netsim._tps_kernel; the default where numba is installed and NETSIM_NO_NUMBA is not set)
# or "python" (the reference, the methods of SegmentRun below). A run that records its
# steps (record=True) always uses the Python kernel.
KERNEL = ("python" if os.environ.get("NETSIM_NO_NUMBA", "") not in ("", "0")
          or importlib.util.find_spec("numba") is None else "compiled")
_kernel_module = None
_kernel_advance = _kernel_run = _kernel_rec = _kernel_on = None
_ADVANCE_SIGNATURE = "float64(float64[::1], float64[::1], float64[::1], boolean, float64, boolean, float64)"


def _compiled_kernel():
    """netsim._tps_kernel, imported on first use (numba takes a while to load); None if
    it cannot be (then the Python kernel steps)."""
    global _kernel_module, _kernel_advance, _kernel_run, _kernel_rec, _kernel_on, KERNEL
    if _kernel_module is None:
        try:
            from netsim import _tps_kernel
        except ImportError:          # numba missing or broken: the reference kernel
            KERNEL = "python"
            return None
        _kernel_advance = _entry_point(_tps_kernel.advance)
        _kernel_run = _entry_point(_tps_kernel.run_to_arrival)
        _kernel_rec = _entry_point(_tps_kernel.run_recording, "int64(float64[::1], float64[::1], "
                                   "float64[::1], float64, float64[:, ::1])")
        _kernel_on = _entry_point(_tps_kernel.run_on,
                                  "float64(float64[::1], float64[::1], float64[::1], float64, float64)")
        _kernel_module = _tps_kernel
    return _kernel_module


def _entry_point(fn, signature: str = _ADVANCE_SIGNATURE):
    """A kernel function compiled (or loaded from numba's cache) for the one signature it is
    called with, as its entry point: that skips the dispatcher's type resolution (half a
    microsecond of a tick's two or three)."""
    try:
        return fn.compile(signature)
    except (AttributeError, KeyError, IndexError, TypeError):
        return fn                    # another numba: the dispatcher


# The day simulation's batch step (netsim._tps_kernel.step_trains, one compiled call for every
# train on the line): the layout of its per-train rows, here so that the Python side needs no
# numba.
NS_STATE = 30          # a run's kernel state (netsim._tps_kernel.NS)
# FS: the train's fields
(F_ON, F_READY, F_DIR, F_ORIGIN, F_AUX, F_POWER, F_CURT_AT, F_FSP, F_ARR_T, F_RUNNING, F_HAS_RUN,
 F_HAS_MA, F_MA_LEN, F_STALE, F_INDEX, F_TRACK, F_SNAPPED, F_SNAP_FSP, F_LEN, F_SIGNAL, F_JUNCTION,
 F_EXIT) = range(22)
NF = 22
# (F_SIGNAL: the next signal's chainage, F_JUNCTION: the first junction held, F_EXIT: the far end
# of the first block held, nan: none; the head or the tail passing one is an event)
# EN: energy counters and the driver's state (ENERGY_KEYS, in that order)
ENERGY_KEYS = ("traction_j", "regen_j", "aux_j", "distance_m", "regen_on_board_j", "signal_wait_s",
               "signal_stops", "waiting", "restricted", "curtailed", "curtailed_s", "replan_due")
(E_TRACTION, E_REGEN, E_AUX, E_DIST, E_ONBOARD, E_WAIT_S, E_STOPS, E_WAITING, E_RESTRICTED,
 E_CURTAILED, E_CURTAILED_S, E_REPLAN_DUE) = range(12)
NE = len(ENERGY_KEYS)
# OUT rows (one column per train on the line): the tick's series (time, train index,
# chainage, speed, power, voltage, track: the simulation's series order), then whether the
# supply may ask for a re-run, and the events (2: arrived, 1: passed a signal or cleared a
# junction or block: DaySimulation.release_cleared_blocks has work)
O_TIME, O_TRAIN, O_X, O_SPEED, O_POWER, O_VOLT, O_TRACK, O_RESTEP_OK, O_EVENT = range(9)
NO = 9
# FL: what the Python side must do for a train after a call
FL_REPLAN, FL_SIGNAL_STOP, FL_DEPART, FL_CURTAILED, FL_ERROR = 1, 2, 4, 8, 16


class StallError(RuntimeError):
    """The plan makes the train stop short of its destination (e.g. coasting uphill)."""


COMMAND_MODES = ("power", "coast", "brake")


@dataclass(frozen=True)
class PlanCommand:
    """From ``start_m`` on (until the next command): ``power`` = drive towards
    ``speed_m_per_s`` with full effort and hold it (drifting down to it without power if
    faster), ``coast`` = no traction, or ``brake`` = brake down to ``speed_m_per_s`` and
    hold it: at the target deceleration ``decel_m_per_s2`` [m/s^2] (capped at the comfort
    rate and by adhesion; the electric brake takes what it can, as the vehicle blends), or,
    with ``electric_only``, with the electric brake alone at its force and power limits
    (comfort-capped, and capped at ``decel_m_per_s2`` if that is > 0; no friction, so below
    the brake's minimum speed it coasts). Braking for stops and limits always applies: a
    gentle command that meets the stop's braking curve follows that curve (friction where
    the stop demands it)."""

    start_m: float
    mode: str            # "power" | "coast" | "brake"
    speed_m_per_s: float = 0.0
    decel_m_per_s2: float = 0.0
    electric_only: bool = False

    def describe(self) -> dict[str, Any]:
        d: dict[str, Any] = {"start_m": self.start_m, "mode": self.mode, "speed_m_per_s": self.speed_m_per_s}
        if self.mode == "brake":
            d["decel_m_per_s2"] = self.decel_m_per_s2
            d["electric_only"] = self.electric_only
        return d


@dataclass(frozen=True)
class DrivingPlan:
    """What the driver (or the optimiser) does between two stops.

    * ``target_speed_m_per_s``: speed held when cruising (V_M); capped by limits.
    * ``coast1_speed_m_per_s``: 1st coasting of ``000_…`` (starts when accelerating through
      V_c1, ends when the speed reaches V_M; then cruise).
    * ``coast_start_m``: 2nd coasting from this path position until the braking curve.
    * ``coast_end_speed_m_per_s``: coasting-termination speed of ``001_…`` (V_c): coast from
      where the cruise meets the coasting curve that reaches the braking curve at V_c.
    * ``regen``: use the regenerative brake (scenarios III/IV); otherwise friction only.
    * ``braking``: the law of the braking curves before the stop and every limit drop:
      ``"service"`` (the comfort rate, blended as the vehicle blends), ``"electric"`` (the
      electric brake alone at its force and power limits; friction only below its minimum
      speed, at the comfort rate) or a target deceleration [m/s^2]. Signals' braking curves
      are always the service brake's.
    * ``commands``: a position-triggered plan (e.g. exported by the optimiser); when given it
      replaces the phase logic above, and ``target_speed_m_per_s`` is only the overall cap.
    """

    target_speed_m_per_s: float = math.inf
    coast1_speed_m_per_s: float | None = None
    coast_start_m: float | None = None
    coast_end_speed_m_per_s: float | None = None
    regen: bool = True
    cruise: bool = True                   # False: no cruising (TC3 of 000): coast at V_M
    commands: tuple[PlanCommand, ...] = ()
    label: str = ""
    braking: str | float = SERVICE

    def describe(self) -> dict[str, Any]:
        return {
            "target_speed_m_per_s": None if math.isinf(self.target_speed_m_per_s) else self.target_speed_m_per_s,
            "coast1_speed_m_per_s": self.coast1_speed_m_per_s,
            "coast_start_m": self.coast_start_m,
            "coast_end_speed_m_per_s": self.coast_end_speed_m_per_s,
            "regen": self.regen,
            "cruise": self.cruise,
            "commands": [c.describe() for c in self.commands],
            "label": self.label,
            "braking": self.braking,
        }


# ---------------------------------------------------------------------------------------
# forces on a path: the force laws are :mod:`netsim.physics`; these add where on the path

def resistance_n(tp: TrainParams, path: Path, s: float, v: float) -> float:
    """Running resistance at path position s (Davis polynomial + curvature) [N]; grade excluded."""
    return running_resistance_n(tp, v, path.curvature_at(s))


def braking_deceleration(tp: TrainParams, path: Path, s: float, v: float, law: str | float = SERVICE,
                         regen: bool = True) -> float:
    """Deceleration a braking law applies at path position s [m/s^2]
    (:func:`netsim.physics.braking_deceleration_m_per_s2`)."""
    g = path.grade_at(s)
    return braking_deceleration_m_per_s2(tp, v, g, resistance_n(tp, path, s, v) + grade_force_n(tp, g),
                                         law, regen)


def _no_brake(tp: TrainParams, path: Path, s: float) -> ValueError:
    return ValueError(f"the train cannot brake at {s:.1f} m of {path.origin}-{path.destination} "
                      f"(grade {path.grade_at(s) * 1000:.1f} permille): its adhesion-limited brake "
                      "does not hold it there")


@dataclass
class Curve:
    """A speed curve on a regular grid (v^2 linear between points) over [s0, s0 + n h]."""

    s0: float
    h: float
    v2: list[float]
    s_end: float

    @classmethod
    def braking(cls, tp: TrainParams, path: Path, s_target: float, v_target: float = 0.0,
                v_top: float | None = None, law: str | float = SERVICE, regen: bool = True,
                data: np.ndarray | None = None) -> "Curve":
        """The braking curve of a law into (s_target, v_target), integrated backward on the
        grid GRID_M (midpoint rule) until it passes v_top (x 1.05, + 1 m^2/s^2) or the path's
        start. Where the law gives no deceleration at all (a descent steeper than the
        electric brake or the lower rate can hold the train on), friction blends in at the
        service rate there: an envelope must slow the train towards its target. A grade no
        brake holds the train on is a ValueError naming the place.

        Integrated by the compiled kernel where it steps runs (``data``: this train and
        path flattened by :func:`_flatten_base`, built here if not given), else in Python
        (the reference; the same points, tests/simulation/test_compiled_kernel.py)."""
        vt = tp.max_speed_m_per_s if v_top is None else v_top
        v2_stop = vt * vt * 1.05 + 1.0
        h = GRID_M
        if KERNEL == "compiled" and _compiled_kernel() is not None:
            if data is None:
                data = _flatten_base(tp, path)
            rate = braking_rate_m_per_s2(tp, law)
            out = np.empty(int((s_target + 1e-9) / h) + 2)
            n = _kernel_module.braking_curve(data, law == ELECTRIC, law == SERVICE, float(rate), bool(regen),
                                             float(s_target), v_target * v_target, v2_stop, h, out)
            if n < 0:
                raise _no_brake(tp, path, s_target - (-n - 0.5) * h)
            vals = out[n - 1::-1].tolist()
            return cls(s0=s_target - (n - 1) * h, h=h, v2=vals, s_end=s_target)
        vals = [v_target * v_target]
        s = s_target
        v2 = vals[0]

        def decel(sm: float, v: float) -> float:
            b = braking_deceleration(tp, path, sm, v, law, regen)
            if b <= 0.0 and law != SERVICE:
                b = braking_deceleration(tp, path, sm, v, SERVICE, regen)
            if b <= 0.0:
                raise _no_brake(tp, path, sm)
            return b
        while s - h >= -1e-9 and v2 < v2_stop:
            v = math.sqrt(v2)
            sm = s - 0.5 * h
            b1 = decel(sm, v)
            v_mid = math.sqrt(v2 + b1 * h)
            v2 += 2.0 * decel(sm, v_mid) * h
            s -= h
            vals.append(v2)
        vals.reverse()
        return cls(s0=s_target - (len(vals) - 1) * h, h=h, v2=vals, s_end=s_target)

    def kernel_array(self) -> np.ndarray:
        """[s0, h, s_end, v2...] for the compiled kernel (built once; a curve is not changed
        once made)."""
        a = self.__dict__.get("_kernel_array")
        if a is None:
            a = self._kernel_array = np.array([self.s0, self.h, self.s_end, *self.v2], dtype=float)
        return a

    def v2_at(self, s: float) -> float:
        """Squared speed at s; +inf before the curve starts (no constraint there)."""
        if s <= self.s0:
            return math.inf if s < self.s0 - 1e-9 else self.v2[0]
        if s >= self.s_end:
            return self.v2[-1]
        x = (s - self.s0) / self.h
        i = int(x)
        if i >= len(self.v2) - 1:
            return self.v2[-1]
        f = x - i
        return self.v2[i] + f * (self.v2[i + 1] - self.v2[i])


class CoastCurve:
    """Backward integration of coasting from (s_c, V_c) (001 switching point, Fig. 5.3).

    The train cruising at V_M starts coasting where its speed meets this curve, and the
    coast then ends on the braking curve at V_c. Stored as v^2 on a regular grid."""

    def __init__(self, tp: TrainParams, path: Path, s_c: float, v_c: float, v_top: float) -> None:
        meff = tp.effective_mass_kg
        h = GRID_M
        vals = [v_c * v_c]
        s, v2 = s_c, v_c * v_c
        while s - h >= -1e-9 and v2 <= v_top * v_top:
            sm = s - 0.5 * h
            g = path.grade_at(sm)

            def dec(v: float) -> float:
                return (resistance_n(tp, path, sm, v) + grade_force_n(tp, g)) / meff
            v_mid2 = max(0.0, v2 + dec(math.sqrt(v2)) * h)
            v2 = max(0.0, v2 + 2.0 * dec(math.sqrt(v_mid2)) * h)
            s -= h
            vals.append(v2)
        vals.reverse()
        self.curve = Curve(s0=s_c - (len(vals) - 1) * h, h=h, v2=vals, s_end=s_c)

    def v2_at(self, s: float) -> float:
        if s >= self.curve.s_end:
            return 0.0     # past the switching point: coast
        return self.curve.v2_at(s)


def _first_true(pred, hi: float, tol: float = 1e-7, lo: float = 0.0) -> tuple[float, float]:
    """Bracket (lo, hi) of the first x in [lo, hi] where pred turns true (pred(hi) is), by
    bisection to ``tol``.

    Kept hand-written rather than ``scipy.optimize.brentq`` (measured): the kernel imports no
    scipy, and importing scipy.optimize costs 0.65 s, about an eighth of a whole Babylon
    weekday run (``netsim run``, 5 s); a brentq call costs 15 us against a kernel tick of
    about 7 us; and locating the events to brentq's point instead of this bracket's end moves
    the weekday's regenerated energy by 2e-9 relative (brake onsets move by < 1e-7 s)."""
    while hi - lo >= tol:
        mid = 0.5 * (lo + hi)
        if pred(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi


# ---------------------------------------------------------------------------------------
# the segment runner

@dataclass
class StepRecord:
    t: float
    s: float
    v: float
    a: float
    regime: str
    f_t: float
    f_b: float
    f_e: float
    r: float
    grade: float
    e_trac_j: float      # electrical traction energy over the step (at the shoe, no aux)
    e_regen_j: float     # electrical regenerated energy over the step
    dt: float


@dataclass
class Totals:
    """Integrated quantities of a run [J, s]."""

    time_s: float = 0.0
    traction_work_j: float = 0.0      # F_t ds at the wheel
    traction_elec_j: float = 0.0      # at the shoe
    braking_work_j: float = 0.0       # all braking F_b ds
    regen_work_j: float = 0.0         # electric brake F_e ds (mechanical)
    regen_elec_j: float = 0.0         # returned at the shoe
    resistance_work_j: float = 0.0
    grade_work_j: float = 0.0
    aux_j: float = 0.0
    regime_time_s: dict[str, float] = field(default_factory=lambda: {r: 0.0 for r in REGIMES})
    regime_dist_m: dict[str, float] = field(default_factory=lambda: {r: 0.0 for r in REGIMES})


class SegmentRun:
    """One train running one path under one plan; ``advance(dt)`` steps it in time.

    Used directly by the multi-train simulation (which also passes a movement-authority
    limit for signals and, with a network, the traction power the supply can give), and
    by :func:`run_profile` for single-train profiles.
    """

    def __init__(self, tp: TrainParams, path: Path, plan: DrivingPlan, *, record: bool = False,
                 curves: "PathCurves | None" = None) -> None:
        self.tp = tp
        self.path = path
        self.plan = plan
        self.meff = tp.effective_mass_kg
        self.v_target = min(plan.target_speed_m_per_s, tp.max_speed_m_per_s)
        self.v_cap = self.v_target
        self._cmd_s = [c.start_m for c in plan.commands]
        if plan.commands:
            for c in plan.commands:
                if c.mode not in COMMAND_MODES:
                    raise ValueError(f"unknown plan command mode {c.mode!r} (expected one of "
                                     f"{', '.join(COMMAND_MODES)})")
                if c.mode == "brake" and not c.electric_only and not c.decel_m_per_s2 > 0:
                    raise ValueError(f"the brake command at {c.start_m} m needs decel_m_per_s2 > 0 "
                                     "or electric_only")
            if any(b < a for a, b in zip(self._cmd_s, self._cmd_s[1:])):
                raise ValueError("plan commands must be ordered by start_m")
        law = check_braking_law(plan.braking)
        # the plan's target speed is a cap like a speed limit (cruise = ride the envelope)
        if curves is None:
            curves = PathCurves(tp, path, v_cap=self.v_target, braking=law, regen=plan.regen)
        elif not curves.serves(law, plan.regen):
            curves = curves.for_law(law, plan.regen)
        self.curves = curves
        self.s = 0.0
        self.v = 0.0
        self.t = 0.0
        self.phase = ACCELERATE
        self.held = False        # stopped at a signal: power again to the plan speed first
        self.arrived = False
        self.totals = Totals()
        self.records: list[StepRecord] | None = [] if record else None
        self.ma_curve: Curve | None = None      # braking curve to the end of movement authority
        self.coast_curve: CoastCurve | None = None
        if plan.coast_end_speed_m_per_s is not None:
            self.coast_curve = self.curves.coast_curve(plan.coast_end_speed_m_per_s, self.v_target)
        # the compiled kernel: this run flattened (cached per train and plan on the curves)
        self._kd = None
        if KERNEL == "compiled" and not record and _compiled_kernel() is not None:
            self._kd = self._kernel_data()
            self._st = np.zeros(_kernel_module.NS)
        # whether _st holds the state the attributes hold (set by the compiled advance, cleared
        # by restore: nothing else writes a run's state)
        self._synced = False

    # -- snapshot / restore (the network coupling re-steps a tick with less power) -------
    def snapshot(self) -> tuple:
        t = self.totals
        return (self.s, self.v, self.t, self.phase, self.arrived, self.v_target, self.held,
                (t.time_s, t.traction_work_j, t.traction_elec_j, t.braking_work_j, t.regen_work_j,
                 t.regen_elec_j, t.resistance_work_j, t.grade_work_j, t.aux_j),
                dict(t.regime_time_s), dict(t.regime_dist_m),
                len(self.records) if self.records is not None else 0)

    def restore(self, snap: tuple) -> None:
        (self.s, self.v, self.t, self.phase, self.arrived, self.v_target, self.held, sc, rt, rd,
         nrec) = snap
        self._synced = False
        t = self.totals
        (t.time_s, t.traction_work_j, t.traction_elec_j, t.braking_work_j, t.regen_work_j,
         t.regen_elec_j, t.resistance_work_j, t.grade_work_j, t.aux_j) = sc
        # copies: stepping adds to the dicts in place, and a tick may be re-run from the same
        # snapshot more than once (the network's re-step rounds)
        t.regime_time_s, t.regime_dist_m = dict(rt), dict(rd)
        if self.records is not None:
            del self.records[nrec:]

    # -- envelope: the highest speed allowed at s (limits, braking curves) -------------
    def env_v2(self, s: float) -> float:
        e = self.curves.static_v2(s)
        if self.ma_curve is not None:
            e = min(e, self.ma_curve.v2_at(s))
        return e

    def set_movement_authority(self, curve: Curve | None) -> None:
        self.ma_curve = curve

    # -- one sub-step with forces held constant -----------------------------------------
    def _capped_force(self, v: float, r: float, fg: float, cap_w: float, dt: float) -> float:
        """The constant tractive force whose electrical energy over dt is cap_w dt:
        F (v dt + (F - R - F_g) dt^2 / (2 m_eff)) = eta cap dt  (the supply's limit is an
        average over the tick, so it binds on the energy, not only at the step start)."""
        if cap_w <= 0:
            return 0.0
        a2 = dt / (2.0 * self.meff)
        b = v - (r + fg) * a2
        c = self.tp.traction_efficiency * cap_w
        return (-b + math.sqrt(b * b + 4.0 * a2 * c)) / (2.0 * a2)

    def _forces_for(self, mode: str, s: float, v: float, power_cap_w: float | None,
                    dt: float | None = None):
        """(F_t, F_b, R, F_g, grade) for a free-running mode at (s, v), held over a step of dt.

        Accelerating and coasting are a second-order (midpoint) step: the speed-dependent
        forces (resistance, adhesion, the force curve) are taken at the speed predicted for
        the middle of the step, and the power limit binds on the step's energy (see
        :meth:`_power_force`), so the power drawn over a step never exceeds the rating and
        a run converges as dt^2 (docs/tps.md, "Integration")."""
        tp = self.tp
        g = self.path.grade_at(s)
        r = resistance_n(tp, self.path, s, v)
        fg = grade_force_n(tp, g)
        if mode == ACCELERATE:
            ft = min(max_tractive_force_n(tp, v, g, power_cap_w), comfort_traction_limit_n(tp, r, fg))
            if dt:
                # predictor: the speed at mid-step under the start forces; corrector: forces there
                vm = v + 0.5 * dt * (max(ft, 0.0) - r - fg) / self.meff
                vm = vm if vm > 0.0 else 0.0
                r = resistance_n(tp, self.path, s, vm)
                ft = min(max_tractive_force_n(tp, vm, g, power_cap_w), comfort_traction_limit_n(tp, r, fg),
                         self._power_force(v, r, fg, power_cap_w, dt))
            return max(ft, 0.0), 0.0, r, fg, g
        if mode == CRUISE:
            need = r + fg
            if need >= 0:
                return min(need, max_tractive_force_n(tp, v, g, power_cap_w)), 0.0, r, fg, g
            return 0.0, min(-need, max_braking_force_n(tp, v, g)), r, fg, g
        if mode == BRAKE:
            return self._brake_command_forces(s, v, r, fg, g, dt)
        if dt:                          # coasting: resistance at the predicted mid-step speed
            vm = v - 0.5 * dt * (r + fg) / self.meff
            r = resistance_n(tp, self.path, s, vm if vm > 0.0 else 0.0)
        return 0.0, 0.0, r, fg, g

    def _brake_command_forces(self, s: float, v: float, r: float, fg: float, g: float,
                              dt: float | None):
        """(F_t, F_b, R, F_g, grade) of the active brake command (:class:`PlanCommand`),
        a midpoint step like the free modes. Electric only at the power limit, the force is
        the constant one whose mechanical work over the step is P_e,max / eta_r x dt:
        F (v dt - (F + R + F_g) dt^2 / (2 m_eff)) = P_e,max dt / eta_r, so the regenerated
        power over the step is exactly the limit."""
        tp, meff = self.tp, self.meff
        c = self._active_command()
        rate = tp.max_decel_m_per_s2
        if c.decel_m_per_s2 > 0 and c.decel_m_per_s2 < rate:
            rate = c.decel_m_per_s2
        if dt:
            vm = v - 0.5 * dt * rate
            r = resistance_n(tp, self.path, s, vm if vm > 0.0 else 0.0)
        passive = r + fg
        need = meff * rate - passive
        if need <= 0:
            return 0.0, 0.0, r, fg, g
        fb = min(need, max_braking_force_n(tp, v, g))
        if c.electric_only:
            if not self.plan.regen or tp.regen_max_power_w <= 0 or v < tp.regen_min_speed_m_per_s:
                return 0.0, 0.0, r, fg, g               # no electric brake here: coast
            p_m = tp.regen_max_power_w / tp.regen_efficiency
            f_p = p_m / v if v > 1e-9 else math.inf
            if dt and v > 1e-9:
                a2 = dt / (2.0 * meff)
                b = v - passive * a2
                disc = b * b - 4.0 * a2 * p_m
                if disc > 0.0 and b > 0.0:
                    f_p = 2.0 * p_m / (b + math.sqrt(disc))
            fb = min(fb, tp.regen_max_force_n, f_p)
        return 0.0, fb, r, fg, g

    def _power_force(self, v: float, r: float, fg: float, power_cap_w: float | None, dt: float) -> float:
        """The largest constant tractive force [N] whose electrical energy over any part
        [0, tau <= dt] of the step stays within P tau, P = min(rating, supply cap) [W].

        Accelerating, the step's energy binds: F ds(dt) = eta P dt with
        ds = v dt + (F - R - F_g) dt^2 / (2 m_eff) (a quadratic in F; the mean power over
        the step is then exactly P, and over a shorter part of it less, as the mean speed
        rises with tau). Decelerating under power (a steep climb), the mean speed falls
        with tau, so the bound is the start speed: F = eta P / v."""
        p = self.tp.max_power_w if power_cap_w is None else min(self.tp.max_power_w, max(0.0, power_cap_w))
        f = self._capped_force(v, r, fg, p, dt)
        if v > 1e-9:
            f_v = self.tp.traction_efficiency * p / v
            if f_v < f:
                f = f_v
        return f

    def _commit(self, dt: float, a: float, ft: float, fb: float, r: float, fg: float, g: float,
                regime: str, v_end: float | None = None, ds: float | None = None,
                regen_cap_w: float | None = None) -> None:
        v0 = self.v
        v1 = v0 + a * dt if v_end is None else v_end
        if v1 < 0:
            v1 = 0.0
        if ds is None:
            ds = 0.5 * (v0 + v1) * dt
        tp = self.tp
        # the electric brake's power limit is applied at the mean speed of the part of the
        # step it acts on, so the regenerated power is exactly the limit when it binds; a
        # step that slows through the brake's minimum speed regenerates only down to it
        # (the speed is linear in time over a step), so the energy does not depend on where
        # the tick boundaries fall
        fe = 0.0
        ds_e = ds
        if fb > 0.0 and self.plan.regen and v0 >= tp.regen_min_speed_m_per_s:
            vmin = tp.regen_min_speed_m_per_s
            v_lo = v1
            if v1 < vmin and v0 > v1:
                ds_e = ds * (v0 * v0 - vmin * vmin) / (v0 * v0 - v1 * v1)
                v_lo = vmin
            fe = electric_brake_force_n(tp, 0.5 * (v0 + v_lo), fb, True, regen_cap_w)
        tt = self.totals
        tt.time_s += dt
        tt.traction_work_j += ft * ds
        e_trac = ft * ds / tp.traction_efficiency
        tt.traction_elec_j += e_trac
        tt.braking_work_j += fb * ds
        tt.regen_work_j += fe * ds_e
        e_regen = fe * ds_e * tp.regen_efficiency
        tt.regen_elec_j += e_regen
        tt.resistance_work_j += r * ds
        tt.grade_work_j += fg * ds
        tt.aux_j += tp.auxiliary_power_w * dt
        if regime in tt.regime_time_s:
            tt.regime_time_s[regime] += dt
            tt.regime_dist_m[regime] += ds
        if self.records is not None:
            self.records.append(StepRecord(self.t, self.s, v0, a, regime, ft, fb, fe, r, g,
                                           e_trac, e_regen, dt))
        self.t += dt
        self.s += ds
        self.v = v1

    def _follow_envelope(self, dt: float, power_cap_w: float | None) -> float | None:
        """Ride the envelope (braking curve or speed limit) for up to dt; return time used,
        or None if the train cannot (not enough traction to hold a limit uphill)."""
        s0, v0 = self.s, self.v
        env = self.env_v2
        # ds solves f(ds) = ds - (v0 + V(s0 + ds)) dt / 2 = 0; f rises with ds where the
        # envelope falls or is flat, so a bracketing (Illinois) search is safe
        s_stop = self._stop_point()
        ds_max = max(0.0, s_stop - s0)

        def f(x: float) -> float:
            return x - 0.5 * (v0 + math.sqrt(max(env(s0 + x), 0.0))) * dt
        f_hi = f(ds_max)
        if f_hi <= 1e-12:
            # the stop comes within this step: trapezoid to zero speed
            tau = 2.0 * ds_max / v0 if v0 > 1e-9 else 0.0
            if tau > 0.0:
                self._apply_envelope_step(tau, -v0 / tau, ds_max, 0.0, power_cap_w)
            self.s = s_stop
            self.v = 0.0
            return max(tau, 1e-12) if tau > 0 else dt
        # riding a flat part (a cap) into a braking curve: end the step on the kink, so the
        # braking starts where the curves meet and not spread over a step
        e0 = env(s0)
        if env(s0 + 0.01) >= e0 - 1e-9 and env(s0 + min(v0 * dt, ds_max)) < e0 - 1e-9:
            # the kink: the last point still on the cap
            a_ = _first_true(lambda m: env(m) < e0 - 1e-9, s0 + min(v0 * dt, ds_max), 1e-9, lo=s0)[0]
            xk = min(a_, self._next_break(s0))
            if xk - s0 > 1e-9:
                tau = (xk - s0) / v0
                if not self._apply_envelope_step(tau, 0.0, xk - s0, v0, power_cap_w):
                    return None
                self.s = xk
                return tau
        # Kept hand-written (Illinois regula falsi) for speed: this runs on every tick that rides
        # the envelope (about 70 % of a flat-out run's ticks, 6 evaluations each), where
        # scipy.optimize.brentq took 15 us a call (12 us of it argument handling) against 4.5 us
        # for this loop on the same function; the kernel's whole tick is about 7 us.
        lo, hi, f_lo = 0.0, ds_max, f(0.0)
        ds, side = hi, 0
        for _ in range(60):
            ds = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
            fm = f(ds)
            if abs(fm) < 1e-10 or hi - lo < 1e-10:
                break
            if fm > 0:
                hi, f_hi = ds, fm
                if side == -1:
                    f_lo *= 0.5
                side = -1
            else:
                lo, f_lo = ds, fm
                if side == 1:
                    f_hi *= 0.5
                side = 1
        xb = self._next_break(s0)
        if s0 + ds > xb:                      # end the step on a grade change (exact ledger) or
                                              # where a plan command or the coasting point starts
            ds = xb - s0
            v1 = math.sqrt(max(env(xb), 0.0))
            if v1 > v0 + 1e-9:
                v1 = v0
            dt = 2.0 * ds / (v0 + v1) if v0 + v1 > 0 else dt
            a = (v1 - v0) / dt
            if not self._apply_envelope_step(dt, a, ds, v1, power_cap_w):
                return None
            self.s = xb
            return dt
        v1 = math.sqrt(max(env(s0 + ds), 0.0))
        if v1 > v0 + 1e-9 and v1 > math.sqrt(env(s0)) + 1e-9:
            v1 = v0    # envelope rising ahead (limit increase): hold, the free modes take over
        ds = 0.5 * (v0 + v1) * dt
        a = (v1 - v0) / dt
        return dt if self._apply_envelope_step(dt, a, ds, v1, power_cap_w) else None

    def _apply_envelope_step(self, dt, a, ds, v1, power_cap_w) -> bool:
        tp = self.tp
        g = self.path.grade_at(self.s)
        r = resistance_n(tp, self.path, self.s, 0.5 * (self.v + v1))    # at the step's mean speed
        fg = grade_force_n(tp, g)
        net = self.meff * a + r + fg           # force the wheels must give (+) or take (-)
        if net >= 0:
            if self.phase in (COAST, COAST1, BRAKE) or \
                    net > max_tractive_force_n(tp, self.v, g, power_cap_w) + 1e-6 or \
                    net * ds > tp.traction_efficiency * tp.max_power_w * dt * (1.0 + 1e-12) or \
                    (power_cap_w is not None and net * ds > tp.traction_efficiency * max(power_cap_w, 0.0) * dt):
                return False    # coasting does not power; or traction cannot hold the limit
            ft, fb = net, 0.0
            regime = CRUISE
        else:
            ft, fb = 0.0, -net
            regime = BRAKE if a < -1e-9 else CRUISE
        self._commit(dt, a, ft, fb, r, fg, g, regime, v_end=v1, ds=ds)
        return True

    def _next_grade_break(self, s0: float) -> float:
        gs = self.path.grade_s
        i = bisect.bisect_right(gs, s0 + 1e-9)
        return gs[i] if i < len(gs) else math.inf

    def _next_break(self, s0: float) -> float:
        """The next position ahead of s0 a step must end on: a grade change, the start of a
        plan command, the coasting point."""
        x = self._next_grade_break(s0)
        if self._cmd_s:
            i = bisect.bisect_right(self._cmd_s, s0 + 1e-9)
            if i < len(self._cmd_s) and self._cmd_s[i] < x:
                x = self._cmd_s[i]
        cs = self.plan.coast_start_m
        if cs is not None and s0 + 1e-9 < cs < x:
            x = cs
        return x

    def _stop_point(self) -> float | None:
        """Where the envelope reaches zero speed ahead (station or end of authority)."""
        ends = [self.path.length_m]
        if self.ma_curve is not None and self.ma_curve.s_end >= self.s - 1e-6:
            ends.append(self.ma_curve.s_end)
        return min(ends)

    def _active_command(self) -> PlanCommand | None:
        i = bisect.bisect_right(self._cmd_s, self.s + 1e-9) - 1
        return self.plan.commands[i] if i >= 0 else None

    def _update_phase(self) -> str:
        p = self.plan
        if self.held:
            if self.v < self.v_target - 1e-9:
                self.phase = ACCELERATE
                return ACCELERATE
            self.held = False
            if self.phase == COAST and p.cruise:
                self.phase = CRUISE
        if p.commands:
            c = self._active_command()
            if c is None or c.mode == "coast":
                self.phase = COAST if c is not None else ACCELERATE
                if c is None:
                    self.v_target = self.v_cap
                return self.phase
            self.v_target = min(c.speed_m_per_s, self.v_cap)
            if c.mode == "brake":
                self.phase = BRAKE if self.v > self.v_target + 1e-9 else CRUISE
                return self.phase
            self.phase = CRUISE if self.v >= self.v_target - 1e-9 else ACCELERATE
            return self.phase
        if self.phase == COAST:
            return COAST
        if p.coast_start_m is not None and self.s >= p.coast_start_m - 1e-9:
            self.phase = COAST
            return COAST
        if self.coast_curve is not None and self.v * self.v >= self.coast_curve.v2_at(self.s) - 1e-9 \
                and self.phase in (CRUISE, COAST1, ACCELERATE) and self.v > 0.5:
            self.phase = COAST
            return COAST
        if self.phase == ACCELERATE:
            if self.v >= self.v_target - 1e-9:
                self.phase = CRUISE if p.cruise else COAST
            elif p.coast1_speed_m_per_s is not None and self.v >= p.coast1_speed_m_per_s - 1e-9:
                self.phase = COAST1
        elif self.phase == COAST1 and p.cruise and self.v >= self.v_target - 1e-9:
            self.phase = CRUISE
        return self.phase

    def _free_step(self, dt: float, power_cap_w: float | None) -> float:
        """Step a free-running mode; stop early at the first event. Return time used."""
        mode = self._update_phase()
        s0, v0 = self.s, self.v
        ft, fb, r, fg, g = self._forces_for(mode, s0, v0, power_cap_w, dt)
        a = (ft - fb - r - fg) / self.meff
        drifting = False
        if mode == CRUISE and v0 > self.v_target + 1e-6 and self.plan.commands \
                and r + fg > 0.0:
            ft, fb = 0.0, 0.0              # faster than the command's speed: coast down to it
            a = -(r + fg) / self.meff      # (down a grade that would speed it up: hold, as cruise)
            drifting = True
        # events: speed reaching the target / coast1 speed
        p = self.plan
        if mode == CRUISE and v0 < self.v_target - 1e-6:
            ft, fb, r, fg, g = self._forces_for(ACCELERATE, s0, v0, power_cap_w, dt)  # regain speed
            a = (ft - fb - r - fg) / self.meff

        def events(a: float):
            """(tau, v_end, snap) of a step at constant acceleration a: the first event."""
            tau = dt
            v_end = None
            snap = None          # a position the step must end on exactly
            if (drifting or mode == BRAKE) and a < -1e-12 and v0 + a * tau < self.v_target:
                tau = (self.v_target - v0) / a          # down to the command's speed
                v_end = self.v_target
            if a > 1e-12:
                for vt in (self.v_target, p.coast1_speed_m_per_s if mode == ACCELERATE else None):
                    if vt is not None and v0 < vt - 1e-9 and v0 + a * tau > vt:
                        tau = (vt - v0) / a
                        v_end = vt
            # coasting point, grade change (steps end there so the grade work is exact)
            points = [self._next_grade_break(s0)]
            if p.coast_start_m is not None and mode != COAST and s0 < p.coast_start_m:
                points.append(p.coast_start_m)
            if p.commands:
                i = bisect.bisect_right(self._cmd_s, s0 + 1e-9)
                if i < len(self._cmd_s):
                    points.append(self._cmd_s[i])
            for xp in points:
                sp = xp - s0
                if sp > 0 and v0 * tau + 0.5 * a * tau * tau > sp:
                    # s0 + v0 x + a x^2/2 = coast point
                    if abs(a) > 1e-12:
                        disc = v0 * v0 + 2 * a * sp
                        x = (-v0 + math.sqrt(max(disc, 0.0))) / a
                    else:
                        x = sp / v0
                    if 0 < x < tau:
                        tau, v_end, snap = x, None, xp
            # envelope crossing
            def over(x: float) -> bool:
                v1 = v0 + a * x
                s1 = s0 + 0.5 * (v0 + v1) * x
                return v1 > math.sqrt(max(self.env_v2(s1), 0.0)) + 1e-9
            if over(tau):
                tau, v_end, snap = _first_true(over, tau)[0], None, None
            # coast curve crossing (001 switching point)
            if self.coast_curve is not None and mode in (CRUISE, ACCELERATE, COAST1):
                def over_c(x: float) -> bool:
                    v1 = v0 + a * x
                    s1 = s0 + 0.5 * (v0 + v1) * x
                    return v1 > 0.5 and v1 * v1 > self.coast_curve.v2_at(s1)
                if over_c(tau) and not over_c(0.0):
                    tau, v_end, snap = _first_true(over_c, tau)[1], None, None
            return tau, v_end, snap

        tau, v_end, snap = events(a)
        if mode == BRAKE and tau < dt - 1e-12 and fb > 0.0 and v0 > 1e-9:
            c = self._active_command()
            if c is not None and c.electric_only:
                # an event shortened the step, so its mean speed is above the full step's and
                # the energy-exact force of the full step would exceed the electric brake's
                # power limit; the start speed bounds any part of the step
                f_safe = self.tp.regen_max_power_w / (self.tp.regen_efficiency * v0)
                if fb > f_safe:
                    fb = f_safe
                    a = (ft - fb - r - fg) / self.meff
                    tau, v_end, snap = events(a)
        if tau <= 1e-12:
            return 0.0
        regime = mode
        if mode == CRUISE and a > 1e-9 and ft > 0:
            regime = ACCELERATE     # below the cruise speed (e.g. after a slowdown) and powering
        elif drifting:
            regime = COAST
        self._commit(tau, a, ft, fb, r, fg, g, regime, v_end=v_end)
        if snap is not None:
            self.s = snap
        if self.v <= 1e-9 and a < 0 and self.path.length_m - 0.05 <= self.s < self.path.length_m:
            # stopped within the stop tolerance short of the stop (e.g. coasting uphill into
            # it): that is the arrival; without this the train neither arrived nor stalled
            self.s = self.path.length_m
        if self.v <= 1e-9 and self.s < self.path.length_m - 0.05 and a < 0:
            raise self._stall(mode)
        return tau

    def advance(self, dt: float, power_cap_w: float | None = None) -> float:
        """Move the train for up to ``dt`` seconds; return the time actually run (less than
        dt only when it arrives). ``power_cap_w`` caps traction power at the shoe.

        Stepped by the compiled kernel (:mod:`netsim._tps_kernel`) or, with ``KERNEL =
        "python"`` or a recording run, by the reference below (:meth:`_advance_python`);
        both give the same steps (tests/simulation/test_compiled_kernel.py)."""
        if self._kd is None:
            return self._advance_python(dt, power_cap_w)
        return self._compiled(_kernel_advance, dt, power_cap_w)

    def run_to_arrival(self, dt: float, max_time_s: float = math.inf) -> bool:
        """Ticks of ``dt`` seconds (:meth:`advance`, no power cap) until the train arrives;
        False if more than ``max_time_s`` pass first (then it stops there). A stall raises
        :class:`StallError` as :meth:`advance` does. Compiled, one call for the whole run."""
        if self._kd is None:
            t0 = self.t
            while not self.arrived:
                self.advance(dt)
                if self.t - t0 > max_time_s:
                    return False
            return True
        self._st[_kernel_module.S_LIMIT] = max_time_s
        self._compiled(_kernel_run, dt, None)
        return bool(self._st[_kernel_module.S_STATUS] != 3.0)

    def _compiled(self, fn, dt: float, power_cap_w: float | None) -> float:
        """Call the compiled kernel's ``fn`` on this run's state."""
        if not self._synced:         # (after a call the state array holds what the attributes do)
            self._pack()
        ma = self.ma_curve
        used = fn(self._kd, self._st, _NO_CURVE if ma is None else ma.kernel_array(), ma is not None,
                  dt, power_cap_w is not None, 0.0 if power_cap_w is None else power_cap_w)
        status, mode = self._unpack()
        if status == 1.0:
            raise self._stall(_PHASES[int(mode)])
        if status == 2.0:
            raise RuntimeError(f"TPS made no progress at s={self.s} v={self.v}")
        return used

    def _pack(self) -> None:
        """The attributes into the compiled kernel's state array."""
        self._pack_into(self._st)
        self._synced = True

    def _pack_into(self, st: np.ndarray) -> None:
        tt = self.totals
        rt, rd = tt.regime_time_s, tt.regime_dist_m
        st[:27] = (self.s, self.v, self.t, _PHASE_CODE[self.phase], self.held, self.arrived,
                         self.v_target, self.v_cap, tt.time_s, tt.traction_work_j, tt.traction_elec_j,
                         tt.braking_work_j, tt.regen_work_j, tt.regen_elec_j, tt.resistance_work_j,
                         tt.grade_work_j, tt.aux_j, rt[ACCELERATE], rt[COAST1], rt[CRUISE], rt[COAST],
                         rt[BRAKE], rd[ACCELERATE], rd[COAST1], rd[CRUISE], rd[COAST], rd[BRAKE])

    def resumed_state(self, v_target: float) -> np.ndarray:
        """The compiled kernel's state of a new run that continues from this one
        (:func:`netsim.driving.resume_run`): this run's position, speed, time and totals, in
        the powering phase, not held, the target speed and cap ``v_target`` (the new plan's)
        [m/s], no status: what :meth:`_pack` gives a run resumed by :meth:`restore` (needs the
        compiled kernel loaded; this run may step in either kernel)."""
        k = _kernel_module
        if self._kd is not None and self._synced:
            st = self._st.copy()
        else:
            st = np.empty(k.NS)
            self._pack_into(st)
        st[k.S_PH] = 0.0                   # ACCELERATE
        st[k.S_HELD] = 0.0
        st[k.S_VT] = v_target
        st[k.S_VCAP] = v_target
        st[k.S_STATUS:] = 0.0
        return st

    def restart_plan(self) -> None:
        """Start this run's plan again from where the train is, in place: the state
        ``resume_run(self, self.plan)`` gives a new run (the powering phase, not held, the
        plan's target speed, no movement authority; position, speed, time and totals kept),
        without building one (a re-plan that keeps the plan)."""
        self.phase = ACCELERATE
        self.held = False
        self.v_target = self.v_cap
        self.ma_curve = None
        if self._kd is not None and self._synced:
            k = _kernel_module
            st = self._st
            st[k.S_PH] = 0.0
            st[k.S_HELD] = 0.0
            st[k.S_VT] = self.v_cap
            st[k.S_STATUS:] = 0.0

    def resume_from(self, state: "SegmentRun") -> None:
        """Continue from ``state`` (:func:`netsim.driving.resume_run`), in the powering phase:
        a compiled run takes its kernel state (:meth:`resumed_state`) and unpacks it (the
        values a snapshot and restore round trip gives, without it)."""
        if self._kd is None:
            snap = list(state.snapshot())
            # snapshot layout (snapshot): s, v, t, phase, arrived, v_target, held, ...
            snap[3] = ACCELERATE
            snap[5] = self.v_target
            snap[6] = False
            self.restore(tuple(snap))
            return
        self._st = state.resumed_state(self.v_target)
        self._unpack()
        self._synced = True

    def _unpack(self) -> tuple[float, float]:
        """The compiled kernel's state array into the attributes; returns its (status, mode)."""
        tt = self.totals
        rt, rd = tt.regime_time_s, tt.regime_dist_m
        (self.s, self.v, self.t, ph, held, arrived, self.v_target, _, tt.time_s, tt.traction_work_j,
         tt.traction_elec_j, tt.braking_work_j, tt.regen_work_j, tt.regen_elec_j, tt.resistance_work_j,
         tt.grade_work_j, tt.aux_j, rt[ACCELERATE], rt[COAST1], rt[CRUISE], rt[COAST], rt[BRAKE],
         rd[ACCELERATE], rd[COAST1], rd[CRUISE], rd[COAST], rd[BRAKE], status, mode, _) = self._st.tolist()
        self.phase = _PHASES[int(ph)]
        self.held = held != 0.0
        self.arrived = arrived != 0.0
        return status, mode

    def bind_state(self, row: np.ndarray) -> None:
        """Keep this compiled run's kernel state in ``row`` (a float64 array of the kernel's
        state size, e.g. a row of the day simulation's state array, which steps many runs in
        one compiled call: netsim._tps_kernel.step_trains); the state is written there now.
        After such a batch step the attributes are behind the row until :meth:`pull`."""
        if not self._synced:
            self._pack()
        row[:] = self._st
        self._st = row
        self._synced = True

    def pull(self) -> None:
        """The attributes (position, speed, phase, totals ...) from the kernel's state array,
        after a batch step wrote it (:meth:`bind_state`)."""
        self._unpack()
        self._synced = True

    def mark(self):
        """The run's state now, for :meth:`rewind` (the network re-runs a tick from it):
        :meth:`snapshot`'s content, cheaper for a compiled run (a copy of its state array)."""
        if self._kd is None:
            return self.snapshot()
        if not self._synced:
            self._pack()
        return self._st.copy()

    def rewind(self, mark) -> None:
        """Back to the state of :meth:`mark` (of this run)."""
        if self._kd is None:
            self.restore(mark)
            return
        self._st[:] = mark
        self._unpack()
        self._synced = True

    def _stall(self, mode: str) -> StallError:
        return StallError(f"the train stops at {self.s:.1f} m of {self.path.length_m:.1f} m "
                          f"({self.path.origin}-{self.path.destination}) while {mode}; "
                          "start coasting later or from a higher speed")

    def _kernel_data(self) -> np.ndarray:
        """This run flattened for the compiled kernel (layout: netsim._tps_kernel): the part
        of its train, path and curves is built once and kept on the curves, the plan's part
        (scalars, coasting curve, commands) added per run."""
        cache = self.curves._kernel_data
        hit = cache.get(id(self.tp))
        if hit is None:
            hit = cache[id(self.tp)] = (self.tp, _flatten_base(self.tp, self.path, self.curves))
        plan = self.plan
        if not plan.commands and plan.coast_end_speed_m_per_s is None:
            # a copy of the base with the plan's scalars: of a template kept per (train,
            # regen, cruise, 1st coasting speed), only the coasting point set per run (the
            # values _with_plan gives; a re-plan makes such a run each time it coasts)
            tkey = ("plain", id(self.tp), plan.regen, plan.cruise, plan.coast1_speed_m_per_s)
            tmpl = cache.get(tkey)
            if tmpl is None:
                tmpl = cache[tkey] = (self.tp, _with_plan(hit[1], self, no_coast_point=True))
            d = tmpl[1].copy()
            if plan.coast_start_m is not None:
                p = int(d[_kernel_module.H_P])
                d[p + _kernel_module.P_HAS_CS] = 1.0
                d[p + _kernel_module.P_CS] = plan.coast_start_m or 0.0
            return d
        # a plan with commands or a coasting curve (the DP's): its flat form is kept too, as
        # the same plan is run again and again (each re-plan tries it first, and runs it on
        # if kept). The kernel never writes into it; the entry holds the train and plan so
        # that their ids stay theirs.
        key = (id(self.tp), id(plan))
        got = cache.get(key)
        if got is None:
            if len(cache) > _PLAN_CACHE:
                for k in [k for k in cache if isinstance(k, tuple)]:
                    del cache[k]
            got = cache[key] = (self.tp, plan, _with_plan(hit[1], self))
        return got[2]

    def _advance_python(self, dt: float, power_cap_w: float | None = None) -> float:
        """The reference kernel: :meth:`advance` in Python."""
        left = dt
        guard = 0
        while left > 1e-12 and not self.arrived:
            guard += 1
            if guard > 10000:
                raise RuntimeError(f"TPS made no progress at s={self.s} v={self.v}")
            if self.s >= self.path.length_m - 1e-6 and self.v <= 1e-6:
                self.arrived = True
                break
            stop = self._stop_point()
            if self.v <= 1e-9 and stop is not None and stop - self.s <= 1e-6:
                # held at the end of movement authority
                self._commit(left, 0.0, 0.0, 0.0, 0.0, 0.0, self.path.grade_at(self.s), STOPPED,
                             v_end=0.0, ds=0.0)
                self.held = True
                left = 0.0
                break
            self._update_phase()
            v_env = math.sqrt(max(self.env_v2(self.s), 0.0))
            used = None
            if self.v > 0 and self.v >= v_env - 1e-5:
                used = self._follow_envelope(left, power_cap_w)
            if used is None:
                used = self._free_step(left, power_cap_w)
                if used == 0.0:
                    # an event at this very instant changed the phase: step again in the new one
                    used = self._free_step(left, power_cap_w)
                    if used == 0.0 and self.v > 0:
                        used = self._follow_envelope(left, power_cap_w) or 0.0
            left -= used
            if self.s >= self.path.length_m - 1e-6 and self.v <= 1e-6:
                self.s = self.path.length_m
                self.arrived = True
        return dt - left


class CoastTrials:
    """Runs to the stop from one state under one plan with only its coasting point varied
    (the search of a re-plan, :func:`netsim.driving.replan_rest`: 5-14 runs of the rest of
    the leg from the same state).

    ``run`` is a fresh run of such a plan (no coasting curve, no commands, no movement
    authority) resumed at the state (:func:`netsim.driving.resume_run`). With the compiled
    kernel its flattened data and start state are taken once and each trial is a copy of
    the state, the plan's two coasting scalars set and one compiled call; a new SegmentRun
    per trial (its plan flattened anew, its state packed and unpacked) cost a quarter of a
    re-plan's time. The numbers are those of ``run_to_arrival`` of a run of the plan with
    ``coast_start_m`` = x: the same kernel on the same data and state
    (tests/simulation/test_replan_trials.py).

    The run without a coasting point (``time_s(None)``, the first a re-plan makes) keeps its
    state at the start of each tick; a later trial with the coasting point x starts from the
    last of them that lies more than a tick's reach before x. The two runs are the same up
    to there: the coasting point enters a step only through the phase test (s >= x), the
    events of a free step within its reach (v0 tau + a tau^2 / 2, tau <= dt) and the next
    break of an envelope step (which ends before it); s never decreases, so no step of an
    earlier tick starts after that state, and its reach is below ``_reach_m`` (the speed at
    most the cap or the start speed, + 1 m/s; the acceleration at most the comfort limit +
    g |grade| + a tail wind's pull + 0.5 m/s^2). Same bits, fewer steps."""

    REC_ROWS = 1024

    def __init__(self, run: SegmentRun) -> None:
        plan = run.plan
        self.run = run
        self._kd = None
        self.skipped_ticks = 0         # ticks the trials did not run again (kept states)
        if (run._kd is not None and run.ma_curve is None and not plan.commands
                and plan.coast_end_speed_m_per_s is None):
            if not run._synced:
                run._pack()
            self._st0 = run._st.copy()
            self._kd = run._kd.copy()
            self._p = int(self._kd[_kernel_module.H_P])
            self._st = np.empty_like(self._st0)
            self._rec = None
            self._nrec = 0
            self._rec_key = None
            tp = run.tp
            g_max = max((abs(g) for g in run.path.grade), default=0.0)
            self._v_hi = max(run.v_cap, run.v) + 1.0
            self._a_hi = (tp.max_accel_m_per_s2 + G_M_PER_S2 * g_max + 0.5
                          + tp.davis_c * tp.wind_along_m_per_s ** 2 / tp.effective_mass_kg)

    def _reach_m(self, dt: float) -> float:
        """An upper bound of how far a step of a tick of ``dt`` [s] can look ahead [m]."""
        return self._v_hi * dt + 0.5 * self._a_hi * dt * dt + 1.0

    def time_s(self, coast_start_m: float | None, dt: float, max_time_s: float) -> float | None:
        """Time from the state to the stop [s] with the coasting point ``coast_start_m`` (None:
        none); None if the train would stall short of the platform or takes longer than
        ``max_time_s``."""
        kd = self._kd
        if kd is None:                      # the Python kernel: a run of its own
            from dataclasses import replace
            run = self.run
            trial = SegmentRun(run.tp, run.path, replace(run.plan, coast_start_m=coast_start_m),
                               curves=run.curves)
            trial.restore(run.snapshot())
            t0 = trial.t
            try:
                if not trial.run_to_arrival(dt, max_time_s):
                    return None
            except StallError:
                return None
            return trial.t - t0
        k = _kernel_module
        kd[self._p + k.P_HAS_CS] = float(coast_start_m is not None)
        kd[self._p + k.P_CS] = coast_start_m or 0.0
        st = self._st
        t0 = self._st0[k.S_T]
        if coast_start_m is None and self._rec is None:
            # the run without a coasting point: its tick-start states kept
            st[:] = self._st0
            st[k.S_LIMIT] = max_time_s
            # (rows for the ticks the limit allows, at most REC_ROWS: a small buffer each time)
            rows = self.REC_ROWS
            if dt > 0 and max_time_s / dt < rows:
                rows = int(max_time_s / dt) + 2
            self._rec = np.empty((max(rows, 1), st.shape[0]))
            self._nrec = _kernel_rec(kd, st, _NO_CURVE, dt, self._rec)
            self._rec_key = (dt, max_time_s)
        elif coast_start_m is not None and self._nrec > 1 and self._rec_key == (dt, max_time_s):
            # from the last kept state more than a tick's reach before the coasting point
            j = int(np.searchsorted(self._rec[:self._nrec, k.S_S],
                                    coast_start_m - 1e-6 - self._reach_m(dt), side="left")) - 1
            j = j if j > 0 else 0
            self.skipped_ticks += j
            st[:] = self._rec[j]
            _kernel_on(kd, st, _NO_CURVE, dt, t0)
        else:
            st[:] = self._st0
            st[k.S_LIMIT] = max_time_s
            _kernel_run(kd, st, _NO_CURVE, False, dt, False, 0.0)
        status = st[k.S_STATUS]
        if status == 2.0:
            raise RuntimeError(f"TPS made no progress at s={st[k.S_S]} v={st[k.S_V]}")
        if status != 0.0:                   # 1: a stall, 3: not arrived within max_time_s
            return None
        return st[k.S_T] - t0


class PathCurves:
    """Braking envelope of a path for one train: speed limits, the braking curves before
    every limit drop and before the stop; cached per (train, path). Signals' braking
    curves are cached here too (``signal_curve``)."""

    def __init__(self, tp: TrainParams, path: Path, v_cap: float | None = None,
                 braking: str | float = SERVICE, regen: bool = True) -> None:
        self.tp = tp
        self.path = path
        self.v_cap = min(tp.max_speed_m_per_s, v_cap if v_cap is not None else math.inf)
        self.braking = check_braking_law(braking)
        self.regen = regen
        law = dict(law=self.braking, regen=regen)
        lim = list(zip(path.limit_s, path.limit_m_per_s))
        self.lim_s = [x for x, _ in lim]
        self.lim_v2 = [min(v, self.v_cap) ** 2 for _, v in lim]
        # the train and path flattened once for the compiled curves (None: Python integrates)
        self._flat = (_flatten_base(tp, path) if KERNEL == "compiled" and _compiled_kernel() is not None
                      else None)
        law["data"] = self._flat
        self.curves: list[Curve] = [Curve.braking(tp, path, path.length_m, 0.0, self.v_cap, **law)]
        for i in range(1, len(lim)):
            if lim[i][1] < lim[i - 1][1]:
                self.curves.append(Curve.braking(tp, path, lim[i][0], min(lim[i][1], self.v_cap),
                                                 min(lim[i - 1][1], self.v_cap), **law))
        self._signal: dict[float, Curve] = {}
        self._coast: dict[tuple[float, float], CoastCurve] = {}
        self._siblings: dict[tuple, PathCurves] = {(self.braking, regen): self}
        self._kernel_data: dict[tuple, tuple] = {}     # SegmentRun._kernel_data

    def for_law(self, braking: str | float, regen: bool) -> "PathCurves":
        """The curves of the same train, path and cap under another braking law, built once
        and kept here (re-plans switch law on the same leg many times a day: building the
        curves anew each time was a third of a network weekday's kernel time)."""
        key = (braking, regen)
        c = self._siblings.get(key)
        if c is None:
            c = PathCurves(self.tp, self.path, v_cap=self.v_cap, braking=braking, regen=regen)
            c._siblings = self._siblings       # one family: each member finds the others
            c._signal = self._signal           # signals' curves are the service brake's in all
            self._siblings[key] = c
        return c

    def search_data(self, tp: TrainParams, regen: bool) -> tuple[np.ndarray, float]:
        """For the re-plan's compiled search (:func:`netsim.driving.replan_rest`) over these
        curves (which must serve the service brake): the kernel data of a flat-out run of
        ``tp`` (:meth:`SegmentRun._kernel_data` of ``DrivingPlan(regen=regen)``; the search sets
        and clears its coasting point) and CoastTrials' acceleration bound ``_a_hi``
        [m/s^2]; built once per train and regen here."""
        key = ("search", id(tp), regen)
        hit = self._kernel_data.get(key)
        if hit is None:
            run = SegmentRun(tp, self.path, DrivingPlan(regen=regen, label="flat-out"), curves=self)
            g_max = max((abs(g) for g in self.path.grade), default=0.0)
            a_hi = (tp.max_accel_m_per_s2 + G_M_PER_S2 * g_max + 0.5
                    + tp.davis_c * tp.wind_along_m_per_s ** 2 / tp.effective_mass_kg)
            hit = self._kernel_data[key] = (tp, run._kd.copy(), a_hi)
        return hit[1], hit[2]

    def serves(self, braking: str | float, regen: bool) -> bool:
        """Whether these curves are the ones of a plan with this braking law."""
        return self.braking == braking and (braking != ELECTRIC or self.regen == regen)

    def static_v2(self, s: float) -> float:
        if s >= self.path.length_m:
            return 0.0                      # the path ends at a stop
        e = self.lim_v2[bisect.bisect_right(self.lim_s, s) - 1]
        for c in self.curves:
            if s >= c.s0 - 1e-9 and s <= c.s_end + 1e-9:
                x = c.v2_at(s)
                if x < e:
                    e = x
        return e

    def signal_curve(self, s_signal: float) -> Curve:
        c = self._signal.get(s_signal)
        if c is None:
            c = Curve.braking(self.tp, self.path, s_signal, 0.0, self.v_cap, data=self._flat)
            self._signal[s_signal] = c
        return c

    def coast_curve(self, v_c: float, v_top: float) -> CoastCurve:
        key = (v_c, v_top)
        cc = self._coast.get(key)
        if cc is None:
            stop = self.curves[0]
            # where the stopping curve has speed V_c
            v2c = v_c * v_c
            i = next((k for k in range(len(stop.v2) - 1, -1, -1) if stop.v2[k] >= v2c), 0)
            if i == len(stop.v2) - 1:
                s_c = stop.s_end
            else:
                a, b = stop.v2[i], stop.v2[i + 1]
                f = (a - v2c) / (a - b) if a != b else 0.0
                s_c = stop.s0 + (i + f) * stop.h
            cc = CoastCurve(self.tp, self.path, s_c, v_c, v_top)
            self._coast[key] = cc
        return cc


_NO_CURVE = np.zeros(4)
_PLAN_CACHE = 256          # plans' flat forms kept per PathCurves at most (SegmentRun._kernel_data)


def _flatten_base(tp: TrainParams, path: Path, pc: PathCurves | None = None) -> np.ndarray:
    """A train, path and its braking envelope as one float64 array in the layout of
    :mod:`netsim._tps_kernel` (a header of offsets, then the sections); the plan's scalars
    are zero and its sections absent (:func:`_with_plan` adds them). Without ``pc``: the
    train and path only (no limits, no curves: what :meth:`Curve.braking` reads)."""
    k = _kernel_module
    scal = [0.0] * k.NP
    for i, x in ((k.P_M, tp.mass_kg), (k.P_RHO, tp.rotating_mass_factor), (k.P_MEFF, tp.effective_mass_kg),
                 (k.P_AMAX, tp.max_accel_m_per_s2), (k.P_BMAX, tp.max_decel_m_per_s2), (k.P_PMAX, tp.max_power_w),
                 (k.P_ETA, tp.traction_efficiency), (k.P_FMAX, tp.max_tractive_force_n),
                 (k.P_RPMAX, tp.regen_max_power_w), (k.P_RFMAX, tp.regen_max_force_n),
                 (k.P_RVMIN, tp.regen_min_speed_m_per_s), (k.P_RETA, tp.regen_efficiency), (k.P_MU0, tp.mu0),
                 (k.P_MUK, tp.mu_slope), (k.P_MUMIN, tp.mu_min), (k.P_DA, tp.davis_a_n), (k.P_DB, tp.davis_b),
                 (k.P_DC, tp.davis_c), (k.P_WIND, tp.wind_along_m_per_s), (k.P_AUX, tp.auxiliary_power_w),
                 (k.P_BLEND, float(tp.blended_braking)), (k.P_CURV, CURVATURE_N_PER_KG_DEG * tp.mass_kg),
                 (k.P_LEN, path.length_m)):
        scal[i] = x
    head = [0.0] * k.NH
    body: list[float] = []

    def section(h_off: int, values, h_n: int, n: int) -> None:
        head[h_off] = k.NH + len(body)
        head[h_n] = n
        body.extend(values)

    head[k.H_P] = k.NH
    body.extend(scal)
    fc = tp.force_curve or ()
    section(k.H_FC, [q[0] for q in fc] + [q[1] for q in fc], k.H_FC_N, len(fc))
    section(k.H_G, list(path.grade_s) + list(path.grade), k.H_G_N, len(path.grade_s))
    section(k.H_C, list(path.curve_s) + list(path.curvature_deg), k.H_C_N, len(path.curve_s))
    head[k.H_CC] = -1.0
    if pc is None:
        return np.array(head + body, dtype=float)
    section(k.H_L, list(pc.lim_s) + list(pc.lim_v2), k.H_L_N, len(pc.lim_s))
    head[k.H_CV] = k.NH + len(body)
    head[k.H_CV_N] = len(pc.curves)
    metas = []
    for c in pc.curves:
        metas.append(len(body))
        body.extend([c.s0, c.h, c.s_end, 0.0, float(len(c.v2))])
    for c, m in zip(pc.curves, metas):
        body[m + 3] = k.NH + len(body)
        body.extend(c.v2)
    head[k.H_CC] = -1.0
    return np.array(head + body, dtype=float)


def _with_plan(base: np.ndarray, run: SegmentRun, no_coast_point: bool = False) -> np.ndarray:
    """``base`` (:func:`_flatten_base`) with the run's plan: its scalars, its coasting curve
    and its commands appended (``no_coast_point``: as if its coast_start_m were None)."""
    k = _kernel_module
    plan = run.plan
    c1, cs = plan.coast1_speed_m_per_s, (None if no_coast_point else plan.coast_start_m)
    n0 = base.shape[0]
    extra: list[float] = []
    cc = run.coast_curve.curve if run.coast_curve is not None else None
    if cc is not None:
        extra.extend([cc.s0, cc.h, cc.s_end, n0 + 5.0, float(len(cc.v2))])
        extra.extend(cc.v2)
    cmds = plan.commands
    n_cmd = n0 + len(extra)
    for c in cmds:
        extra.append(c.start_m)
    extra.extend([float(COMMAND_MODES.index(c.mode)) for c in cmds] + [c.speed_m_per_s for c in cmds]
                 + [c.decel_m_per_s2 for c in cmds] + [float(c.electric_only) for c in cmds])
    d = np.concatenate((base, extra)) if extra else base.copy()
    p = int(d[k.H_P])
    d[p + k.P_REGEN] = float(plan.regen)
    d[p + k.P_CRUISE] = float(plan.cruise)
    d[p + k.P_HAS_C1] = float(c1 is not None)
    d[p + k.P_C1] = c1 or 0.0
    d[p + k.P_HAS_CS] = float(cs is not None)
    d[p + k.P_CS] = cs or 0.0
    d[k.H_CC] = n0 if cc is not None else -1.0
    d[k.H_CMD] = n_cmd
    d[k.H_CMD_N] = len(cmds)
    return d
