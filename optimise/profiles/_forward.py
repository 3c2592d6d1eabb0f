"""The DP's forward pass (one call per lambda), compiled with numba: the path rebuilt from
standstill stage by stage at the exact speed the train has (see
:func:`optimise.profiles.dp.solve_fixed_lambda` and docs/optimiser.md, step 4).

On a grid level the move is read from the stage kind's precomputed rows; between levels
(after an off-grid decision) the moves from that exact speed are costed here with the force
laws of :mod:`netsim.physics` in their scalar form: the cores (``resistance_core``,
``grade_force_core``, ``tractive_core``, ``comfort_core``, ``braking_core``,
``electric_brake_core``) compiled as they are (the TPS kernel's
``njit(physics.resistance_core)`` ..., imported from :mod:`netsim._tps_kernel`), so the kernel,
the DP's transition arrays and this pass evaluate one physics source. This module is the only
form of the scalar moves: with numba missing or ``NETSIM_NO_NUMBA=1`` the same
functions run as plain Python (slowly).

The train is a float vector (layout ``T_*``, :func:`train_vector`), a stage kind is
(h, sin(grade), curvature, limit) (``KP_*``), the braking law 0 service / 1 electric.
"""

from __future__ import annotations

import math
import os

import numpy as np

from netsim import physics
from netsim.physics import CURVATURE_N_PER_KG_DEG

if os.environ.get("NETSIM_NO_NUMBA", "") not in ("", "0"):
    def njit(*args, **kwargs):            # the plain-Python reference
        if args and callable(args[0]):
            return args[0]
        return lambda f: f
else:
    try:
        from numba import njit
    except ImportError:                   # pragma: no cover - numba is a dependency
        def njit(*args, **kwargs):
            if args and callable(args[0]):
                return args[0]
            return lambda f: f

if getattr(njit, "__module__", "").startswith("numba"):
    # the kernel's compiled cores (njit(physics.resistance_core) ...): one compiled copy
    from netsim._tps_kernel import (_braking_core, _comfort_core, _electric_brake_core, _grade_force_core,
                                    _resistance_core, _tractive_core)
else:                                     # plain Python: the physics functions themselves
    from netsim.physics import braking_core as _braking_core
    from netsim.physics import comfort_core as _comfort_core
    from netsim.physics import electric_brake_core as _electric_brake_core
    from netsim.physics import grade_force_core as _grade_force_core
    from netsim.physics import resistance_core as _resistance_core
    from netsim.physics import tractive_core as _tractive_core

# train vector
(T_M, T_RHO, T_MEFF, T_AMAX, T_BMAX, T_ETA, T_P, T_MUMIN, T_MU0, T_MUK, T_FMAX, T_DA, T_DB, T_DC,
 T_WIND, T_CURV, T_RETA, T_RP, T_RF, T_RVMIN, T_BLEND, T_REC, T_REGEN, T_BMF, T_LAW, T_DROP) = range(26)
NT = 26
KP_H, KP_SIN, KP_CURV, KP_VLIM = range(4)
LAW_SERVICE, LAW_ELECTRIC = 0, 1
# regime codes of the path's stages (dp._regime's names, "coast" for the off-grid coast)
REGIMES = ("power", "hold", "brake", "brake_hold", "coast")
OFFGRID_REGIME = (4, 0, 2)     # the off-grid decisions coast, full traction, brake


def train_vector(tp, rec: float, regen: bool, brake_min_fraction: float, law: str,
                 max_traction_drop: float = math.inf) -> np.ndarray:
    """The train's and the problem's scalars as the float vector of this module
    (``max_traction_drop``: the most speed a move under traction may lose [m/s], dp._pair_costs)."""
    t = np.zeros(NT)
    t[T_M], t[T_RHO], t[T_MEFF] = tp.mass_kg, tp.rotating_mass_factor, tp.effective_mass_kg
    t[T_AMAX], t[T_BMAX] = tp.max_accel_m_per_s2, tp.max_decel_m_per_s2
    t[T_ETA], t[T_P], t[T_FMAX] = tp.traction_efficiency, tp.max_power_w, tp.max_tractive_force_n
    t[T_MUMIN], t[T_MU0], t[T_MUK] = tp.mu_min, tp.mu0, tp.mu_slope
    t[T_DA], t[T_DB], t[T_DC], t[T_WIND] = tp.davis_a_n, tp.davis_b, tp.davis_c, tp.wind_along_m_per_s
    t[T_CURV] = CURVATURE_N_PER_KG_DEG * tp.mass_kg
    t[T_RETA], t[T_RP], t[T_RF] = tp.regen_efficiency, tp.regen_max_power_w, tp.regen_max_force_n
    t[T_RVMIN], t[T_BLEND] = tp.regen_min_speed_m_per_s, float(tp.blended_braking)
    t[T_REC], t[T_REGEN], t[T_BMF] = rec, float(regen), brake_min_fraction
    t[T_LAW] = LAW_ELECTRIC if law == physics.ELECTRIC else LAW_SERVICE
    t[T_DROP] = max_traction_drop
    return t


