"""Minimum-energy speed profile for a running time: dynamic programming over distance and speed.

Problem (one station-to-station run, train ``tp`` on ``path``, running time ``T``, regeneration
receptivity ``rec`` in [0, 1]): minimise the net electrical energy

    E = sum  F_t ds / eta  -  rec * eta_r * F_e ds                      [J]

(traction at the shoe, 000 Eq. 3 and 001 Eq. 4.19, minus the useful share of the regenerated
energy; ``F_e`` is the electric part of the braking force with its force, power and minimum-speed
limits, the rest is friction) subject to  m_eff v dv/ds = F_t - F_b - R(v) - F_g(s),  v(0) =
v(L) = 0,  v <= min(limit(s), V_max),  the traction limit  F_t <= min(eta P/v, mu m g cos(theta),
F_max, F_curve(v)),  the comfort limits  a <= a_max,  -a <= b_max,  the adhesion limit on braking
mu m g cos(theta), and the running time  sum ds / v <= T. The force laws are the kernel's own,
in their array form (:mod:`netsim.physics`), evaluated at a stage's mean grade and curvature.

Method: the time constraint is moved into the objective with a Lagrange multiplier, E + lambda T,
and lambda [J/s] is found by a bracketing root search (Brent) so that the optimum just meets T (the dual of the
constrained problem; T(lambda) is non-increasing). For a fixed lambda the problem is a shortest
path over stages in distance (``step_m``) and a speed grid (``dv_m_per_s``): from speed level
v_i at s_k to level v_j at s_{k+1} the train needs the constant force
F = m_eff (v_j^2 - v_i^2) / (2 h) + R(v_m) + F_g (v_m the speed at mid-stage), which is
feasible if it is within the traction / braking limits above; it takes t = 2 h / (v_i + v_j)
(exact for constant acceleration); only pairs within the comfort limits are generated. Coasting
(F = 0), full traction and the kernel's service brake are added as decisions that land between
grid levels (integrated with RK2 in v^2, the value function interpolated by a Catmull-Rom
cubic), so long coasts, slow power-limited acceleration and comfort-rate braking at high speed
are not forced onto the grid. The forward pass rebuilds the path at the exact speed reached
(moves from between levels costed by the same force laws in scalar form), and time and energy
are summed along that path, so the lambda search sees the time of the path that is exported. Each stage is one vectorised numpy
``minimum.reduceat`` over its grid pairs; stages with the same length, mean grade, curvature
and limit share their transition arrays.

The DP optimum is turned into a :class:`netsim.tps.DrivingPlan` of position-triggered commands
(``power`` to a speed and hold it; ``coast``; a pulse-and-glide stretch becomes one hold at its
time-mean speed), which the TPS kernel re-simulates; a coasting
point is then moved (bracketing + Brent) until the kernel's running time lies within
[T - tol, T]. When the lambda search leaves a gap, the DP solution on the slow side of T is
fitted too and the better kept. A final 1-D polish scales the plan's target speeds (golden
section on the kernel's E + lambda (t - T), the coasting point re-fitted for each). Reported
energy and time are the kernel's, and so is the status (late, early or infeasible is not a
result: :func:`check_running_time`). See docs/optimiser.md.

Reference for the structure checked in the tests: Albrecht, Howlett, Pudney, Vu & Zhou (2016),
"The key principles of optimal train control", Transp. Res. B 94 (parts 1-2).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from netsim.driving import DEFAULT_DT_S, ProfileResult, flat_out_run, run_profile
from netsim.line import Path
from netsim.tps import DrivingPlan, PathCurves, PlanCommand, SegmentRun, StallError
from netsim.foundation.errors import InputError
from netsim.foundation.units import J_PER_KWH
from netsim.physics import (ELECTRIC, SERVICE, braking_deceleration_m_per_s2_array, comfort_traction_limit_n,
                            running_resistance_n, electric_brake_force_n_array, grade_force_n,
                            max_braking_force_n_array, max_tractive_force_n_array, running_resistance_n_array)
from netsim.vehicle import TrainParams

DEFAULT_STEP_M = 20.0         # stage length [m]
DEFAULT_DV_M_PER_S = 0.1      # speed grid [m/s]
TIE_REL = 1e-3               # relative energy gap of the fitted candidates counted as a tie
POLISH_CANDIDATES = 2        # the cheapest on-time fitted candidates polished (the best kept) ...
POLISH_WITHIN = 0.03         # ... if within this (relative) of the cheapest before the polish
GAP_S = 1.0                   # T - DP time above which the slow-side DP solution is tried too [s]
JUMP_TOL_S = 0.5              # accepted across a discontinuity of the kernel's time [s]
DEFAULT_TIME_TOL_S = 0.05     # the kernel run ends within [T - tol, T] (issue: 0.5 s)
MISS_TOL_S = 0.5              # a result earlier than T - this is not converged (later than T: late)
LAMBDA_MIN_J_PER_S = 1.0      # smallest lambda of the search: its path is the least-energy one
_INF = np.inf
# decisions that land between speed levels (policy codes -1, -2, -3): coasting, full
# traction, and the kernel's service brake (the comfort rate), whose speed change over a
# stage is narrower than a grid step at high speed, so a grid-only brake cannot follow it
OFFGRID = ("coast", "full", "brake")


@dataclass(frozen=True)
class Resolution:
    """DP resolution: stage length [m] and speed step [m/s] (upper bounds: the grids are made
    uniform over the path length and the top speed, so the actual steps are a little finer)."""

    step_m: float = DEFAULT_STEP_M
    dv_m_per_s: float = DEFAULT_DV_M_PER_S
    # braking to a lower speed at no less than this fraction of the comfort deceleration, as
    # the kernel does (0: any rate, which the kernel cannot follow; see docs/optimiser.md)
    brake_min_fraction: float = 0.9

    def describe(self) -> dict[str, float]:
        return {"step_m": self.step_m, "dv_m_per_s": self.dv_m_per_s,
                "brake_min_fraction": self.brake_min_fraction}


SHORT_SECTION_M = 4000.0      # on shorter sections the stages are shortened in proportion ...
SHORT_GRID_MAX_FACTOR = 0.75  # ... where that shortens them to this fraction or less (3 km)


def short_section_grids(resolution: Resolution, length_m: float) -> list[Resolution]:
    """The grids the optimiser is run on: the given one and, on a section shorter than
    SHORT_SECTION_M, the same with its stages shortened in proportion to the length (at
    least SHORT_SECTION_M / step_m stages: 200 at the default 20 m). The whole optimiser (DP,
    export, fit, polish, local search) runs on each and the cheaper on-time result is kept,
    so the shorter stages can only help. On a short section a 20 m stage is a coarse unit:
    the exported switch points move in steps of over 1 % of the length and a feature shorter
    than a stage (generated seed 1127: an 18 m long 40 km/h restriction) is averaged into
    one, so the DP's path and its export land elsewhere than on finer grids (seed 1029,
    1.8 km down -30 permille: 20 m stages -18.27 kWh after the local search, the 2x grid
    -18.95; on 9.2 m stages -18.96). Alone, the shorter stages are not dependable (generated
    seed 1004, 0.9 km: no export of the grid twice as fine, 2.3 m stages, arrives in time;
    seed 1198: the 11 m grid's result 16 % dearer than the 20 m grid's), and only adding
    their candidates to one search was worse than either (seed 1100: the local search ran on
    another candidate, -24.94 -> -24.61 kWh), hence two full runs. The scale is the same for
    any requested resolution, so a grid twice as fine stays twice as fine. Only where the
    stages shrink to 3/4 or less (sections up to 3 km at the default): a grid a few per cent
    finer is no other grid, its second run a restart that lands on another local optimum of
    the kernel's plans (generated seed 1082, 3.9 km: 10 m stages 62.24 kWh, 9.7 m 62.03)."""
    grids = [resolution]
    if 0.0 < length_m <= SHORT_GRID_MAX_FACTOR * SHORT_SECTION_M:
        grids.append(replace(resolution, step_m=resolution.step_m * length_m / SHORT_SECTION_M))
    return grids


# ------------------------------------------------------------------ stages

@dataclass
class _StageType:
    """Transition matrices of one kind of stage (length, mean grade, curvature, limit)."""

    energy: np.ndarray        # (P,) net electrical energy of each grid pair i -> j [J]; inf if infeasible
    time: np.ndarray          # (P,) [s]
    force: np.ndarray         # (P,) wheel force needed (+ traction, - braking) [N]
    # off-grid decisions (coast, full traction): per decision (next speed (M,) with nan if
    # infeasible, time (M,) [s], energy (M,) [J])
    offgrid: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    # (h, sin_grade, curv, v_lim, rec, regen, brake_min_fraction, braking law): to cost moves
    # from any speed
    params: tuple = ()


@dataclass
class _Pairs:
    """The grid transitions i -> j within the comfort limits over a stage of length h
    (sorted by i; row i is ``i_idx[start[i]:start[i + 1]]``)."""

    i_idx: np.ndarray
    j_idx: np.ndarray
    start: np.ndarray


def _pairs(tp: TrainParams, v: np.ndarray, h: float) -> _Pairs:
    v2 = v * v
    lo = np.searchsorted(v2, v2 - 2.0 * h * tp.max_decel_m_per_s2 * (1 + 1e-9) - 1e-12, side="left")
    hi = np.searchsorted(v2, v2 + 2.0 * h * tp.max_accel_m_per_s2 * (1 + 1e-9) + 1e-12, side="right")
    counts = hi - lo
    i_idx = np.repeat(np.arange(len(v)), counts)
    start = np.concatenate([[0], np.cumsum(counts)])
    j_idx = np.arange(start[-1]) - np.repeat(start[:-1], counts) + np.repeat(lo, counts)
    return _Pairs(i_idx, j_idx, start)