def force_curve_arrays(tp) -> tuple[np.ndarray, np.ndarray]:
    """The speed-force curve as (speeds, forces); empty arrays without one."""
    if tp.force_curve is None:
        return np.zeros(0), np.zeros(0)
    return (np.array([q[0] for q in tp.force_curve], dtype=float),
            np.array([q[1] for q in tp.force_curve], dtype=float))


@njit(cache=True)
def _resistance(t, v, curv):
    return _resistance_core(t[T_DA], t[T_DB], t[T_DC], t[T_WIND], t[T_CURV], v, curv)


@njit(cache=True)
def _max_tractive(t, fc_v, fc_f, v, grade):
    """physics.max_tractive_force_n."""
    f = _tractive_core(t[T_ETA], t[T_P], t[T_MUMIN], t[T_MU0], t[T_MUK], t[T_M], t[T_FMAX], v, grade)
    if fc_v.shape[0] > 0:
        f = min(f, float(np.interp(v, fc_v, fc_f)))
    return f


@njit(cache=True)
def _electric(t, v, f_brake):
    """physics.electric_brake_force_n (the vehicle's own power limit)."""
    return _electric_brake_core(t[T_REGEN] != 0.0, t[T_RP], t[T_RP], t[T_RF], t[T_RVMIN], t[T_RETA],
                                t[T_BLEND] != 0.0, v, f_brake)


@njit(cache=True)
def _brake_rate(t, v, grade, passive):
    """physics.braking_deceleration_m_per_s2 of the problem's law [m/s^2]; the electric
    brake's capacity is electric_brake_core for an unbounded demand."""
    meff = t[T_M] * t[T_RHO]
    need = meff * t[T_BMAX] - passive
    if need <= 0:
        return passive / meff
    f = min(need, _braking_core(t[T_MUMIN], t[T_MU0], t[T_MUK], t[T_M], v, grade))
    if t[T_LAW] == LAW_ELECTRIC and t[T_REGEN] != 0.0 and t[T_RP] > 0 and v >= t[T_RVMIN]:
        f = min(f, _electric_brake_core(True, t[T_RP], t[T_RP], t[T_RF], t[T_RVMIN], t[T_RETA], True, v,
                                        math.inf))
    return (f + passive) / meff


@njit(cache=True)
def _into_stop_ok(t, vi, h, grade, passive):
    """dp._into_stop_ok for one speed: the electric stopping curve from vi fits into h (midpoint
    rule in 16 points, summed in numpy's pairwise order); always under the service law."""
    if t[T_LAW] != LAW_ELECTRIC:
        return True
    acc = np.zeros(8)
    for k in range(16):
        u = vi * ((k + 0.5) / 16.0)
        acc[k % 8] += u / max(_brake_rate(t, u, grade, passive), 1e-9)
    tot = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
    return tot * vi / 16.0 <= h * (1.0 + 1e-6)


@njit(cache=True)
def _near_law_rate(t, decel, vm, grade, passive):
    """dp._near_law_rate for one move."""
    if t[T_LAW] != LAW_ELECTRIC:
        return decel >= t[T_BMF] * t[T_BMAX]
    rate = _brake_rate(t, vm, grade, passive)
    return decel >= t[T_BMF] * rate and decel <= rate * (1.0 + 1e-9)


@njit(cache=True)
def pair_cost(t, fc_v, fc_f, kp, vi, vj):
    """The constant-acceleration move vi -> vj over a stage of kind ``kp`` (the scalar form
    of dp._pair_costs): (energy [J], time [s], wheel force [N]), inf energy and time if
    infeasible."""
    h, sin_g, curv, v_lim = kp[KP_H], kp[KP_SIN], kp[KP_CURV], kp[KP_VLIM]
    meff = t[T_MEFF]
    a = (vj * vj - vi * vi) / (2.0 * h)
    vm = math.sqrt(0.5 * (vi * vi + vj * vj))
    grade = sin_g / math.sqrt(1.0 - sin_g * sin_g)
    force = meff * a + _resistance(t, vm, curv) + _grade_force_core(t[T_M], grade)
    inf = math.inf
    if vi + vj <= 0 or vi > v_lim + 1e-9 or vj > v_lim + 1e-9:
        return inf, inf, force
    tt = 2.0 * h / (vi + vj)
    if force > 0:
        if a > t[T_AMAX] + 1e-9 or force > _max_tractive(t, fc_v, fc_f, vm, grade) + 1e-6 or (
                t[T_BMF] > 0 and vj < vi - t[T_DROP] - 1e-9):
            return inf, inf, force
        return force * h / t[T_ETA], tt, force
    if -a > t[T_BMAX] + 1e-9 and force < 0:
        return inf, inf, force
    if t[T_BMF] > 0 and vj < vi - 1e-9 and not (
            _near_law_rate(t, -a, vm, grade, force - meff * a)
            or (vj <= 1e-9 and _into_stop_ok(t, vi, h, grade, force - meff * a))):
        return inf, inf, force
    fb = -force
    if fb > _braking_core(t[T_MUMIN], t[T_MU0], t[T_MUK], t[T_M], vm, grade) + 1e-6:
        return inf, inf, force
    return -t[T_REC] * t[T_RETA] * _electric(t, vm, fb) * h, tt, force


@njit(cache=True)
def _accel2(t, fc_v, fc_f, mode, vv, curv, grade, fg):
    """d(v^2)/ds = 2 a of an off-grid decision and the tractive (+) / braking (-) force used."""
    meff = t[T_MEFF]
    r = _resistance(t, vv, curv)
    if mode == 0:                 # coast
        ft = 0.0
    elif mode == 1:               # full traction, comfort-capped
        ft = max(min(_max_tractive(t, fc_v, fc_f, vv, grade),
                     _comfort_core(t[T_M], t[T_RHO], t[T_AMAX], r, fg)), 0.0)
    else:                         # the kernel's brake of the plan's law
        dec = _brake_rate(t, vv, grade, r + fg)
        ft = -max(meff * dec - r - fg, 0.0)
    return 2.0 * (ft - r - fg) / meff, ft


@njit(cache=True)
def offgrid_move(t, fc_v, fc_f, kp, v, mode):
    """One off-grid decision (0 coast, 1 full traction, 2 brake) from speed v over a stage,
    RK2 (midpoint) in v^2 (the scalar form of dp._offgrid_moves): (end speed, time [s],
    energy [J]); nan, inf, inf if infeasible."""
    h, sin_g, curv, v_lim = kp[KP_H], kp[KP_SIN], kp[KP_CURV], kp[KP_VLIM]
    grade = sin_g / math.sqrt(1.0 - sin_g * sin_g)
    fg = _grade_force_core(t[T_M], grade)
    d0, _f0 = _accel2(t, fc_v, fc_f, mode, v, curv, grade, fg)
    v2m = v * v + 0.5 * h * d0
    vmid = math.sqrt(max(v2m, 0.0))
    d1, f1 = _accel2(t, fc_v, fc_f, mode, vmid, curv, grade, fg)
    v2e = v * v + h * d1
    ve = math.sqrt(max(v2e, 0.0))
    if not (v2m > 0 and v2e > 1e-6 and v <= v_lim + 1e-9 and ve <= v_lim + 1e-9) or (mode != 1 and v <= 1e-9):
        return math.nan, math.inf, math.inf
    if v > 1e-9:
        tt = h / 6.0 * (1.0 / max(v, 1e-12) + 4.0 / max(vmid, 1e-12) + 1.0 / max(ve, 1e-12))
    else:
        tt = 2.0 * h / max(ve, 1e-12)
    if mode == 2:
        en = -t[T_REC] * t[T_RETA] * _electric(t, vmid, -f1) * h
    else:
        en = f1 * h / t[T_ETA]
    return ve, tt, en


@njit(cache=True)
def blend(J, lo, w, inner):
    """J between levels lo and lo + 1 at weight w: Catmull-Rom where ``inner`` (both outer
    neighbours exist) and all four are finite, else linear, else the exact level, else inf."""
    ja, jb = J[lo], J[lo + 1]
    fa, fb = ja < math.inf, jb < math.inf
    if fa and fb:
        if inner:
            jm, jp = J[lo - 1], J[lo + 2]
            if jm < math.inf and jp < math.inf:
                w2, w3 = w * w, w * w * w
                return 0.5 * ((-w + 2 * w2 - w3) * jm + (2 - 5 * w2 + 3 * w3) * ja
                              + (w + 4 * w2 - 3 * w3) * jb + (-w2 + w3) * jp)
        return (1.0 - w) * ja + w * jb
    if w < 1e-12 and fa:
        return ja
    if w > 1 - 1e-12 and fb:
        return jb
    return math.inf


@njit(cache=True)
def value_at(J, x):
    """The value function at fractional level x (:func:`blend`)."""
    m = J.shape[0]
    lo = min(max(int(math.floor(x)), 0), m - 2)
    w = min(max(x - lo, 0.0), 1.0)
    return blend(J, lo, w, 1 <= lo and lo + 2 <= m - 1)