def _pair_costs(tp: TrainParams, vi: np.ndarray, vj: np.ndarray, h: float, sin_grade: float,
                curv: float, v_lim: float, rec: float, regen: bool,
                brake_min_fraction: float, law: str = SERVICE,
                max_traction_drop: float = math.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Energy [J] (inf if infeasible), time [s] (inf if infeasible) and wheel force [N] of the
    constant-acceleration moves vi -> vj over a stage (any speeds: grid levels in the backward
    pass, the exact speed reached in the forward pass)."""
    meff = tp.effective_mass_kg
    a = (vj * vj - vi * vi) / (2.0 * h)
    vm = np.sqrt(0.5 * (vi * vi + vj * vj))
    # the stage's mean grade as rise/run, for the force laws (grade force m g sin(theta),
    # adhesion mu W cos(theta))
    grade = sin_grade / math.sqrt(1.0 - sin_grade * sin_grade)
    fg = grade_force_n(tp, grade)
    force = meff * a + running_resistance_n_array(tp, vm, curv) + fg
    with np.errstate(divide="ignore", invalid="ignore"):
        t = 2.0 * h / (vi + vj)
    ok = np.isfinite(t) & (vi <= v_lim + 1e-9) & (vj <= v_lim + 1e-9)
    trac = force > 0
    ok &= np.where(trac, (a <= tp.max_accel_m_per_s2 + 1e-9) & (force <= max_tractive_force_n_array(tp, vm, grade) + 1e-6),
                   (-a <= tp.max_decel_m_per_s2 + 1e-9) | (force >= 0))
    if brake_min_fraction > 0:
        # the kernel's traction is full effort (to a target speed) or a hold at it: a speed
        # falling under part traction (more than one grid step: a hold between levels) is
        # not a move it can drive, full effort on a climb is the off-grid decision "full".
        # Allowed, the DP slowed for a restriction on a climb under part traction, exported
        # as full power with the kernel braking at the restriction (generated seed 1036:
        # 37.30 kWh, on the grid twice as fine, which coasts there, 36.82)
        ok &= ~(trac & (vj < vi - max_traction_drop - 1e-9))
        # the kernel brakes at its braking law's rate (stops, limit drops): braking to a lower
        # speed is allowed only near that rate (or into a standstill), holding a speed at any force
        slow = (~trac) & (vj < vi - 1e-9)
        ok &= ~slow | _near_law_rate(tp, -a, vm, grade, force - meff * a, law, regen,
                                     brake_min_fraction) | ((vj <= 1e-9) & _into_stop_ok(tp, vi, h, grade,
                                                                                         force - meff * a, law, regen))
    fb = np.where(trac, 0.0, -force)
    ok &= fb <= max_braking_force_n_array(tp, vm, grade) + 1e-6
    fe = electric_brake_force_n_array(tp, vm, fb, regen)
    energy = np.where(trac, force * h / tp.traction_efficiency,
                      -rec * tp.regen_efficiency * fe * h)
    return np.where(ok, energy, _INF), np.where(ok, t, _INF), force


def _near_law_rate(tp: TrainParams, decel, vm, grade: float, passive_n, law: str, regen: bool,
                   fraction: float):
    """Whether a deceleration [m/s^2] is one the kernel's braking law gives at speed vm (within
    ``fraction``, never faster): the service law at least ``fraction`` x the comfort rate; the
    electric law within [fraction, 1] x what the electric brake alone gives there (its capacity
    falls with speed above the power limit's corner, so a stage's grid pair can only be near
    it; the off-grid brake decision follows it exactly). Up to 1 / fraction x the rate, the
    DP braked faster than the kernel can and its electric plans arrived late (generated seed
    1063: DP 106.5 s, kernel 113.4 s for T = 106.6 s)."""
    if law == SERVICE:
        return decel >= fraction * tp.max_decel_m_per_s2
    rate = braking_deceleration_m_per_s2_array(tp, vm, grade, passive_n, law, regen)
    return (decel >= fraction * rate) & (decel <= rate * (1.0 + 1e-9))


def _into_stop_ok(tp: TrainParams, vi, h: float, grade: float, passive_n, law: str, regen: bool):
    """Whether braking from ``vi`` [m/s] into standstill over a stage of length h [m] is one the
    kernel can drive: under the service law at any rate up to the comfort limit (checked by the
    caller; the kernel's stop is at the comfort rate), under the electric law only if the
    electric stopping curve from vi fits into h: its distance, the integral of u du / rate(u)
    from 0 to vi (the electric brake's rate, the comfort rate below its minimum speed), is at
    most h. The DP's last stage braked into the stop at up to the comfort rate where the
    kernel's electric curve is much gentler (generated seed 1127: the electric brake's force
    limit gives 0.4 m/s^2, the DP stopped at 0.74; its plan took 141.6 s in the kernel for the
    DP's 135.5)."""
    if law == SERVICE:
        return np.ones(np.shape(vi), dtype=bool)
    vi_a = np.atleast_1d(np.asarray(vi, dtype=float))
    p_a = np.broadcast_to(np.asarray(passive_n, dtype=float), vi_a.shape)
    x = (np.arange(16) + 0.5) / 16.0                      # midpoint rule in u = x vi
    u = vi_a[:, None] * x[None, :]
    rate = braking_deceleration_m_per_s2_array(tp, u.ravel(), grade, np.repeat(p_a, 16), law,
                                               regen).reshape(u.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        dist = np.sum(u / np.maximum(rate, 1e-9), axis=1) * vi_a / 16.0
    return dist <= h * (1.0 + 1e-6)


def _offgrid_moves(tp: TrainParams, v: np.ndarray, h: float, sin_grade: float, curv: float,
                   v_lim: float, rec: float, regen: bool,
                   law: str = SERVICE) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The decisions of :data:`OFFGRID` from speeds ``v`` over a stage, integrated with RK2
    (midpoint) in v^2: per decision (end speed, nan if infeasible; time [s]; energy [J])."""
    meff = tp.effective_mass_kg
    grade = sin_grade / math.sqrt(1.0 - sin_grade * sin_grade)
    fg = grade_force_n(tp, grade)
    offgrid = []
    for mode in OFFGRID:
        def accel2(vv):       # d(v^2)/ds = 2 a, and the tractive (+) or braking (-) force used
            r = running_resistance_n_array(tp, vv, curv)
            if mode == "coast":
                ft = np.zeros_like(vv)
            elif mode == "full":
                ft = np.maximum(np.minimum(max_tractive_force_n_array(tp, vv, grade),
                                           comfort_traction_limit_n(tp, r, fg)), 0.0)
            else:             # the kernel's brake of the plan's law (service: the comfort rate
                #                 unless adhesion limits; electric: the electric brake alone)
                dec = braking_deceleration_m_per_s2_array(tp, vv, grade, r + fg, law, regen)
                ft = -np.maximum(meff * dec - r - fg, 0.0)
            return 2.0 * (ft - r - fg) / meff, ft
        v2 = v * v
        d0, f0 = accel2(v)
        v2m = v2 + 0.5 * h * d0
        vmid = np.sqrt(np.maximum(v2m, 0.0))
        d1, f1 = accel2(vmid)
        v2e = v2 + h * d1
        ve = np.sqrt(np.maximum(v2e, 0.0))
        good = (v2m > 0) & (v2e > 1e-6) & (v <= v_lim + 1e-9) & (ve <= v_lim + 1e-9)
        if mode != "full":
            good &= v > 1e-9
        with np.errstate(divide="ignore", invalid="ignore"):
            # Simpson in 1/v over the stage (v at start, mid, end); constant-acceleration
            # form 2h/(v0+v1) from standstill
            tt = np.where(v > 1e-9, h / 6.0 * (1.0 / np.maximum(v, 1e-12) + 4.0 / np.maximum(vmid, 1e-12)
                                               + 1.0 / np.maximum(ve, 1e-12)), 2.0 * h / np.maximum(ve, 1e-12))
        if mode == "brake":
            en = -rec * tp.regen_efficiency * electric_brake_force_n_array(tp, vmid, -f1, regen) * h
        else:
            en = f1 * h / tp.traction_efficiency
        offgrid.append((np.where(good, ve, np.nan), np.where(good, tt, _INF), np.where(good, en, _INF)))
    return offgrid


def _stage_type(tp: TrainParams, v: np.ndarray, pairs: _Pairs, h: float, sin_grade: float,
                curv: float, v_lim: float, rec: float, regen: bool,
                brake_min_fraction: float, law: str = SERVICE) -> _StageType:
    args = (h, sin_grade, curv, v_lim, rec, regen)
    energy, t, force = _pair_costs(tp, v[pairs.i_idx], v[pairs.j_idx], *args, brake_min_fraction, law,
                                   max_traction_drop=float(v[1] - v[0]))
    return _StageType(energy, t, force, _offgrid_moves(tp, v, *args, law), args + (brake_min_fraction, law))


@dataclass
class DPProblem:
    """The stages and speed grid of one run, with transition matrices (lambda-independent)."""

    tp: TrainParams
    path: Path
    receptivity: float
    resolution: Resolution
    s: np.ndarray             # (N+1,) stage boundaries [m]
    v: np.ndarray             # (M,) speed grid [m/s]
    stage_kind: list[int]     # kind index of each stage
    kinds: list[_StageType]
    pairs: dict[float, _Pairs]
    kind_h: list[float]
    # off-grid interpolation per kind and decision: (lower index, weight)
    _interp: list[list["_Interp"]] = field(default_factory=list)
    build_s: float = 0.0
    braking: str = SERVICE    # the kernel braking law the DP's braking follows
    packed_cache: Any = None  # the flat arrays of the compiled backward pass (built on first use)

    @property
    def n_stages(self) -> int:
        return len(self.s) - 1


MAX_DP_MEMORY_BYTES = 2 * 1024 ** 3     # the DP's arrays may take at most this much [B]


def dp_memory_bytes(n_stages: int, n_levels: int, n_pairs: int, n_kinds: int) -> int:
    """Memory the DP needs [B]: the value function of every stage (float64, kept for the
    forward pass), per stage kind its transition energies, times and forces and the off-grid
    decisions, and the pair indices and the per-solve cost arrays (the largest kind)."""
    return 8 * ((n_stages + 1) * n_levels + n_kinds * (4 * n_pairs + 13 * n_levels) + 5 * n_pairs)


def _check_memory(n: int, m: int, n_pairs: int, n_kinds: int, resolution: Resolution) -> None:
    need = dp_memory_bytes(n, m, n_pairs, n_kinds)
    if need > MAX_DP_MEMORY_BYTES:
        raise InputError(
            f"the DP grid would need about {need / 1024 ** 3:.1f} GiB ({n} stages x {m} speed levels, "
            f"{n_pairs} transitions per stage, {n_kinds} stage kind(s)); the limit is "
            f"{MAX_DP_MEMORY_BYTES / 1024 ** 3:.0f} GiB: choose a larger step "
            f"(now {resolution.step_m:g} m, {resolution.dv_m_per_s:g} m/s)",
            where="--step-m / --dv-m-per-s")


def build_problem(tp: TrainParams, path: Path, receptivity: float,
                  resolution: Resolution = Resolution(), braking: str = SERVICE) -> DPProblem:
    """Stages, grid and transition matrices; ``braking`` is the kernel's braking law the plan
    will use (``"service"`` or ``"electric"``), so the DP brakes to a lower speed as that law
    does."""
    t0 = _time.perf_counter()
    L = path.length_m
    n = max(2, int(math.ceil(L / resolution.step_m - 1e-9)))
    s = np.linspace(0.0, L, n + 1)
    v_top = min(tp.max_speed_m_per_s, max(path.limit_m_per_s))
    m = max(3, int(math.ceil(v_top / resolution.dv_m_per_s - 1e-9)) + 1)
    v = np.linspace(0.0, v_top, m)
    regen = receptivity > 0 and tp.regen_max_power_w > 0
    # memory before anything is allocated: the value functions of all stages and the
    # transitions of one stage kind (counted without building them)
    v2 = v * v
    n_pairs = int(np.sum(np.searchsorted(v2, v2 + 2.0 * resolution.step_m * tp.max_accel_m_per_s2, side="right")
                         - np.searchsorted(v2, v2 - 2.0 * resolution.step_m * tp.max_decel_m_per_s2, side="left")))
    _check_memory(n, m, n_pairs, 1, resolution)
    keys: dict[tuple, int] = {}
    kinds: list[_StageType] = []
    stage_kind: list[int] = []
    pair_cache: dict[float, _Pairs] = {}
    kind_h: list[float] = []
    kind_args: list[tuple[float, float, float, float]] = []
    # the stages' geometry as arrays (the same arithmetic per stage as a loop over them, which
    # took 0.1-0.2 s per braking law on 50 km): the exact elevation change, the mean of 8
    # curvature samples, the lowest limit inside
    lim_s = np.asarray(path.limit_s)
    lim_v = np.asarray(path.limit_m_per_s)
    a_s, b_s = s[:-1], s[1:]
    h_s = b_s - a_s
    elev = np.array([path.elevation_m(x) for x in s])
    sin_s = (elev[1:] - elev[:-1]) / h_s
    xs = a_s[:, None] + (np.arange(8) + 0.5)[None, :] * h_s[:, None] / 8
    curv_deg = np.asarray(path.curvature_deg, dtype=float)
    curv_s = np.mean(curv_deg[np.searchsorted(np.asarray(path.curve_s), xs, side="right") - 1], axis=1)
    vl_s = lim_v[np.searchsorted(lim_s, a_s, side="right") - 1]
    for xl, vlim in zip(lim_s, lim_v):
        vl_s = np.where((xl > a_s) & (xl < b_s), np.minimum(vl_s, vlim), vl_s)
    vl_s = np.minimum(vl_s, v_top)
    key_rows = zip(np.round(h_s, 6).tolist(), np.round(sin_s, 10).tolist(), np.round(curv_s, 8).tolist(),
                   np.round(vl_s, 6).tolist())
    for k, key in enumerate(key_rows):
        idx = keys.get(key)
        if idx is None:
            idx = len(keys)
            keys[key] = idx
            kind_h.append(float(h_s[k]))
            kind_args.append((float(h_s[k]), float(sin_s[k]), float(curv_s[k]), float(vl_s[k])))
        stage_kind.append(idx)
    _check_memory(n, m, n_pairs, len(kind_args), resolution)
    for h, sin_g, curv, vl in kind_args:
        if h not in pair_cache:
            pair_cache[h] = _pairs(tp, v, h)
        kinds.append(_stage_type(tp, v, pair_cache[h], h, sin_g, curv, vl, receptivity, regen,
                                  resolution.brake_min_fraction, braking))
    prob = DPProblem(tp, path, receptivity, resolution, s, v, stage_kind, kinds, pair_cache, kind_h,
                     braking=braking)
    dv = v[1] - v[0]
    for kt in kinds:
        prob._interp.append([_Interp(np.nan_to_num(nv, nan=0.0) / dv, m) for nv, _, _ in kt.offgrid])
    prob.build_s = _time.perf_counter() - t0
    return prob


@dataclass
class DPSolution:
    lam: float                     # Lagrange multiplier [J/s]
    energy_j: float                # net energy along the reconstructed trajectory [J]
    time_s: float                  # DP-predicted running time (reconstructed path) [s]
    s: np.ndarray                  # stage boundaries [m]
    v: np.ndarray                  # speed at each boundary [m/s]
    # per stage: "power" | "hold" (traction, the speed not rising) | "coast" | "brake" (to a
    # lower speed) | "brake_hold" (braking while the speed holds or rises: a down-grade)
    regime: list[str]
    snapped: int = 0               # stages where no move from the exact speed was feasible




class _Interp:
    """Value function at fractional grid positions x (one per level): cubic (Catmull-Rom)
    where the four neighbours are finite, else linear where the two are, else the exact level
    (x on a level), else inf. The cubic removes most of the upward bias linear interpolation
    gives a convex value function, which would otherwise penalise long coasts and the slow
    power-limited acceleration at high speed. Indices and weights are precomputed."""

    def __init__(self, x: np.ndarray, m: int) -> None:
        lo = np.clip(np.floor(x).astype(int), 0, m - 2)
        w = np.clip(x - lo, 0.0, 1.0)
        self.lo, self.w = lo, w
        self.idx = np.stack([np.maximum(lo - 1, 0), lo, lo + 1, np.minimum(lo + 2, m - 1)])
        w2, w3 = w * w, w * w * w
        self.wc = 0.5 * np.stack([-w + 2 * w2 - w3, 2 - 5 * w2 + 3 * w3, w + 4 * w2 - 3 * w3, -w2 + w3])
        self.edge = (lo >= 1) & (lo + 2 <= m - 1)
        self.at_lo = w < 1e-12
        self.at_hi = w > 1 - 1e-12

    def apply(self, J: np.ndarray) -> np.ndarray:
        G = J[self.idx]
        fin = np.isfinite(G)
        with np.errstate(invalid="ignore"):
            cub = (self.wc * G).sum(axis=0)
            lin = (1.0 - self.w) * G[1] + self.w * G[2]
        ok2 = fin[1] & fin[2]
        out = np.where(ok2, lin, np.where(self.at_lo & fin[1], G[1], np.where(self.at_hi & fin[2], G[2], _INF)))
        return np.where(ok2 & fin[0] & fin[3] & self.edge, cub, out)


def solve_fixed_lambda(prob: DPProblem, lam: float) -> DPSolution | None:
    """Backward DP for E + lam T over all stages (one vectorised min per stage over the grid
    pairs and the off-grid decisions); forward reconstruction from standstill. None if no
    feasible path."""
    kern = _compiled_backward()
    if kern is None:
        cost = [kt.energy + lam * kt.time for kt in prob.kinds]
        ocost = [[en + lam * tt for _, tt, en in kt.offgrid] for kt in prob.kinds]
        Js = _backward_numpy(prob, cost, ocost)
    else:
        pk = _packed(prob)
        Js = np.empty((prob.n_stages + 1, len(prob.v)))
        kern(pk.stage_kind, pk.pair_off, pk.start, pk.jidx, pk.energy + lam * pk.time,
             pk.oenergy + lam * pk.otime, pk.idx, pk.wc, pk.w, pk.edge, pk.at_lo, pk.at_hi, Js)
    if not np.isfinite(Js[0, 0]):
        return None
    return _forward(prob, lam, Js)


def _forward(prob: DPProblem, lam: float, Js: np.ndarray) -> DPSolution:
    """Forward reconstruction from standstill with the exact speed reached
    (:func:`optimise.profiles._forward.forward`, compiled): at every stage the decision is
    re-derived for the speed the train actually has, with the moves costed from that speed
    (the grid's rows where it is on a level, the same force laws from the exact speed where an
    off-grid decision left it between levels) and the next stage's value function at the
    landing speed. Time and energy are summed along this one trajectory, so the time the
    lambda search sees is the time of the path that is exported.

    (Costing a move from the nearest level instead, as before, made the trajectory jump to
    that level: a coast became coast-and-power pulses and its time and energy were those of
    another path; see docs/optimiser.md.) In Python this pass took about 0.3 s per solve on a
    50 km section; compiled, a few ms, with the same path bit for bit."""
    from optimise.profiles._forward import REGIMES, forward
    pk = _packed(prob)
    n = prob.n_stages
    vs = np.zeros(n + 1)
    reg = np.zeros(n, dtype=np.int64)
    t_tot, e_tot, snapped = forward(pk.train, pk.fc_v, pk.fc_f, pk.kparams, pk.stage_kind, pk.pair_off, pk.start,
                                    pk.jidx, pk.energy + lam * pk.time, pk.time, pk.energy, pk.force,
                                    pk.oenergy + lam * pk.otime, pk.onext, pk.otime, pk.oenergy, pk.idx, pk.w,
                                    pk.edge, Js, prob.v, lam, vs, reg)
    return DPSolution(lam, float(e_tot), float(t_tot), prob.s, vs, [REGIMES[r] for r in reg], int(snapped))


def _backward_numpy(prob: DPProblem, cost: list[np.ndarray], ocost: list[list[np.ndarray]]) -> np.ndarray:
    """The backward recursion in numpy (the reference for the compiled pass): one
    ``minimum.reduceat`` over the grid pairs per stage and the off-grid decisions against the
    interpolated next value function. Returns the value functions (n + 1, m)."""
    m = len(prob.v)
    n = prob.n_stages
    Js = np.empty((n + 1, m))
    J = np.full(m, _INF)
    J[0] = 0.0
    Js[n] = J
    for k in range(n - 1, -1, -1):
        ki = prob.stage_kind[k]
        pr = prob.pairs[prob.kind_h[ki]]
        best = np.minimum.reduceat(cost[ki] + J[pr.j_idx], pr.start[:-1])
        for d, ip in enumerate(prob._interp[ki]):
            best = np.minimum(best, ocost[ki][d] + ip.apply(J))
        J = best
        Js[k] = J
    return Js


_NUMBA_BACKWARD: Any = None


def _compiled_backward():
    """The numba backward pass (:mod:`optimise.profiles._backward`), or None where numba is
    missing or ``NETSIM_NO_NUMBA=1``; imported on first use (numba takes a while to load)."""
    global _NUMBA_BACKWARD
    if _NUMBA_BACKWARD is None:
        import os
        _NUMBA_BACKWARD = False
        if os.environ.get("NETSIM_NO_NUMBA", "") != "1":
            try:
                from optimise.profiles._backward import backward
                _NUMBA_BACKWARD = backward
            except ImportError:       # pragma: no cover - numba is a dependency
                pass
    return _NUMBA_BACKWARD or None


@dataclass
class _Packed:
    """The problem's transitions as flat arrays for the compiled pass (see _backward.py)."""

    stage_kind: np.ndarray
    pair_off: np.ndarray
    start: np.ndarray
    jidx: np.ndarray
    energy: np.ndarray
    time: np.ndarray
    oenergy: np.ndarray
    otime: np.ndarray
    idx: np.ndarray
    wc: np.ndarray
    w: np.ndarray
    edge: np.ndarray
    at_lo: np.ndarray
    at_hi: np.ndarray
    force: np.ndarray          # (pairs,) the grid pairs' wheel forces [N]
    onext: np.ndarray          # (kinds, 3, m) landing speed of each off-grid decision (nan: infeasible)
    kparams: np.ndarray        # (kinds, 4) h, sin(grade), curvature, limit of each stage kind
    train: np.ndarray          # the train and problem scalars (_forward.train_vector)
    fc_v: np.ndarray           # the speed-force curve (empty without one)
    fc_f: np.ndarray


def _packed(prob: DPProblem) -> _Packed:
    if prob.packed_cache is not None:
        return prob.packed_cache
    from optimise.profiles._forward import force_curve_arrays, train_vector
    offs, starts, jidx, en, tt, ff = [], [], [], [], [], []
    off = 0
    for ki, kt in enumerate(prob.kinds):
        pr = prob.pairs[prob.kind_h[ki]]
        # only the feasible pairs (finite energy; about 40 % of the comfort band: most braking
        # pairs are off the braking law's rate) and the first of each row, so a row whose
        # pairs are all infeasible keeps its first target (argmin's answer on it)
        keep = np.isfinite(kt.energy)
        keep[pr.start[:-1][pr.start[:-1] < pr.start[1:]]] = True
        offs.append(off)
        starts.append(np.concatenate([[0], np.cumsum(keep)])[pr.start])
        jidx.append(pr.j_idx[keep])
        en.append(kt.energy[keep])
        tt.append(kt.time[keep])
        ff.append(kt.force[keep])
        off += int(keep.sum())
    p0 = prob.kinds[0].params
    fc_v, fc_f = force_curve_arrays(prob.tp)
    ips = prob._interp
    prob.packed_cache = _Packed(
        np.asarray(prob.stage_kind, dtype=np.int64), np.asarray(offs, dtype=np.int64),
        np.stack(starts).astype(np.int64), np.concatenate(jidx).astype(np.int64),
        np.concatenate(en), np.concatenate(tt),
        np.array([[e for _, _, e in kt.offgrid] for kt in prob.kinds]),
        np.array([[t for _, t, _ in kt.offgrid] for kt in prob.kinds]),
        np.array([[ip.idx for ip in row] for row in ips], dtype=np.int64),
        np.array([[ip.wc for ip in row] for row in ips]),
        np.array([[ip.w for ip in row] for row in ips]),
        np.array([[ip.edge for ip in row] for row in ips]),
        np.array([[ip.at_lo for ip in row] for row in ips]),
        np.array([[ip.at_hi for ip in row] for row in ips]),
        np.concatenate(ff),
        np.array([[nv for nv, _, _ in kt.offgrid] for kt in prob.kinds]),
        np.array([kt.params[:4] for kt in prob.kinds], dtype=float),
        train_vector(prob.tp, p0[4], p0[5], p0[6], p0[7], float(prob.v[1] - prob.v[0])), fc_v, fc_f)
    return prob.packed_cache


# the lambda search stops when lambda is known to this (in log lambda, i.e. 0.2 %). Where T(lambda)
# jumps across T (the 50 km section of bench/bench_profiles.py: 1816.9 s and 1803.3 s either
# side of 1812.1 s within 1 % of lambda) the last 3 solves only bisect the jump; 1e-2 would save
# them but moved 30 of the 116 bundled Babylon plans by up to 1.8 % of their energy (either way):
# kept at 2e-3, so the plans stay as they are
LAMBDA_XTOL = 2e-3


def solve_for_time(prob: DPProblem, running_time_s: float, *, max_iter: int = 40,
                   tol_s: float = 0.25, lambda_guess: float | None = None,
                   ) -> tuple[DPSolution, list[dict[str, float]], DPSolution | None]:
    """Root search on lambda for the DP optimum whose time is at most T and as close to it as
    the grid allows. Returns that solution, the iteration history and the solution just on
    the slow side of T (None if none): T(lambda) of a discrete problem jumps, and the optimum
    for T may have the structure of either side."""
    hist: list[dict[str, float]] = []

    def run(lam):
        sol = solve_fixed_lambda(prob, lam)
        if sol is None:
            raise RuntimeError("the DP found no feasible profile (check limits and grid)")
        hist.append({"lambda_j_per_s": lam, "dp_time_s": sol.time_s, "dp_energy_kwh": sol.energy_j / J_PER_KWH})
        return sol
    # the bracket: from 1e5 J/s by factors of 10, or (``lambda_guess``, e.g. another braking
    # law's multiplier for the same T) from a factor of 3 either side of the guess
    lo, hi = LAMBDA_MIN_J_PER_S, (1e5 if lambda_guess is None else max(3.0 * lambda_guess, 10.0))
    s_hi = run(hi)
    s_lo = None
    while s_hi.time_s > running_time_s and hi < 1e10:
        lo, s_lo = hi, s_hi
        hi *= 10.0
        s_hi = run(hi)
        if s_hi.time_s > running_time_s and s_lo.time_s - s_hi.time_s < 0.05 * (s_hi.time_s - running_time_s):
            # ten times the price of time bought less than 5 % of the time still missing: the
            # DP's fastest path is near (e.g. the electric law's braking cannot meet T: seed
            # 1167, 279.9 -> 279.7 s per decade for T = 267.1 s); searching on to 1e10 J/s
            # cost 6-8 solves
            break
    if s_hi.time_s > running_time_s:
        return s_hi, hist, None    # the DP cannot meet T: fastest it knows
    if s_lo is None and lambda_guess is not None:
        lo = max(hi / 9.0, LAMBDA_MIN_J_PER_S)
        while lo > LAMBDA_MIN_J_PER_S:
            s_lo = run(lo)
            if s_lo.time_s > running_time_s:
                break
            hi, s_hi = lo, s_lo
            lo = max(lo / 10.0, LAMBDA_MIN_J_PER_S)
            s_lo = None
    if s_lo is None:
        s_lo = run(lo)
        if s_lo.time_s <= running_time_s:
            return s_lo, hist, None    # T is generous: energy is minimised even at lambda = lo
    # Brent's method (scipy.optimize.brentq) on log(lambda): T(lambda) is a non-increasing step
    # function, so the bracket always holds and the root is a jump or a crossing; it stops
    # early once a solution on the fast side is within tol_s of T, or when lambda is known to
    # LAMBDA_XTOL. Kept: the fast-side solution nearest T, and the slow-side one nearest T.
    best, slow = s_hi, s_lo
    memo = {math.log(lo): s_lo, math.log(hi): s_hi}

    def g(x: float) -> float:
        nonlocal best, slow
        sm = memo.get(x)
        if sm is None:
            sm = memo[x] = run(math.exp(x))
        fm = sm.time_s - running_time_s
        if fm <= 0:
            if sm.time_s >= best.time_s:
                best = sm
            if -fm < tol_s:
                raise _Found(sm)
        elif sm.time_s <= slow.time_s:
            slow = sm
        return fm
    _brentq_or_found(g, math.log(lo), math.log(hi), xtol=LAMBDA_XTOL, maxiter=max_iter)
    return best, hist, slow


class _Found(Exception):
    """Raised by a root-finder's function to stop the search: ``value`` is good enough."""

    def __init__(self, value: Any) -> None:
        super().__init__()
        self.value = value


def _brentq_or_found(f, a: float, b: float, *, xtol: float, maxiter: int) -> Any:
    """``scipy.optimize.brentq`` on [a, b] (no error if it has not converged in ``maxiter``);
    returns the value of a :class:`_Found` that ``f`` raised, else None. scipy.optimize is
    imported here, not with the module: it takes 0.65 s and a simulation that only reads
    cached plans never needs it."""
    from scipy.optimize import brentq
    try:
        brentq(f, a, b, xtol=xtol, maxiter=maxiter, disp=False)
    except _Found as hit:
        return hit.value
    return None


# ------------------------------------------------------------------ DP optimum -> driving plan

CRUISE_BAND_LEVELS = 2.5     # a speed band this many grid steps wide counts as one speed (chatter)
CRUISE_MIN_STAGES = 20       # shortest pulse-and-glide stretch read as a cruise [stages]


def _is_cruise(group: list[list], v: np.ndarray, regime: list[str]) -> bool:
    """A stretch of short runs within a speed band is a cruise (pulse and glide) if its powering
    makes up for most of what its coasting loses: its net speed loss is less than a quarter
    of the coasting stages' rate times its length. A coast whose speed the DP's grid nudges
    back up now and then (a stage snapped to a level) keeps falling at most of the coasting
    rate and stays a coast."""
    a, b = group[0][1], group[-1][2]
    drops = [v[k] - v[k + 1] for k in range(a, b) if regime[k] in ("coast", "brake")]
    if not drops:
        return True
    rate = max(sum(drops) / len(drops), 0.0)
    return (v[a] - v[b]) < 0.25 * rate * (b - a)


def plan_from_solution(sol: DPSolution, *, regen: bool, v_cap: float, min_run_stages: int = 3,
                       keep_pulses: bool = False, staircase: bool = True,
                       dv_m_per_s: float = DEFAULT_DV_M_PER_S,
                       label: str = "optimal (DP)", braking: str = SERVICE,
                       coast_accel=None, follow_grade: bool = False) -> DrivingPlan:
    """Switch points by position and target speeds from the DP trajectory.

    Stages are classed as powering (accelerating or holding under traction), braking down a
    grade while the speed holds or rises, or neither (coasting, or braking to a lower speed),
    and consecutive stages of one class form runs. A DP cruise is often not a run of "hold" stages: where holding a grid
    level is not the cheapest way to keep a speed (the level lies off the best cruising
    speed, or the power limit makes the grid's accelerations infeasible), the DP alternates
    short coasts and full-power pulses that keep the speed within a fraction of a grid step.
    Such a stretch is a cruise at its time-mean speed: a maximal sequence of two or more
    consecutive runs, each keeping the speed within ``CRUISE_BAND_LEVELS`` grid steps, becomes
    one powering run held at the stretch's length / time (so the exported hold takes the DP's
    time). Classing those pulses by their length instead (the rule that remains for isolated
    short runs: shorter than ``min_run_stages`` joins the run before it) turned a 16 km
    pulse-and-glide cruise into a 16 km coast, 114 s late (issue #14). A powering run becomes
    ``power`` to its highest (cruise: time-mean) speed (the kernel drives at full effort up
    to it and holds it); a down-grade braking run becomes ``power`` to its entry speed (the
    kernel holds it by braking; with the run's highest speed as the target the kernel powered
    up to it on the down-grade where the DP brakes: seed 1040 of the property sweep, a DP
    estimate of 10.36 kWh driven as 13.66); where ``coast_accel(s, v)`` (the coasting
    acceleration [m/s^2]) is given and the run's speed rises, the train first coasts up to the
    run's time-mean speed and holds that. A non-powering run becomes ``coast`` (the kernel
    brakes itself for limits and the stop).
    """
    v = np.asarray(sol.v, dtype=float)
    s = np.asarray(sol.s, dtype=float)
    n = len(sol.regime)
    band = CRUISE_BAND_LEVELS * dv_m_per_s
    runs: list[list] = []          # [class, start_stage, end_stage_exclusive]
    for k, r in enumerate(sol.regime):
        c = "P" if r in ("power", "hold") else "H" if r == "brake_hold" else "C"
        if runs and runs[-1][0] == c:
            runs[-1][2] = k + 1
        else:
            runs.append([c, k, k + 1])

    def flat(r) -> bool:
        seg = v[r[1]:r[2] + 1]
        return r[1] > 0 and r[2] < n and float(seg.max() - seg.min()) <= band
    # effective speed per stage boundary for the targets: cruise stretches at their time-mean
    v_eff = v.copy()
    merged: list[list] = []
    idx = 0
    while idx < len(runs):
        # the longest stretch of flat runs from here whose speeds stay within the band
        jdx, lo_v, hi_v = idx, math.inf, -math.inf
        while jdx < len(runs) and flat(runs[jdx]):
            seg = v[runs[jdx][1]:runs[jdx][2] + 1]
            if max(hi_v, seg.max()) - min(lo_v, seg.min()) > band:
                break
            lo_v, hi_v = min(lo_v, seg.min()), max(hi_v, seg.max())
            jdx += 1
        group = runs[idx:jdx]
        if (len(group) >= 2 and group[-1][2] - group[0][1] >= CRUISE_MIN_STAGES
                and _is_cruise(group, v, sol.regime)):
            a, b = group[0][1], group[-1][2]
            t = np.sum(2.0 * np.diff(s[a:b + 1]) / (v[a:b] + v[a + 1:b + 1]))
            v_eff[a:b + 1] = (s[b] - s[a]) / t
            merged.append(["P", a, b])
            idx = jdx
            continue
        merged.append(runs[idx])
        idx += 1
    runs = merged
    changed = True
    while changed and len(runs) > 1:
        changed = False
        for idx in range(1, len(runs)):
            if runs[idx][0] == runs[idx - 1][0]:
                runs[idx - 1][2] = runs[idx][2]
                del runs[idx]
                changed = True
                break
            r = runs[idx]
            # a short run joins the run before it, unless it is a coast after powering that
            # loses more than the band: a real coast (e.g. into a speed restriction), which
            # the kernel would otherwise drive as a hold and a brake (generated seed 1104)
            real_coast = r[0] == "C" and runs[idx - 1][0] == "P" and v[r[1]] - v[r[2]] > band
            # a short traction pulse in a coast (the speed still falling, more slowly than
            # coasting) is kept: on a steep up-grade the DP's coast to the stop needs it
            # (generated seed 1124: without it the kernel's coast stalls short of the stop)
            pulse = r[0] == "P" and runs[idx - 1][0] == "C" and keep_pulses
            # a short powering run that gains much more than the band is a real acceleration (out
            # of a speed restriction: generated seed 1127, absorbed into the coast around it
            # the kernel coasted on at the restriction's speed and arrived 12.6 s late)
            # (more than 4 bands: a one-stage pulse snapping the speed back up a few levels in
            # a coast is grid noise, kept it cost seed 1139 1.6 %)
            real_power = r[0] == "P" and float(np.max(v[r[1]:r[2] + 1])) - v[r[1]] > 4.0 * band
            pulse = pulse or real_power
            if r[2] - r[1] < min_run_stages and idx < len(runs) - 1 and not (real_coast or pulse):
                runs[idx - 1][2] = r[2]
                del runs[idx]
                changed = True
                break
    cmds: list[PlanCommand] = []
    for c, a, b in runs:
        start = float(s[a])
        if c == "P":
            steps = (_power_steps(v_eff, a, b, band, min_run_stages) if staircase
                     else [(a, float(np.max(v_eff[a:b + 1])))])
            for k0, vt in steps:
                cmds.append(PlanCommand(float(s[k0]), "power", min(vt, v_cap)))
        elif c == "H" and follow_grade and coast_accel is not None and _ramp_commands(
                cmds, s, v, a, b, band, v_cap, coast_accel):
            pass
        elif c == "H":
            # braking down a grade with the speed held or rising: coast up to the run's
            # time-mean speed (so the run takes the DP's time), then hold it (the kernel's
            # power command brakes to hold a speed on a down-grade; the run's highest speed
            # as the target would make the kernel power up to it first)
            vt = min(float((s[b] - s[a]) / np.sum(2.0 * np.diff(s[a:b + 1]) / (v[a:b] + v[a + 1:b + 1]))), v_cap)
            v0 = float(v[a])
            x_hold = start
            if vt > v0 + 1e-6 and coast_accel is not None:
                acc = coast_accel(start, 0.5 * (v0 + vt))
                if acc > 1e-6:
                    x_hold = min(start + (vt * vt - v0 * v0) / (2.0 * acc), float(s[b]))
            if x_hold > start + 1.0:
                cmds.append(PlanCommand(start, "coast"))
                cmds.append(PlanCommand(x_hold, "power", vt))
            else:
                cmds.append(PlanCommand(start, "power", min(v0, vt)))
        else:
            cmds.append(PlanCommand(start, "coast"))
    if (follow_grade and coast_accel is not None and len(cmds) > 1 and cmds[0].mode == "power"
            and cmds[1].mode == "coast" and runs[0][0] == "P" and runs[0][2] <= min_run_stages
            and coast_accel(0.0, 0.0) > 0.0):
        # the DP's first move from standstill down a grade is a gentle one the grade mostly
        # gives (generated seed 1092, -31 permille: 0 -> 3.5 m/s over the first stage at
        # 0.31 m/s^2 with almost no traction); exported as power to 3.5 m/s the kernel drives
        # it at full effort (1.09 m/s^2: 0.45 kWh where the GA's rolling start costs 0.05).
        # Rolling away is what the DP does: a burst of full power for the first metre
        # (the coast after it is a time knob: a longer burst is a faster start), then coast
        # (the GA's plan there: one tick of power, then a roll)
        # (to the top speed: the burst's end alone sets the start, and the time falls as it
        # moves on; a target the burst reaches would be held, braking down the grade)
        cmds[0] = PlanCommand(0.0, "power", v_cap)
        cmds[1] = PlanCommand(min(0.5, 0.5 * cmds[2].start_m) if len(cmds) > 2 else 0.5, "coast")
    # a coast after a coast (a down-grade run that coasts first) says nothing new
    cmds = [c for i, c in enumerate(cmds) if not (i > 0 and c.mode == "coast" and cmds[i - 1].mode == "coast")]
    if cmds and cmds[0].mode != "power":
        cmds.insert(0, PlanCommand(0.0, "power", float(np.max(v))))
    return DrivingPlan(target_speed_m_per_s=v_cap, regen=regen, commands=tuple(cmds), label=label,
                       braking=braking)


RAMP_MAX_STEPS = 8          # most hold steps a braking ramp down a grade is exported as


def _ramp_commands(cmds: list[PlanCommand], s: np.ndarray, v: np.ndarray, a: int, b: int, band: float,
                   v_cap: float, coast_accel) -> bool:
    """Export a run of stages [a, b) where the DP brakes down a grade while its speed rises
    (a braking ramp: regenerating the grade's energy instead of gaining it all as speed) as a
    staircase of holds: hold the entry speed, then for each step coast up to the next speed so
    as to reach it where the DP does and hold that (the kernel's ``power`` command brakes to
    hold a speed down a grade). Appends to ``cmds`` and returns True; False (nothing
    appended) where the rise is within 4 grid bands or the grade does not accelerate a
    coasting train. One hold at the run's time-mean speed (the other export) leaves the train
    at that speed at the run's end where the DP is much faster: generated seed 1167 (rec 1,
    19.3 -> 28.9 m/s braking down 29 permille, then 35 permille up) was exported as a hold at
    23.3 m/s, the kernel's train came to the up-grade 5.6 m/s slower, the fit powered up it
    and the run cost -12.6 kWh where the DP's path gives -24.6."""
    v0, v1 = float(v[a]), min(float(v[b]), v_cap)
    if v1 - v0 <= 4.0 * band or v0 < 1.0:
        return False                     # (from standstill: a hold at 0 m/s never starts)
    n_steps = int(min(RAMP_MAX_STEPS, max(1, math.floor((v1 - v0) / (2.0 * band)))))
    out = [PlanCommand(float(s[a]), "power", v0)]
    u_prev, x_prev = v0, float(s[a])
    for q in range(1, n_steps + 1):
        u = v0 + (v1 - v0) * q / n_steps
        k = a + int(np.argmax(v[a:b + 1] >= u - 1e-9))
        x_k = float(s[k])
        acc = coast_accel(0.5 * (x_prev + x_k), 0.5 * (u_prev + u))
        if acc <= 1e-6:
            return False
        y = max(x_k - (u * u - u_prev * u_prev) / (2.0 * acc), x_prev + 1.0)
        if y >= x_k - 1.0:
            continue                     # no room to coast up to this step: the next one
        out += [PlanCommand(y, "coast"), PlanCommand(x_k, "power", u)]
        u_prev, x_prev = u, x_k
    cmds += out
    return True


def _power_steps(v: np.ndarray, a: int, b: int, band: float, min_plateau: int) -> list[tuple[int, float]]:
    """The power commands of a powering run over stages [a, b): (start stage, target speed).

    One command to the run's highest speed makes the kernel drive at full effort up to it
    from the run's start; where the DP holds a speed (or lets it fall) for ``min_plateau``
    stages or more and then accelerates again, that is a staircase: power to the first
    speed, hold it, and at the start of the rise power to the next (generated seeds 1104 and
    1124: a hold at 16.2 m/s for 1.9 km, then a rise to 17.4 m/s before the coast, driven as
    17.4 m/s from the start and slowed down to meet T, 5.5 % dearer than the DP's path).
    Steps whose targets lie within ``band`` of the step before are one step (grid chatter)."""
    steps: list[list] = [[a, float(v[a])]]
    u, stall = float(v[a]), 0
    for k in range(a + 1, b + 1):
        vk = float(v[k])
        if vk > u + 1e-9:
            if stall >= min_plateau:
                steps.append([k - 1, vk])     # the rise starts at the stage before
            else:
                steps[-1][1] = max(steps[-1][1], vk)
            u, stall = vk, 0
        else:
            stall += 1
    merged: list[list] = []
    for st in steps:
        if merged and st[1] <= merged[-1][1] + band:
            merged[-1][1] = max(merged[-1][1], st[1])
        else:
            merged.append(st)
    return [(k, vt) for k, vt in merged]


def _coast_accel(tp: TrainParams, path: Path, s: float, v: float) -> float:
    """Acceleration when coasting at path position s and speed v [m/s^2]:
    -(R(v) + F_g) / m_eff (000 Eq. 8-9)."""
    g = path.grade_at(s)
    return -(running_resistance_n(tp, v, path.curvature_at(s)) + grade_force_n(tp, g)) / tp.effective_mass_kg


def _coast_knobs(plan: DrivingPlan) -> list[int]:
    """The coasting commands that can move (a coast from standstill at the start, rolling
    away down a grade, is not a coasting point: moved, the train would start flat out)."""
    return [i for i, c in enumerate(plan.commands) if c.mode == "coast" and not (i == 0 and c.start_m <= 0.0)]


def _last_coast(plan: DrivingPlan) -> int | None:
    return max(_coast_knobs(plan), default=None)


def _scaled(plan: DrivingPlan, factor: float, coast_m: float | None, v_cap: float,
            knob: int | None = None) -> DrivingPlan:
    """The plan with its target speeds x ``factor`` and coasting command ``knob`` (default:
    the last) moved to ``coast_m``."""
    cmds = []
    k = _last_coast(plan) if knob is None else knob
    pc = plan.commands
    for i, c in enumerate(pc):
        if c.mode == "power":
            cmds.append(PlanCommand(c.start_m, "power", min(v_cap, c.speed_m_per_s * factor)))
        elif i == k and coast_m is not None:
            # kept between its neighbours (moved to the next command's start = dropped)
            x = min(coast_m, pc[i + 1].start_m) if i + 1 < len(pc) else coast_m
            cmds.append(PlanCommand(max(x, pc[i - 1].start_m if i > 0 else 0.0), "coast"))
        else:
            cmds.append(c)
    return replace(plan, commands=tuple(cmds))


@dataclass
class _Eval:
    plan: DrivingPlan
    time_s: float
    energy_j: float


class _Kernel:
    """Kernel evaluations of plans (net energy with receptivity), memoised."""

    def __init__(self, tp, path, rec, dt_s, max_time_s: float = 4 * 3600.0):
        self.tp, self.path, self.rec, self.dt_s = tp, path, rec, dt_s
        self.max_time_s = max_time_s
        self.calls = 0
        self._memo: dict[DrivingPlan, _Eval] = {}
        self._curves: dict[float, PathCurves] = {}
        self.errors: list[str] = []

    def __call__(self, plan: DrivingPlan) -> _Eval:
        hit = self._memo.get(plan)
        if hit is not None:
            return hit
        self.calls += 1
        # the whole run in one compiled call (SegmentRun.run_to_arrival, as the simulation's
        # re-plan trials), the braking curves built once per target speed and shared: the same
        # ticks as run_profile's loop of advance() calls, which cost 0.02 s a run on 50 km
        try:
            curves = self._curves.get(plan.target_speed_m_per_s)
            if curves is None:
                curves = self._curves[plan.target_speed_m_per_s] = PathCurves(
                    self.tp, self.path, v_cap=plan.target_speed_m_per_s, braking=SERVICE, regen=plan.regen)
            run = SegmentRun(self.tp, self.path, plan, curves=curves)
            arrived = run.run_to_arrival(self.dt_s, self.max_time_s)
        except (StallError, InputError):
            arrived = False
        except ValueError as err:
            # the kernel could not build the plan's braking curves (generated seed 1245: the
            # electric law's stopping curve on a steep down-grade, math domain error in
            # netsim.tps.Curve.braking): a plan the kernel cannot drive, counted in
            # info["kernel_errors"]
            self.errors.append(f"{plan.braking}: {type(err).__name__}: {err}")
            arrived = False
        if arrived:
            t = run.totals
            e = _Eval(plan, t.time_s, t.traction_elec_j - self.rec * t.regen_elec_j)
        else:                                 # stalls, or does not arrive within max_time_s
            e = _Eval(plan, math.inf, math.inf)
        self._memo[plan] = e
        return e


def _fit_coast_at_scale(kern: _Kernel, plan: DrivingPlan, factor: float, T: float, tol: float,
                       v_cap: float, knob: int | None = None, x_start: float | None = None,
                       step_m: float | None = None) -> _Eval | None:
    """Move the last coasting point so the kernel time is within [T - tol, T]; None if the
    window cannot be reached by that point alone.

    The running time usually falls as the point moves on, but not always (a last command that
    holds a speed down a falling grade is slower than coasting there), so no direction is
    assumed: a sign change of t(x) - target is bracketed from the DP's own point, the ends and
    a coarse scan, then closed by Illinois regula falsi (a stall counts as very slow)."""
    cmds = plan.commands
    last_c = _last_coast(plan) if knob is None else knob
    L = kern.path.length_m
    if last_c is None:
        e = kern(_scaled(plan, factor, None, v_cap))
        return e if T - tol <= e.time_s <= T else None
    # (0.1 m after the command before: a burst of power from standstill down a steep grade
    # is shorter than a metre, generated seed 1092: 0.2 m, one tick)
    lo = (cmds[last_c - 1].start_m if last_c > 0 else 0.0) + 0.1
    hi = cmds[last_c + 1].start_m - 1.0 if last_c + 1 < len(cmds) else L
    target = T - 0.2 * tol            # near the top of the window: a faster run costs energy
    seen: list[tuple[float, _Eval]] = []

    def ev(x):
        e = kern(_scaled(plan, factor, x, v_cap, last_c))
        seen.append((x, e))
        return e

    def g(e):
        return (e.time_s if math.isfinite(e.time_s) else 1e9) - target
    x0 = min(max(cmds[last_c].start_m if x_start is None else x_start, lo), hi)
    e0 = ev(x0)
    if T - tol <= e0.time_s <= T:
        return e0
    # the usual case first: too slow -> coast later, too fast -> coast earlier (from a warm
    # start, the polish's neighbouring fit, in smaller steps)
    step, x, direction = (0.05 * L if step_m is None else step_m), x0, (1.0 if g(e0) > 0 else -1.0)
    while lo < x < hi or x == x0:
        x = min(hi, max(lo, x + direction * step))
        e = ev(x)
        if T - tol <= e.time_s <= T:
            return e
        if g(e) * g(e0) < 0 or x in (lo, hi):
            break
        step *= 2.0
    bracket = None
    for n_scan in (0, 6):
        if n_scan:
            for x in list(np.linspace(lo, hi, n_scan)):
                e = ev(float(x))
                if T - tol <= e.time_s <= T:
                    return e
        pts = sorted(seen, key=lambda p: p[0])
        for (xa, ea), (xb, eb) in zip(pts, pts[1:]):
            if g(ea) * g(eb) < 0:
                # prefer the bracket nearest the DP's point
                if bracket is None or abs(0.5 * (xa + xb) - x0) < abs(0.5 * (bracket[0] + bracket[2]) - x0):
                    bracket = (xa, ea, xb, eb)
        if bracket is not None:
            break
    if bracket is None:
        return None
    # Illinois regula falsi, kept rather than brentq (measured): the kernel's time is flat in
    # the coasting point between ticks (a coast command while riding the speed cap starts at
    # the next tick), so which point of the window a method lands on is arbitrary at the
    # optimiser's tick but not at the simulation's; with brentq the 510 s FOLLOW-1 run of
    # tests/simulation/test_day_simulation.py came out 0.23 % above the coasting plan (237.62
    # against 237.08 kWh; the test allows 0.1 %), with this loop it is not above it.
    xa, ea, xb, eb = bracket
    fa, fb = g(ea), g(eb)
    side = 0
    for _ in range(40):
        if abs(fa) >= 1e8 or abs(fb) >= 1e8 or fa == fb:
            x = 0.5 * (xa + xb)
        else:
            x = xb - fb * (xb - xa) / (fb - fa)
            if not (min(xa, xb) < x < max(xa, xb)):
                x = 0.5 * (xa + xb)
        e = ev(x)
        if T - tol <= e.time_s <= T:
            return e
        fx = g(e)
        if fx * fa > 0:
            xa, fa = x, fx
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            xb, fb = x, fx
            if side == 1:
                fa *= 0.5
            side = 1
        if abs(xb - xa) < 0.01:
            break
    # the kernel's running time can jump by a fraction of a tick where the coast meets the
    # braking curve at a step boundary: then take the on-time side of the jump if it is within
    # the 0.5 s
    ok = [e for _, e in seen if T - JUMP_TOL_S <= e.time_s <= T]
    return max(ok, key=lambda e: e.time_s) if ok else None


POLISH_RANGE = 0.12        # the polish scales the target speeds within 1 -+ this
POLISH_TIME_TOL_S = 0.01   # time window of the polish candidates [s]
POLISH_ITERATIONS = 12     # golden-section steps (final bracket 0.24 x 0.618^12 = 0.07 %)


def fit_plan_to_time(kern: _Kernel, plan: DrivingPlan, T: float, lam: float, *, tol: float,
                     polish: bool, v_cap: float, polish_range: float = POLISH_RANGE,
                     polish_iterations: int = POLISH_ITERATIONS, local: bool = True) -> tuple[_Eval, dict[str, Any]]:
    """Kernel-feasible plan meeting T: a coasting point moved until the kernel's time is in
    [T - tol, T] (:func:`_fit_coasting_point`), and if no coasting point can do it, a common
    scale of the target speeds as well (:func:`_fit_speed_scale`); then, optionally, a
    golden-section polish of that scale on E + lam (t - T) (:func:`_polish_speed_scale`)."""
    info: dict[str, Any] = {}
    e, knob = _fit_coasting_point(kern, plan, T, tol, v_cap)
    info["time_knob_command"] = knob
    f_star = 1.0
    if e is None:
        e, f_star = _fit_speed_scale(kern, plan, T, tol, v_cap, knob)
        info["speed_scale_for_time"] = f_star
    if polish and e is not None and math.isfinite(e.time_s):
        e, polish_info = _polish_speed_scale(kern, plan, e, f_star, T, lam, tol=tol, v_cap=v_cap, knob=knob,
                                             polish_range=polish_range, polish_iterations=polish_iterations)
        info.update(polish_info)
        if local:
            e, local_info = _local_search(kern, e, T, tol, v_cap, knob, lam)
            info.update(local_info)
        e, moved = _earliest_on_time(kern, e, T, knob, tol)
        info["coast_moved_earlier_m"] = moved
    return e, info


LOCAL_STEPS = (0.04, 0.02, 0.01, 0.005)   # relative steps of the local search (speeds; positions x L / 2)
LOCAL_MAX_RUNS = 160                        # kernel runs the local search may use on a ...
LOCAL_BUDGET_S = 1800.0                     # ... section of this running time [s] (more on shorter ones)
LOCAL_COMMANDS = 8                          # ... and of up to this many commands (more runs on longer plans)
ALT_KNOBS = 8                               # coasting points considered as the fallback time knob


def _local_search(kern: _Kernel, e: _Eval, T: float, tol: float, v_cap: float,
                  knob: int | None, lam: float) -> tuple[_Eval, dict[str, Any]]:
    """Coordinate search in the kernel on the polished plan: each power command's target
    speed and each command's position (but the first and the time knob) in turn, up and down
    by a step (4 % of the speed / 2 % of the length, halved three times), the knob re-fitted
    into [T - tol, T] each time; a move is kept if the kernel's energy falls. The common speed
    scale of the polish moves all targets together, and one coasting point meets T: where the
    DP's path is a few per cent off (the grid), the plan's other switch points stayed where the
    DP put them (generated seed 1003, level track at 1.03 x the flat-out time: the default
    grid's plan 16.37 kWh, the grid twice as fine 16.20 with the first target 0.6 m/s lower
    and the hold at the restriction 300 m shorter). A move is first run once as it is and
    screened by E + price (t - T); only a move that scores better at the kernel's own price at
    the knob (its energy against its time, the knob moved by 0.5 % of the length either way)
    or at the DP's lambda is re-fitted to T (which saves most of the kernel runs), a drop
    always (by any coasting point if the knob and the fallback cannot); where the knob cannot
    re-fit a move, a fallback coasting point may. The run budget
    grows on sections shorter than LOCAL_BUDGET_S of running time and on plans of more than
    LOCAL_COMMANDS commands; a pass goes on after a drop (not from the first command again);
    the knob's own position is moved too, another coasting point re-fitting the time.
    Returns the best run and its figures."""
    tol_p = min(tol, POLISH_TIME_TOL_S)
    L = kern.path.length_m
    best = e
    # the run budget in simulated time: LOCAL_MAX_RUNS runs of a 30 min section (the 50 km
    # benchmark's, the costliest case), more runs on shorter ones (a run costs about its
    # running time), at most 4 x (generated seed 1092, 2.8 km: the search still improving
    # when 160 runs ran out, 0.216 kWh; with 640 runs 0.054)
    # and a pass costs in proportion to the plan's commands: more on a plan of more than
    # LOCAL_COMMANDS (generated seed 1167, rec 1, 4.8 km: a braking ramp down 29 permille as
    # 22 commands; the 640 runs ended in the first pass at the 10th command, the gain in the
    # last hold and coast not reached: -19.81 kWh, the 2x grid -20.42; with 2.75 x the runs
    # both reach one 5-command plan, -20.88)
    max_runs = int(min(4 * LOCAL_MAX_RUNS, max(LOCAL_MAX_RUNS, LOCAL_MAX_RUNS * LOCAL_BUDGET_S / T))
                   * max(1.0, len(e.plan.commands) / LOCAL_COMMANDS))
    runs0 = kern.calls
    moves = drops = 0
    if knob is None or knob >= len(e.plan.commands):
        return e, {"local_search_moves": 0, "local_search_runs": 0}

    def price(plan: DrivingPlan, k: int) -> tuple[float | None, float]:
        # the price of time at knob k in the kernel (what the re-fit trades) [J/s] and its
        # authority over the time [s]: the knob moved by +-0.5 % of the length; the price is
        # None where the two runs' times are within 0.05 s. Whichever of the two is faster:
        # down a grade a hold before a coast is slower than the coast, so coasting earlier is
        # faster (generated seed 1085: the two runs at equal energy, price 0; taken as "later
        # is faster" it was degenerate, the DP's 1.2 MJ/s screened out every move that trades
        # time for energy and the search moved nothing in 162 runs: 19.58 kWh, 2.4 % dearer
        # than the 2x grid; priced at 0, 19.24)
        kc = plan.commands[k]
        ends = []
        for dx in (-0.005 * L, 0.005 * L):
            cm = list(plan.commands)
            lo_k = cm[k - 1].start_m + 0.1 if k > 0 else 0.0
            hi_k = cm[k + 1].start_m - 0.1 if k + 1 < len(cm) else L
            cm[k] = replace(kc, start_m=min(max(kc.start_m + dx, lo_k), hi_k))
            ends.append(kern(replace(plan, commands=tuple(cm))))
        fast_k, slow_k = sorted(ends, key=lambda x: x.time_s)
        dt_k = slow_k.time_s - fast_k.time_s
        if not math.isfinite(dt_k):
            return None, 0.0
        if dt_k > 0.05 and math.isfinite(fast_k.energy_j - slow_k.energy_j):
            return max((fast_k.energy_j - slow_k.energy_j) / dt_k, 0.0), dt_k
        return None, dt_k
    lam_dp = lam
    lam_k, _ = price(e.plan, knob)
    lam = lam_dp if lam_k is None else lam_k
    # a fallback time knob: the coasting point (of the last ALT_KNOBS but the knob) with the
    # most authority over the time. The knob can lose its reach (generated seed 1033: the
    # first coast sits where the time is least, coasting earlier or later is slower, so no
    # move that makes the run slower could be re-fitted and the search moved nothing in 171
    # runs, -9.23 kWh against -9.99 on the 2x grid; with the coast before the climb as the
    # fallback, -9.93); a trial the knob cannot fit is fitted by it, which then becomes the knob
    auth = [(price(e.plan, k)[1], k) for k in _coast_knobs(e.plan)[-ALT_KNOBS:] if k != knob]
    auth = [a for a in auth if a[0] > 0.05]
    alt = max(auth)[1] if auth else None

    def trial(cmds: list[PlanCommand], knob: int, tie: bool = False, alt: int | None = None,
              own: bool = False):
        # tie: a move that simplifies the plan (a command dropped) is kept at equal energy
        plan = replace(best.plan, commands=tuple(cmds))
        r1 = kern(plan)
        margin = (-1.0 if tie else 1.0) * 1e-6 * max(abs(best.energy_j), 1.0)
        # the screen: better by E + price x (t - T) at the kernel's price or at the DP's (the
        # linear price only guesses what the re-fit will cost; with the kernel's alone generated
        # seed 1161 took the first move down, not up, and ended 11.7 % from the 2x grid). A drop
        # is always re-fitted: it can change the time by more than a linear price covers
        # (generated seed 1112: the second power run and its coast, dropped and re-fitted,
        # 6.04 -> 5.96 kWh, the 2x grid's 5.96)
        if not math.isfinite(r1.time_s):
            return None, knob
        if not (tie or any(r1.energy_j + p_ * (r1.time_s - T) < best.energy_j + p_ * (best.time_s - T) - margin
                           for p_ in (lam, lam_dp))):
            return None, knob
        ks = [knob, alt] if not own else [alt]
        if tie or own:
            # a drop changes the plan's structure: where neither the knob nor the fallback can
            # absorb its time, any other coasting point (latest first) may (generated seed
            # 1198: the drops that reach the 2x grid's plan, 1.834 -> 1.765 kWh, fine 1.762)
            # own: the knob itself moved, its time absorbed by another coasting point
            ks += [k for k in reversed(_coast_knobs(plan)) if k not in ks and not (own and k == knob)]
        for k in ks:
            if k is None or k >= len(cmds) or cmds[k].mode != "coast":
                continue
            r = _fit_coast_at_scale(kern, plan, 1.0, T, tol_p, v_cap, k, cmds[k].start_m, 0.005 * L)
            if r is not None and r.time_s <= T + 1e-9:
                return r, k
        return None, knob
    for step in LOCAL_STEPS:
        improved = True
        while improved and kern.calls - runs0 < max_runs:
            improved = False
            i = 0
            while i < len(best.plan.commands):
                n = len(best.plan.commands)
                c = best.plan.commands[i]
                tries = []
                if c.mode == "power":
                    tries += [("v", c.speed_m_per_s * (1.0 + sg * step)) for sg in (1, -1)]
                    if i + 1 < n and i + 1 != knob and best.plan.commands[i + 1].mode == "coast":
                        # a burst of power and the coast after it together (the burst's
                        # length goes with the square of its speed): a short start down a
                        # grade (generated seed 1092: 2.4 m/s held for 17.5 m cost 0.45 kWh,
                        # the GA's 0.5 s of power and a roll 0.045 kWh)
                        tries += [("vx", 1.0 + sg * 8.0 * step) for sg in (-1, 1)]
                if 0 < i != knob:
                    # by a share of the length, and (a short first burst of power, a short hold)
                    # by a share of the gap to the command before: 32 % down to 4 %
                    gap = c.start_m - best.plan.commands[i - 1].start_m
                    tries += [("x", c.start_m + sg * 0.5 * step * L) for sg in (1, -1)]
                    if 8.0 * step * gap < 0.5 * step * L:
                        tries += [("x", c.start_m + sg * 8.0 * step * gap) for sg in (-1, 1)]
                    # the command dropped (the one before it goes on): the DP's path on one
                    # grid may have a command the other's has not, which no move of speeds
                    # and points removes (generated seed 1161, rec 1, down a -20 permille
                    # hill: the default grid powered to 17.7 m/s, held from 339 m and coasted
                    # from 952 m, -19.9 kWh; the grid twice as fine powered to 19.8 m/s and
                    # coasted from 110 m, -23.1 kWh; the hold command blocked the rise). A
                    # drop is kept at equal energy too (a hold at the speed powered to changes
                    # nothing, but blocks a higher first target)
                    tries.insert(0, ("drop", None))
                if i == knob and i > 0:
                    # the knob's own position is an energy coordinate too (generated seed 1167:
                    # the coast after the DP's hold down 29 permille was the knob; coasting
                    # earlier, the first coast re-fitting the time, -20.48 -> -20.76 kWh)
                    tries += [("xk", c.start_m + sg * 0.5 * step * L) for sg in (1, -1)]
                if i == knob and any(cm.mode == "coast" for cm in best.plan.commands[1:i]):
                    # the time knob dropped too, the coasting point before it the new knob
                    # (seed 1198, rec 0.5: the last coast before a -34 permille descent to
                    # the stop dropped, the power command's hold to the stop 20 % cheaper)
                    tries.insert(0, ("drop", None))
                for kind, val in tries:
                    k_new, a_new = knob, alt
                    cmds = list(best.plan.commands)
                    if kind == "vx":
                        nxt = cmds[i + 1]
                        x_new = cmds[i].start_m + (nxt.start_m - cmds[i].start_m) * val * val
                        hi = (cmds[i + 2].start_m - 1.0) if i + 2 < n else L - 1.0
                        if not (0.5 < c.speed_m_per_s * val <= v_cap + 1e-9 and cmds[i].start_m + 0.1 < x_new <= hi):
                            continue
                        cmds[i] = PlanCommand(c.start_m, "power", c.speed_m_per_s * val)
                        cmds[i + 1] = replace(nxt, start_m=x_new)
                    elif kind == "v":
                        if not 0.5 < val <= v_cap + 1e-9 or abs(val - c.speed_m_per_s) < 1e-6:
                            continue
                        cmds[i] = PlanCommand(c.start_m, "power", min(val, v_cap))
                    elif kind == "drop":
                        del cmds[i]
                        k_new = (knob - 1 if i < knob else knob if i > knob else
                                 max(j for j in range(1, i) if cmds[j].mode == "coast"))
                        a_new = (None if alt is None or alt == i else alt - 1 if i < alt else alt)
                    else:
                        lo = cmds[i - 1].start_m + 1.0
                        hi = (cmds[i + 1].start_m - 1.0) if i + 1 < n else L - 1.0
                        if not lo <= val <= hi:
                            continue
                        cmds[i] = replace(c, start_m=val)
                    r, k_used = trial(cmds, k_new, tie=kind == "drop", alt=a_new if a_new != k_new else None,
                                      own=kind == "xk")
                    if r is not None and r.energy_j < best.energy_j - (-1.0 if kind == "drop" else 1.0) * 1e-6 * max(abs(best.energy_j), 1.0):
                        best, improved = r, True
                        if k_used == k_new:
                            knob, alt = k_new, a_new
                        else:             # the fallback knob fitted it: it is the knob now
                            knob, alt = k_used, k_new
                            lam_k, _ = price(best.plan, knob)
                            lam = lam_dp if lam_k is None else lam_k
                        drops += kind == "drop"
                        moves += 1
                        break
                if kern.calls - runs0 >= max_runs:
                    break
                # a command dropped: the pass goes on at the command that followed it (restarted
                # from the first command, the budget went on the plan's head again and again)
                i += len(best.plan.commands) == n
    return best, {"local_search_moves": moves, "local_search_runs": kern.calls - runs0,
                  "local_search_dropped_commands": drops, "time_knob_command": knob,
                  "local_search_gain_kwh": (e.energy_j - best.energy_j) / J_PER_KWH}


def _earliest_on_time(kern: _Kernel, e: _Eval, T: float, knob: int | None, tol_s: float = DEFAULT_TIME_TOL_S,
                      tol_m: float = 0.05) -> tuple[_Eval, float]:
    """The kernel's time is flat in the coasting point between ticks, so a fitted point lies
    somewhere in a window of points with the same time; the earliest of them coasts longest,
    costs no more (kept only if the energy does not rise) and leaves the most margin at another
    tick (a plan fitted at 0.5 s and run at 1 s came out 0.23 % above the coasting plan fitted
    at 1 s). Move the knob's coasting point back to the earliest position still on time (to
    ``tol_m``), the running time kept in the fit's window [T - tol_s, T]: down a grade with a
    speed limit, coasting from anywhere before a point runs at the limit and costs the same, and
    the earliest such point arrived early (generated seeds 1085: 1.44 s under T, and 1097: 29 s,
    "not converged"). Returns the run and how far the point moved [m]."""
    cmds = e.plan.commands
    if knob is None or knob >= len(cmds) or cmds[knob].mode != "coast":
        return e, 0.0
    x0 = cmds[knob].start_m
    floor = cmds[knob - 1].start_m if knob > 0 else 0.0

    def at(x: float) -> _Eval:
        c = list(cmds)
        c[knob] = PlanCommand(x, "coast")
        return kern(replace(e.plan, commands=tuple(c)))
    good, step, bad = x0, 0.5, None
    while bad is None and step < 400.0:
        x = max(floor, x0 - step)
        r = at(x)
        if T - tol_s <= r.time_s <= T and r.energy_j <= e.energy_j + 1e-6:
            good = x
        else:
            bad = x
        if x <= floor:
            break
        step *= 2.0
    if bad is not None:
        while good - bad > tol_m:
            mid = 0.5 * (good + bad)
            r = at(mid)
            if T - tol_s <= r.time_s <= T and r.energy_j <= e.energy_j + 1e-6:
                good = mid
            else:
                bad = mid
    best = at(good) if good != x0 else e
    return (best, x0 - good) if best.energy_j <= e.energy_j else (e, 0.0)


def _fit_coasting_point(kern: _Kernel, plan: DrivingPlan, T: float, tol: float,
                        v_cap: float) -> tuple[_Eval | None, int | None]:
    """The time knob: the last coasting command if moving it can reach T, else an earlier one
    (latest first). Returns the fitted run (None if none can) and the knob's command index."""
    knob = _last_coast(plan)
    coasts = _coast_knobs(plan)
    for k in reversed(coasts):
        e = _fit_coast_at_scale(kern, plan, 1.0, T, tol, v_cap, k)
        if e is not None:
            return e, k
    return None, knob


def _fit_speed_scale(kern: _Kernel, plan: DrivingPlan, T: float, tol: float, v_cap: float,
                     knob: int | None) -> tuple[_Eval, float]:
    """Too slow (or too fast) whatever the coasting point: scale the target speeds by f.

    Brent's method (scipy.optimize.brentq) on t(f) - T, t(f) the kernel's time of the scaled
    plan without its last coast (the fastest it can be), from [1, 1.6] if the plan is too slow
    or [0.6, 1] if too fast, to 1e-4 in f; at each scale tried inside the bracket the coasting
    point is fitted first, and the first that fits ends the search. If none fits: the smallest
    scale found on time (or the largest tried if none is). Returns the run and f."""
    L = kern.path.length_m
    times: dict[float, float] = {}

    def t_full(f: float) -> float:
        times[f] = kern(_scaled(plan, f, L, v_cap)).time_s
        return times[f]
    flo, fhi = (1.0, 1.6) if t_full(1.0) > T else (0.6, 1.0)

    def h(f: float) -> float:
        if flo < f < fhi:
            em = _fit_coast_at_scale(kern, plan, f, T, tol, v_cap, knob)
            if em is not None:
                raise _Found((em, f))
        return t_full(f) - T
    if (h(flo) > 0) != (h(fhi) > 0):
        hit = _brentq_or_found(h, flo, fhi, xtol=1e-4, maxiter=40)
        if hit is not None:
            return hit
    on_time = [f for f, t in times.items() if t <= T]
    f_star = min(on_time) if on_time else max(times)
    return kern(_scaled(plan, f_star, L, v_cap)), f_star


def _polish_speed_scale(kern: _Kernel, plan: DrivingPlan, e: _Eval, f_star: float, T: float, lam: float, *,
                        tol: float, v_cap: float, knob: int | None, polish_range: float,
                        polish_iterations: int) -> tuple[_Eval, dict[str, Any]]:
    """Golden-section search of the target-speed scale on E + lam (t - T), each candidate's
    coasting point fitted into a tight window (so energies compare at almost the same running
    time; the residual is weighed with the DP's lambda). The bracket f_star (1 -+ polish_range)
    moves up to twice when the minimum lies at its edge; the plateau where no target speed binds
    is tried as well. Returns the best run and the polish's figures."""
    tol_p = min(tol, POLISH_TIME_TOL_S)
    memo: dict[float, tuple[float, _Eval | None]] = {}

    def mobj(f: float) -> tuple[float, _Eval | None]:
        key = round(f, 9)
        if key not in memo:
            # warm start: the coasting point fitted at the nearest scale tried so far
            near = min(((abs(k - f), ev_k) for k, (_, ev_k) in memo.items() if ev_k is not None),
                       key=lambda p: p[0], default=None)
            x_start = step_m = None
            if near is not None and knob is not None and knob < len(near[1].plan.commands):
                x_start, step_m = near[1].plan.commands[knob].start_m, 0.005 * kern.path.length_m
            r = _fit_coast_at_scale(kern, plan, f, T, tol_p, v_cap, knob, x_start, step_m)
            memo[key] = (math.inf, None) if r is None else (r.energy_j + lam * (r.time_s - T), r)
        return memo[key]
    e_tight = _fit_coast_at_scale(kern, e.plan, 1.0, T, tol_p, v_cap, knob) if e.plan.commands else None
    if e_tight is not None:
        e = e_tight
    f0, r0 = e.energy_j + lam * (e.time_s - T), e
    centre = f_star
    for _expand in range(3):
        lo_edge, hi_edge = centre * (1.0 - polish_range), centre * (1.0 + polish_range)
        fbest, candidates = _golden_section(mobj, lo_edge, hi_edge, polish_iterations)
        for fv, rv in candidates:
            if rv is not None and fv < f0 - 1e-6:
                f0, r0 = fv, rv
        if fbest - lo_edge < 0.1 * polish_range * centre:
            centre = lo_edge               # the minimum may lie further down: move the bracket
        elif hi_edge - fbest < 0.1 * polish_range * centre:
            centre = hi_edge
        else:
            break
    # the plateau where no target speed binds (power all the way to the coasting point)
    vmax_cmd = max((c.speed_m_per_s for c in plan.commands if c.mode == "power"), default=0.0)
    if vmax_cmd > 0:
        fv, rv = mobj(v_cap / vmax_cmd)
        if rv is not None and fv < f0 - 1e-6:
            f0, r0 = fv, rv
    info = {"polish_evaluations": len(memo),
            "polish_gain_kwh": (e.energy_j - r0.energy_j) / J_PER_KWH,
            "polish_speed_scale": next((c.speed_m_per_s / p.speed_m_per_s for c, p in
                                        zip(r0.plan.commands, plan.commands) if c.mode == "power"
                                        and p.speed_m_per_s > 0), 1.0)}
    return r0, info


def _golden_section(fn, a: float, b: float, iterations: int):
    """Golden-section search for a minimum of fn(x) -> (value, payload) on [a, b]: returns the
    better of the two final interior points and both final (value, payload) pairs."""
    g = (math.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, rc = fn(c)
    fd, rd = fn(d)
    for _ in range(iterations):
        if fc <= fd:
            b, d, fd, rd = d, c, fc, rc
            c = b - g * (b - a)
            fc, rc = fn(c)
        else:
            a, c, fc, rc = c, d, fd, rd
            d = a + g * (b - a)
            fd, rd = fn(d)
    return (c if fc <= fd else d), [(fc, rc), (fd, rd)]


@dataclass
class OptimisedProfile:
    """Result of :func:`optimise_profile`: the kernel's run of the exported plan and the
    optimiser's own figures."""

    result: ProfileResult
    plan: DrivingPlan
    method: str
    receptivity: float
    running_time_target_s: float
    net_energy_j: float                  # traction - receptivity x regenerated (kernel) [J]
    info: dict[str, Any]
    # "ok"; "infeasible" (T shorter than flat-out: the flat-out run is the best found);
    # "late" (the kernel's run misses T); "not_converged" (early by more than MISS_TOL_S
    # although more time would save energy). Anything but "ok" is not a result.
    status: str = "ok"
    problem: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def running_time_s(self) -> float:
        return self.result.running_time_s

    @property
    def net_energy_kwh(self) -> float:
        return self.net_energy_j / J_PER_KWH

    def extra(self) -> dict[str, Any]:
        """Fields added to summary.json."""
        return {"method": self.method, "receptivity": self.receptivity, "status": self.status,
                "problem": self.problem, "time_tolerance_s": MISS_TOL_S,
                "running_time_target_s": self.running_time_target_s,
                "useful_regenerated_energy_kwh": self.receptivity * self.result.run.totals.regen_elec_j / J_PER_KWH,
                "optimised_net_traction_energy_kwh": self.net_energy_kwh,
                "optimiser": self.info}


def net_energy_j(res: ProfileResult, receptivity: float) -> float:
    t = res.run.totals
    return t.traction_elec_j - receptivity * t.regen_elec_j


def optimise_dp(tp: TrainParams, path: Path, running_time_s: float, receptivity: float = 0.0, *,
                resolution: Resolution = Resolution(), dt_s: float = DEFAULT_DT_S,
                time_tol_s: float = DEFAULT_TIME_TOL_S, polish: bool = True,
                braking: str = "auto") -> OptimisedProfile:
    """Minimum net-energy profile that arrives within ``running_time_s`` (see module doc).

    ``braking``: the kernel braking law of the plan, ``"service"`` (the comfort rate, blended),
    ``"electric"`` (the electric brake alone at its limits) or ``"auto"`` (the default): the DP
    is solved for each law the train can use (electric only with regeneration and a receptivity
    above 0) and the plan whose kernel run costs least is kept. On a section shorter than
    :data:`SHORT_SECTION_M` the optimiser also runs with shorter stages and the cheaper on-time
    result is kept (:func:`short_section_grids`; ``info["grids"]``)."""
    t0 = _time.perf_counter()
    grids = short_section_grids(resolution, path.length_m)
    best = _optimise_dp_grid(tp, path, running_time_s, receptivity, resolution=grids[0], dt_s=dt_s,
                             time_tol_s=time_tol_s, polish=polish, braking=braking)
    if len(grids) == 1 or best.info.get("flat_out"):
        return best
    runs = [best]
    for g in grids[1:]:
        try:
            o = _optimise_dp_grid(tp, path, running_time_s, receptivity, resolution=g, dt_s=dt_s,
                                  time_tol_s=time_tol_s, polish=polish, braking=braking)
        except InputError:               # (the shorter stages' arrays over the memory limit)
            continue
        runs.append(o)
        if o.ok and (not best.ok or o.net_energy_j < best.net_energy_j - 1e-9 * max(abs(best.net_energy_j), 1.0)):
            best = o
    best.info["grids"] = [{"step_m": o.info["resolution"]["step_m"], "status": o.status,
                           "net_energy_kwh": o.net_energy_kwh, "kept": o is best} for o in runs]
    best.info["kernel_runs_all_grids"] = sum(o.info.get("kernel_runs", 0) for o in runs)
    best.info["solve_time_s"] = _time.perf_counter() - t0
    return best


def _optimise_dp_grid(tp: TrainParams, path: Path, running_time_s: float, receptivity: float, *,
                      resolution: Resolution, dt_s: float, time_tol_s: float, polish: bool,
                      braking: str) -> OptimisedProfile:
    """:func:`optimise_dp` on one grid."""
    if not 0.0 <= receptivity <= 1.0:
        raise ValueError("receptivity must be in [0, 1]")
    if braking not in ("auto", SERVICE, ELECTRIC):
        raise ValueError("braking must be 'auto', 'service' or 'electric'")
    t_start = _time.perf_counter()
    regen = receptivity > 0 and tp.regen_max_power_w > 0
    fast = flat_out_run(tp, path, regen=regen, dt_s=dt_s, record=False)   # (compiled; recorded if returned)
    if running_time_s <= fast.running_time_s + 1e-9:
        fast = flat_out_run(tp, path, regen=regen, dt_s=dt_s, record=True)
        fast.note = (f"running time {running_time_s:.1f} s is shorter than the flat-out time "
                     f"{fast.running_time_s:.1f} s: flat-out profile")
        fast.plan = replace(fast.plan, label="flat-out (T too short)")
        info = {"flat_out": True, "flat_out_time_s": fast.running_time_s,
                "resolution": resolution.describe(), "solve_time_s": _time.perf_counter() - t_start}
        opt = OptimisedProfile(fast, fast.plan, "dp", receptivity, running_time_s,
                               net_energy_j(fast, receptivity), info)
        return check_running_time(opt)
    laws = [SERVICE, ELECTRIC] if braking == "auto" else [braking]
    if not (regen and receptivity > 0):
        laws = [SERVICE]          # without a receiver braking gently only costs time
    v_cap = min(tp.max_speed_m_per_s, max(path.limit_m_per_s))
    # a plan slower than 3 T (or T + 10 min) is of no use: cut the kernel run there
    kern = _Kernel(tp, path, receptivity, dt_s, max_time_s=max(3.0 * running_time_s, running_time_s + 600.0))
    tried, hist, floor_times, build_s, lambda_search_s = [], [], [], 0.0, 0.0
    lam_guess = None
    for law in laws:
        prob = build_problem(tp, path, receptivity, resolution, braking=law)
        build_s += prob.build_s
        # the grid's figures (the problem itself is dropped before the next law's is built)
        grid = {"stages": prob.n_stages, "speed_levels": len(prob.v), "actual_step_m": float(prob.s[1] - prob.s[0]),
                "actual_dv_m_per_s": float(prob.v[1] - prob.v[0]), "stage_kinds": len(prob.kinds)}
        t_lam = _time.perf_counter()
        sol, hist_l, slow = solve_for_time(prob, running_time_s, lambda_guess=lam_guess)
        lam_guess = sol.lam if sol.time_s <= running_time_s else None
        # the DP optimum on the fast side of T and, when the lambda search left a gap of more
        # than GAP_S, also the one on the slow side (its structure may be the better one for T);
        # each is fitted to T in the kernel and the lower energy wins
        cands = [sol]
        if slow is not None and running_time_s - sol.time_s > GAP_S:
            cands.append(slow)
        lambda_search_s += _time.perf_counter() - t_lam
        del prob
        hist += [{**h, "braking": law} for h in hist_l]
        # the DP's least-energy path at the smallest lambda searched (T generous if under T)
        floor_times += [h["dp_time_s"] for h in hist_l if h["lambda_j_per_s"] <= LAMBDA_MIN_J_PER_S]
        for cand in cands:
            # the DP's short traction pulses in a coast are grid noise where a later coasting
            # point does the same cheaper (generated seed 1164), but on a steep up-grade to the
            # stop the plan may need them: there the coasting point alone cannot meet T (the
            # coast stalls, or a limit makes the time jump past T: seed 1124, 123.8 kWh
            # against 115.5 with the pulses), and the plan with them is fitted too
            # a powering run's staircase (hold, then power again) is the DP's path where it
            # holds long and then rises (seeds 1104, 1124), but a rise just before a coast
            # can be grid noise (level track: +0.9 m/s before the coast, 0.002 % dearer than
            # one target); both are fitted when they differ, the cheaper in the kernel kept
            seen: list[DrivingPlan] = []
            for keep, stair, follow in ((False, True, False), (False, False, False), (False, True, True),
                                        (True, True, False)):
                plan_c = plan_from_solution(cand, regen=regen, v_cap=v_cap, braking=law,
                                            dv_m_per_s=grid["actual_dv_m_per_s"], keep_pulses=keep,
                                            staircase=stair, follow_grade=follow,
                                            coast_accel=lambda x, v: _coast_accel(tp, path, x, v))
                if plan_c in seen:
                    continue
                if keep and seen and all(t[0] is False and "speed_scale_for_time" not in t[6]
                                         for t in tried[-len(seen):]):
                    break         # the pulses only where the coasting point alone did not fit
                seen.append(plan_c)
                ev_c, fit_c = fit_plan_to_time(kern, plan_c, running_time_s, cand.lam, tol=time_tol_s,
                                               polish=False, v_cap=v_cap)
                # not fitted: late, or early by more than MISS_TOL_S (a fit that found no
                # point in the window; ranked after every fitted one: generated seed 1092's
                # rolling start, 2.3 s early, "not converged", was kept as the cheapest)
                late = not (running_time_s - MISS_TOL_S <= ev_c.time_s <= running_time_s + 1e-9)
                fit_c["export"] = ("pulses" if keep else "following the grade" if follow
                                   else "staircase" if stair else "one target per run")
                tried.append((late, ev_c.energy_j, len(tried), cand, plan_c, ev_c, fit_c, law, grid))
    floor_time = min(floor_times, default=None)
    tried.sort(key=lambda x: x[:3])
    # near-ties (within TIE_REL, the kernel tick's noise) go to the plan with the fewest
    # commands: a staircase step just before the coast on level track was 0.05 % cheaper
    # before the polish and 0.002 % dearer after it than one target (the flat-track test)
    if not tried[0][0]:
        ties = [t for t in tried if not t[0] and t[1] - tried[0][1] <= TIE_REL * max(abs(tried[0][1]), 1.0)]
        pick = min(ties, key=lambda t: (len(t[4].commands), t[1]))
        tried.remove(pick)
        tried.insert(0, pick)
    _, _, _, sol, plan, ev, fit_info, law, grid = tried[0]
    if polish:
        # the polish (a common scale of the target speeds) can change the order: the best
        # candidate before it need not be the best after it (generated seed 1040 on the grid
        # twice as fine: following the grade 11.01 kWh before, 10.88 after, the staircase 11.33
        # before, 10.80 after). The POLISH_CANDIDATES cheapest on-time candidates are polished;
        # another than the first is taken only if it is cheaper by more than the tie margin
        best_p = None
        on_time = [t for t in tried if not t[0]][:POLISH_CANDIDATES] or tried[:1]
        on_time = on_time[:1] + [t for t in on_time[1:]
                                 if t[1] - on_time[0][1] <= POLISH_WITHIN * max(abs(on_time[0][1]), 1.0)]
        for rank, t in enumerate(on_time):
            ev_p, fit_p = fit_plan_to_time(kern, t[4], running_time_s, t[3].lam, tol=time_tol_s,
                                           polish=True, v_cap=v_cap, local=False)
            fit_p["export"] = t[6]["export"]
            if best_p is None or (ev_p.time_s <= running_time_s + 1e-9 and ev_p.energy_j < best_p[0].energy_j
                                  - TIE_REL * max(abs(best_p[0].energy_j), 1.0)):
                best_p = (ev_p, fit_p, t, rank)
        ev, fit_info, t, rank = best_p
        _, _, _, sol, plan, _, _, law, grid = t
        # then the local search on the chosen one (from its polished run)
        if ev.time_s <= running_time_s + 1e-9:
            ev, local_info = _local_search(kern, ev, running_time_s, time_tol_s, v_cap,
                                           fit_info.get("time_knob_command"), sol.lam)
            fit_info.update(local_info)
            ev, moved = _earliest_on_time(kern, ev, running_time_s, fit_info.get("time_knob_command"), time_tol_s)
            fit_info["coast_moved_earlier_m"] = fit_info.get("coast_moved_earlier_m", 0.0) + moved
        fit_info["polished_candidates"] = len(on_time)
        fit_info["polished_choice_rank"] = rank
    fit_info["dp_candidates"] = [{"braking": lw, "lambda_j_per_s": c.lam, "dp_time_s": c.time_s,
                                  "kernel_energy_kwh": e.energy_j / J_PER_KWH, "kernel_time_s": e.time_s}
                                 for _, _, _, c, _, e, _, lw, _ in sorted(tried, key=lambda x: x[2])]
    no_plan = not math.isfinite(ev.time_s)
    if no_plan:
        # no export of the DP's path arrives (every form stalls): the flat-out run is the best
        # found, and its status says it is not the answer (before, the recorded run of the
        # stalling plan raised "did not arrive" out of the optimiser)
        ev = _Eval(replace(fast.plan, label="flat-out (no optimised plan arrives)"), fast.running_time_s,
                   net_energy_j(fast, receptivity))
    res = run_profile(tp, path, ev.plan, dt_s, record=True)
    res.note = (f"DP optimum (lambda {sol.lam:.4g} J/s) exported as {len(ev.plan.commands)} commands "
                f"and re-simulated: {res.running_time_s:.1f} s for {running_time_s:.1f} s allowed")
    info = {
        "flat_out": False, "flat_out_time_s": fast.running_time_s, "braking": law,
        "resolution": {**resolution.describe(), **grid},
        "lambda_j_per_s": sol.lam, "lambda_iterations": len(hist), "lambda_history": hist,
        "dp_energy_kwh": sol.energy_j / J_PER_KWH, "dp_time_s": sol.time_s,
        "resimulated_energy_kwh": net_energy_j(res, receptivity) / J_PER_KWH,
        "resimulated_time_s": res.running_time_s,
        "dp_plan_commands": [c.__dict__ for c in plan.commands],
        "kernel_runs": kern.calls, "kernel_errors": sorted(set(kern.errors)), **fit_info,
        "build_time_s": build_s, "lambda_search_time_s": lambda_search_s,
        "solve_time_s": _time.perf_counter() - t_start,
    }
    info["energy_floor_time_s"] = floor_time
    opt = check_running_time(OptimisedProfile(res, ev.plan, "dp", receptivity, running_time_s,
                                              net_energy_j(res, receptivity), info))
    if no_plan:
        opt.status = "not_converged"
        opt.problem = "no export of the DP's optimum arrives in the kernel (each stalls): the flat-out run is the best found"
    return opt


def check_running_time(opt: OptimisedProfile) -> OptimisedProfile:
    """Set ``opt.status``: late by more than 1 us, or early by more than :data:`MISS_TOL_S`
    unless no more time would lower the energy (``info["energy_floor_time_s"]``, the time of
    the least-energy DP path, is under T), is not a result; a running time under the flat-out
    time is infeasible."""
    T, t = opt.running_time_target_s, opt.running_time_s
    flat = opt.info.get("flat_out_time_s")
    if opt.info.get("flat_out") and flat is not None and flat > T + 1e-6:
        opt.status = "infeasible"
        opt.problem = (f"the running time {T:.1f} s is shorter than the flat-out time {flat:.1f} s: "
                       "no plan can meet it")
    elif t > T + 1e-6:
        opt.status = "late"
        opt.problem = f"the optimised run takes {t:.2f} s, {t - T:.2f} s more than the {T:.1f} s allowed"
    elif t < T - MISS_TOL_S and not opt.info.get("flat_out"):
        floor = opt.info.get("energy_floor_time_s")
        if floor is None or floor > T:
            opt.status = "not_converged"
            opt.problem = (f"the optimised run takes {t:.2f} s, {T - t:.2f} s less than the {T:.1f} s "
                           f"allowed (tolerance {MISS_TOL_S} s): the optimiser did not converge to T")
        else:
            opt.info["early_note"] = (f"arrives {T - t:.1f} s early: the least-energy run takes "
                                      f"{floor:.1f} s, more time would not lower the energy")
    return opt