@njit(cache=True)
def _regime(force, v0, v1):
    if force > 0:
        return 0 if v1 > v0 + 1e-9 else 1
    return 2 if v1 < v0 - 1e-9 else 3


@njit(cache=True)
def _row_best(cost, Jn, jidx, a, b):
    """The grid pair of row [a, b) with the least cost + J of its target (the first of
    equals, as numpy's argmin): (pair index, value); (a, inf) for an empty row."""
    c_best, r_best = a, math.inf
    for c in range(a, b):
        val = cost[c] + Jn[jidx[c]]
        if c == a or val < r_best:
            c_best, r_best = c, val
    return c_best, r_best


@njit(cache=True)
def forward(t, fc_v, fc_f, kparams, stage_kind, pair_off, start, jidx, cost, ptime, penergy, pforce,
            ocost, onext, otime, oenergy, idx, w, edge, Js, v_grid, lam, vs, regime):
    """Rebuild the path of one solve from standstill (see the module doc and dp._forward):
    fills ``vs`` (n + 1) with the speed at every stage boundary and ``regime`` (n) with the
    stage's regime code (:data:`REGIMES`); returns (time [s], energy [J], stages snapped to
    the nearest level's move because nothing was feasible from the exact speed)."""
    n = stage_kind.shape[0]
    m = v_grid.shape[0]
    dv = v_grid[1] - v_grid[0]
    inf = math.inf
    mark = np.zeros(m, dtype=np.bool_)
    t_tot = 0.0
    e_tot = 0.0
    vcur = 0.0
    snapped = 0
    vs[0] = 0.0
    for k in range(n):
        q_k = stage_kind[k]
        off = pair_off[q_k]
        kp = kparams[q_k]
        Jn = Js[k + 1]
        x = vcur / dv
        i = int(round(x))
        best = inf
        found = False
        mv_v = mv_t = mv_e = 0.0
        mv_r = 0
        if abs(x - i) < 1e-9:                 # on a level: the precomputed rows
            a, b = off + start[q_k, i], off + start[q_k, i + 1]
            c_best, r_best = _row_best(cost, Jn, jidx, a, b)
            if b > a and r_best < best:
                j = jidx[c_best]
                best, found = r_best, True
                mv_v, mv_t, mv_e = v_grid[j], ptime[c_best], penergy[c_best]
                mv_r = _regime(pforce[c_best], vcur, v_grid[j])
            for d in range(3):
                q = ocost[q_k, d, i] + blend(Jn, idx[q_k, d, 1, i], w[q_k, d, i], edge[q_k, d, i])
                if q < best:
                    best, found = q, True
                    mv_v, mv_t, mv_e, mv_r = onext[q_k, d, i], otime[q_k, d, i], oenergy[q_k, d, i], OFFGRID_REGIME[d]
        else:                                 # between levels: the moves from vcur itself
            fl = int(math.floor(x))
            for il in (fl, fl + 1):
                if 0 <= il < m:
                    a, b = off + start[q_k, il], off + start[q_k, il + 1]
                    if b > a:
                        c_best, r_best = _row_best(cost, Jn, jidx, a, b)
                        jb = jidx[c_best]
                        for j in range(max(jb - 2, 0), min(jb + 3, m)):
                            mark[j] = True
            for j in range(m):
                if not mark[j]:
                    continue
                mark[j] = False
                en, tt, force = pair_cost(t, fc_v, fc_f, kp, vcur, v_grid[j])
                q = en + lam * tt + Jn[j]
                if q < best:
                    best, found = q, True
                    mv_v, mv_t, mv_e, mv_r = v_grid[j], tt, en, _regime(force, vcur, v_grid[j])
            for d in range(3):
                ve, tt, en = offgrid_move(t, fc_v, fc_f, kp, vcur, d)
                if not tt < inf:
                    continue
                q = en + lam * tt + value_at(Jn, ve / dv)
                if q < best:
                    best, found = q, True
                    mv_v, mv_t, mv_e, mv_r = ve, tt, en, OFFGRID_REGIME[d]
            if not found or not best < inf:
                # nothing feasible from the exact speed (the grid's policy is for levels):
                # the nearest level's best move
                snapped += 1
                i = min(max(i, 0), m - 1)
                a, b = off + start[q_k, i], off + start[q_k, i + 1]
                c_best, r_best = _row_best(cost, Jn, jidx, a, b)
                j = jidx[c_best]
                mv_v, mv_t, mv_e = v_grid[j], ptime[c_best], penergy[c_best]
                mv_r = _regime(pforce[c_best], vcur, v_grid[j])
        t_tot += mv_t
        e_tot += mv_e
        regime[k] = mv_r
        vcur = mv_v
        vs[k + 1] = vcur
    return t_tot, e_tot, snapped
