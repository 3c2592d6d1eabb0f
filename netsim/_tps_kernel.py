"""The TPS kernel's ``SegmentRun.advance`` compiled with numba (one call per tick).

The same algorithm as the Python kernel in :mod:`netsim.tps`, step for step and in the same
floating-point order: the phase logic, the envelope (limits, braking curves, the movement
authority's curve), the events (the bisection of ``tps._first_true``, the Illinois search of
``SegmentRun._follow_envelope``, the same tolerances), the power cap, the electric brake,
the totals. The force laws are not written again here: the scalar cores of
:mod:`netsim.physics` are compiled as they are (``njit(physics.resistance_core)`` ...), so
both kernels evaluate one source. The Python kernel stays the reference;
tests/simulation/test_compiled_kernel.py runs both on every bundled case.

A run is flattened once into one float64 array ``D`` (:func:`netsim.tps.kernel_data`):
a header of offsets, then the train and plan scalars ``P``, the path's grade and curvature
profiles, the speed limits, the braking curves, the coasting curve and the plan commands.
The run's mutable state is the array ``st`` (layout ``S_*``). The movement authority's
braking curve is a separate array ``ma`` = [s0, h, s_end, v2...] (it changes tick by tick).

Status after a call: ``st[S_STATUS]`` 0 ok, 1 stall (``st[S_MODE]`` the phase), 2 no progress,
3 (:func:`run_to_arrival`) not arrived within ``st[S_LIMIT]`` seconds.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from netsim import physics

# The step functions are compiled without numba's reference counting (its option _nrt=False):
# they allocate nothing, and the reference increments and decrements numba otherwise puts
# around every array passed from one of them to another (atomic calls through pointers, over
# a hundred sites in advance alone) took about 40 % of a run's time (the re-plan searches of a
# network weekday: 0.131 s with them, 0.080 s without, the same bits). The functions that
# allocate (marked) keep them; they may call the others, which only read and write the arrays
# they are given.
_njit = njit(cache=True, _nrt=False)

_resistance_core = _njit(physics.resistance_core)
_grade_force_core = _njit(physics.grade_force_core)
_tractive_core = _njit(physics.tractive_core)
_comfort_core = _njit(physics.comfort_core)
_braking_core = _njit(physics.braking_core)
_electric_brake_core = _njit(physics.electric_brake_core)
_electric_capacity_core = _njit(physics.electric_capacity_core)
_braking_deceleration_core = _njit(physics.braking_deceleration_core)

# phases (netsim.tps.ACCELERATE ... STOPPED, in that order)
ACC, COAST1, CRUISE, COAST, BRAKE, STOPPED = 0, 1, 2, 3, 4, 5
# command modes (netsim.tps.COMMAND_MODES order)
CMD_POWER, CMD_COAST, CMD_BRAKE = 0, 1, 2

# header of D: offsets and counts (stored as floats)
H_P, H_FC_N, H_FC, H_G_N, H_G, H_C_N, H_C, H_L_N, H_L, H_CV_N, H_CV, H_CC, H_CMD_N, H_CMD = range(14)
NH = 14
# train and plan scalars in P
(P_M, P_RHO, P_MEFF, P_AMAX, P_BMAX, P_PMAX, P_ETA, P_FMAX, P_RPMAX, P_RFMAX, P_RVMIN, P_RETA,
 P_MU0, P_MUK, P_MUMIN, P_DA, P_DB, P_DC, P_WIND, P_AUX, P_BLEND, P_CURV, P_LEN, P_REGEN, P_CRUISE,
 P_HAS_C1, P_C1, P_HAS_CS, P_CS) = range(29)
NP = 29
CURVE_META = 5          # a braking curve's entry: s0, h, s_end, offset of its v2 in D, points
# state
(S_S, S_V, S_T, S_PH, S_HELD, S_ARR, S_VT, S_VCAP) = range(8)
S_TOT = 8               # 9 totals (tps.Totals order)
S_RT = 17               # regime time, 5
S_RD = 22               # regime distance, 5
S_STATUS, S_MODE = 27, 28
S_LIMIT = 29            # run_to_arrival: the most time it may run [s]
NS = 30


@_njit
def _bisect_right(a, lo, n, x):
    """bisect.bisect_right over a[lo:lo + n], as an index into that slice."""
    i, j = 0, n
    while i < j:
        mid = (i + j) // 2
        if x < a[lo + mid]:
            j = mid
        else:
            i = mid + 1
    return i


@_njit
def _curve_v2(D, s0, h, s_end, off, n, s):
    """tps.Curve.v2_at for a curve stored at D[off:off + n]."""
    if s <= s0:
        return math.inf if s < s0 - 1e-9 else D[off]
    if s >= s_end:
        return D[off + n - 1]
    x = (s - s0) / h
    i = int(x)
    if i >= n - 1:
        return D[off + n - 1]
    f = x - i
    return D[off + i] + f * (D[off + i + 1] - D[off + i])


@_njit
def _piece(D, hn, ho, s):
    """The value of a piecewise-constant profile (breakpoints, values) at s
    (line.Path.grade_at / curvature_at)."""
    n = int(D[hn])
    o = int(D[ho])
    i = _bisect_right(D, o, n, s) - 1
    if i < 0:
        i += n
    return D[o + n + i]


@_njit
def _grade_at(D, s):
    return _piece(D, H_G_N, H_G, s)


@_njit
def _resistance(D, p, s, v):
    return _resistance_core(D[p + P_DA], D[p + P_DB], D[p + P_DC], D[p + P_WIND], D[p + P_CURV], v,
                            _piece(D, H_C_N, H_C, s))


@_njit
def _law_deceleration(D, p, s, v, electric, rate, regen):
    """tps.braking_deceleration: the deceleration of a braking law at path position s
    (physics.braking_deceleration_m_per_s2; ``electric``: the electric law, else the rate
    ``rate`` [m/s^2])."""
    g = _grade_at(D, s)
    passive = _resistance(D, p, s, v) + _grade_force_core(D[p + P_M], g)
    f_e = math.inf
    if electric and regen and D[p + P_RPMAX] > 0 and v >= D[p + P_RVMIN]:
        f_e = _electric_capacity_core(D[p + P_RPMAX], D[p + P_RPMAX], D[p + P_RFMAX], D[p + P_RVMIN],
                                      D[p + P_RETA], v)
    return _braking_deceleration_core(D[p + P_M] * D[p + P_RHO], rate, passive, _max_braking(D, p, v, g), f_e)


@_njit
def _curve_deceleration(D, p, s, v, electric, service, rate, regen):
    """tps.Curve.braking's deceleration at s: the law's, or where it gives none (a descent
    steeper than it holds) the service brake's; <= 0 where no brake holds the train."""
    b = _law_deceleration(D, p, s, v, electric, rate, regen)
    if b <= 0.0 and not service:
        b = _law_deceleration(D, p, s, v, False, D[p + P_BMAX], regen)
    return b


@_njit
def braking_curve(D, electric, service, rate, regen, s_target, v2_target, v2_stop, h, out):
    """tps.Curve.braking compiled: the squared speeds of the braking curve into ``target``,
    integrated backward from s_target into ``out`` (target first); returns the number of
    points, or minus it where no brake holds the train (at s_target - (n - 0.5) h)."""
    p = int(D[H_P])
    out[0] = v2_target
    n = 1
    s = s_target
    v2 = v2_target
    while s - h >= -1e-9 and v2 < v2_stop:
        v = math.sqrt(v2)
        sm = s - 0.5 * h
        b1 = _curve_deceleration(D, p, sm, v, electric, service, rate, regen)
        if b1 <= 0.0:
            return -n
        v_mid = math.sqrt(v2 + b1 * h)
        b2 = _curve_deceleration(D, p, sm, v_mid, electric, service, rate, regen)
        if b2 <= 0.0:
            return -n
        v2 += 2.0 * b2 * h
        s -= h
        out[n] = v2
        n += 1
    return n


@_njit
def _power_w(D, p, has_cap, cap):
    if not has_cap:
        return D[p + P_PMAX]
    return min(D[p + P_PMAX], max(0.0, cap))


@_njit
def _interp(D, o, n, x):
    """numpy.interp over the table xs = D[o:o + n], ys = D[o + n:o + 2 n]."""
    if x <= D[o]:
        return D[o + n]
    if x >= D[o + n - 1]:
        return D[o + 2 * n - 1]
    j = _bisect_right(D, o, n, x) - 1
    x0, x1 = D[o + j], D[o + j + 1]
    y0, y1 = D[o + n + j], D[o + n + j + 1]
    slope = (y1 - y0) / (x1 - x0)
    return slope * (x - x0) + y0


@_njit
def _max_tractive(D, p, v, g, has_cap, cap):
    f = _tractive_core(D[p + P_ETA], _power_w(D, p, has_cap, cap), D[p + P_MUMIN], D[p + P_MU0],
                       D[p + P_MUK], D[p + P_M], D[p + P_FMAX], v, g)
    n = int(D[H_FC_N])
    if n > 0:
        f = min(f, _interp(D, int(D[H_FC]), n, v))
    return f


@_njit
def _max_braking(D, p, v, g):
    return _braking_core(D[p + P_MUMIN], D[p + P_MU0], D[p + P_MUK], D[p + P_M], v, g)


@_njit
def _comfort(D, p, r, fg):
    return _comfort_core(D[p + P_M], D[p + P_RHO], D[p + P_AMAX], r, fg)


@_njit
def _static_v2(D, p, s):
    """PathCurves.static_v2."""
    if s >= D[p + P_LEN]:
        return 0.0
    nl = int(D[H_L_N])
    ol = int(D[H_L])
    i = _bisect_right(D, ol, nl, s) - 1
    if i < 0:
        i += nl
    e = D[ol + nl + i]
    oc = int(D[H_CV])
    for k in range(int(D[H_CV_N])):
        q = oc + k * CURVE_META
        s0, s_end = D[q], D[q + 2]
        if s >= s0 - 1e-9 and s <= s_end + 1e-9:
            x = _curve_v2(D, s0, D[q + 1], s_end, int(D[q + 3]), int(D[q + 4]), s)
            if x < e:
                e = x
    return e


@_njit
def _env_v2(D, p, ma, has_ma, s):
    """SegmentRun.env_v2."""
    e = _static_v2(D, p, s)
    if has_ma:
        x = _curve_v2(ma, ma[0], ma[1], ma[2], 3, ma.shape[0] - 3, s)
        if x < e:
            e = x
    return e


@_njit
def _coast_v2(D, s):
    """CoastCurve.v2_at (the run has a coasting curve)."""
    q = int(D[H_CC])
    if s >= D[q + 2]:
        return 0.0
    return _curve_v2(D, D[q], D[q + 1], D[q + 2], int(D[q + 3]), int(D[q + 4]), s)


@_njit
def _active_command(D, s):
    """Index of the active plan command (-1: none)."""
    return _bisect_right(D, int(D[H_CMD]), int(D[H_CMD_N]), s + 1e-9) - 1


@_njit
def _cmd(D, i, field):
    """Field of command i: 0 start_m, 1 mode, 2 speed, 3 decel, 4 electric_only."""
    n = int(D[H_CMD_N])
    return D[int(D[H_CMD]) + field * n + i]


@_njit
def _next_grade_break(D, s0):
    n = int(D[H_G_N])
    o = int(D[H_G])
    i = _bisect_right(D, o, n, s0 + 1e-9)
    return D[o + i] if i < n else math.inf


@_njit
def _next_break(D, p, s0):
    """SegmentRun._next_break."""
    x = _next_grade_break(D, s0)
    n = int(D[H_CMD_N])
    if n > 0:
        o = int(D[H_CMD])
        i = _bisect_right(D, o, n, s0 + 1e-9)
        if i < n and D[o + i] < x:
            x = D[o + i]
    if D[p + P_HAS_CS] != 0.0:
        cs = D[p + P_CS]
        if s0 + 1e-9 < cs and cs < x:
            x = cs
    return x


@_njit
def _stop_point(D, p, ma, has_ma, s):
    e = D[p + P_LEN]
    if has_ma and ma[2] >= s - 1e-6:
        if ma[2] < e:
            e = ma[2]
    return e


@_njit
def _update_phase(D, p, st):
    """SegmentRun._update_phase."""
    v = st[S_V]
    ph = int(st[S_PH])
    cruise = D[p + P_CRUISE] != 0.0
    if st[S_HELD] != 0.0:
        if v < st[S_VT] - 1e-9:
            st[S_PH] = ACC
            return ACC
        st[S_HELD] = 0.0
        if ph == COAST and cruise:
            ph = CRUISE
            st[S_PH] = ph
    if D[H_CMD_N] > 0:
        i = _active_command(D, st[S_S])
        if i < 0 or _cmd(D, i, 1) == CMD_COAST:
            ph = COAST if i >= 0 else ACC
            st[S_PH] = ph
            if i < 0:
                st[S_VT] = st[S_VCAP]
            return ph
        st[S_VT] = min(_cmd(D, i, 2), st[S_VCAP])
        if _cmd(D, i, 1) == CMD_BRAKE:
            ph = BRAKE if v > st[S_VT] + 1e-9 else CRUISE
        else:
            ph = CRUISE if v >= st[S_VT] - 1e-9 else ACC
        st[S_PH] = ph
        return ph
    if ph == COAST:
        return COAST
    s = st[S_S]
    if D[p + P_HAS_CS] != 0.0 and s >= D[p + P_CS] - 1e-9:
        st[S_PH] = COAST
        return COAST
    if D[H_CC] >= 0 and v * v >= _coast_v2(D, s) - 1e-9 \
            and (ph == CRUISE or ph == COAST1 or ph == ACC) and v > 0.5:
        st[S_PH] = COAST
        return COAST
    if ph == ACC:
        if v >= st[S_VT] - 1e-9:
            ph = CRUISE if cruise else COAST
        elif D[p + P_HAS_C1] != 0.0 and v >= D[p + P_C1] - 1e-9:
            ph = COAST1
    elif ph == COAST1 and cruise and v >= st[S_VT] - 1e-9:
        ph = CRUISE
    st[S_PH] = ph
    return ph


@_njit
def _capped_force(D, p, v, r, fg, cap_w, dt):
    """SegmentRun._capped_force."""
    if cap_w <= 0:
        return 0.0
    a2 = dt / (2.0 * D[p + P_MEFF])
    b = v - (r + fg) * a2
    c = D[p + P_ETA] * cap_w
    return (-b + math.sqrt(b * b + 4.0 * a2 * c)) / (2.0 * a2)


@_njit
def _power_force(D, p, v, r, fg, has_cap, cap, dt):
    """SegmentRun._power_force."""
    pw = _power_w(D, p, has_cap, cap)
    f = _capped_force(D, p, v, r, fg, pw, dt)
    if v > 1e-9:
        f_v = D[p + P_ETA] * pw / v
        if f_v < f:
            f = f_v
    return f


@_njit
def _brake_command_forces(D, p, s, v, r, fg, g, dt):
    """SegmentRun._brake_command_forces."""
    meff = D[p + P_MEFF]
    i = _active_command(D, s)
    rate = D[p + P_BMAX]
    dec = _cmd(D, i, 3)
    if dec > 0 and dec < rate:
        rate = dec
    if dt != 0.0:
        vm = v - 0.5 * dt * rate
        r = _resistance(D, p, s, vm if vm > 0.0 else 0.0)
    passive = r + fg
    need = meff * rate - passive
    if need <= 0:
        return 0.0, 0.0, r, fg, g
    fb = min(need, _max_braking(D, p, v, g))
    if _cmd(D, i, 4) != 0.0:
        if D[p + P_REGEN] == 0.0 or D[p + P_RPMAX] <= 0 or v < D[p + P_RVMIN]:
            return 0.0, 0.0, r, fg, g
        p_m = D[p + P_RPMAX] / D[p + P_RETA]
        f_p = p_m / v if v > 1e-9 else math.inf
        if dt != 0.0 and v > 1e-9:
            a2 = dt / (2.0 * meff)
            b = v - passive * a2
            disc = b * b - 4.0 * a2 * p_m
            if disc > 0.0 and b > 0.0:
                f_p = 2.0 * p_m / (b + math.sqrt(disc))
        fb = min(fb, D[p + P_RFMAX], f_p)
    return 0.0, fb, r, fg, g


@_njit
def _forces_for(D, p, mode, s, v, has_cap, cap, dt):
    """SegmentRun._forces_for: (F_t, F_b, R, F_g, grade)."""
    meff = D[p + P_MEFF]
    g = _grade_at(D, s)
    r = _resistance(D, p, s, v)
    fg = _grade_force_core(D[p + P_M], g)
    if mode == ACC:
        ft = min(_max_tractive(D, p, v, g, has_cap, cap), _comfort(D, p, r, fg))
        if dt != 0.0:
            vm = v + 0.5 * dt * (max(ft, 0.0) - r - fg) / meff
            vm = vm if vm > 0.0 else 0.0
            r = _resistance(D, p, s, vm)
            ft = min(_max_tractive(D, p, vm, g, has_cap, cap), _comfort(D, p, r, fg),
                     _power_force(D, p, v, r, fg, has_cap, cap, dt))
        return max(ft, 0.0), 0.0, r, fg, g
    if mode == CRUISE:
        need = r + fg
        if need >= 0:
            return min(need, _max_tractive(D, p, v, g, has_cap, cap)), 0.0, r, fg, g
        return 0.0, min(-need, _max_braking(D, p, v, g)), r, fg, g
    if mode == BRAKE:
        return _brake_command_forces(D, p, s, v, r, fg, g, dt)
    if dt != 0.0:
        vm = v - 0.5 * dt * (r + fg) / meff
        r = _resistance(D, p, s, vm if vm > 0.0 else 0.0)
    return 0.0, 0.0, r, fg, g


@_njit
def _commit(D, p, st, dt, a, ft, fb, r, fg, regime, has_v_end, v_end, has_ds, ds):
    """SegmentRun._commit (no records)."""
    v0 = st[S_V]
    v1 = v_end if has_v_end else v0 + a * dt
    if v1 < 0:
        v1 = 0.0
    if not has_ds:
        ds = 0.5 * (v0 + v1) * dt
    fe = 0.0
    ds_e = ds
    vmin = D[p + P_RVMIN]
    if fb > 0.0 and D[p + P_REGEN] != 0.0 and v0 >= vmin:
        v_lo = v1
        if v1 < vmin and v0 > v1:
            ds_e = ds * (v0 * v0 - vmin * vmin) / (v0 * v0 - v1 * v1)
            v_lo = vmin
        fe = _electric_brake_core(True, D[p + P_RPMAX], D[p + P_RPMAX], D[p + P_RFMAX], vmin, D[p + P_RETA],
                                  D[p + P_BLEND] != 0.0, 0.5 * (v0 + v_lo), fb)
    st[S_TOT] += dt
    st[S_TOT + 1] += ft * ds
    st[S_TOT + 2] += ft * ds / D[p + P_ETA]
    st[S_TOT + 3] += fb * ds
    st[S_TOT + 4] += fe * ds_e
    st[S_TOT + 5] += fe * ds_e * D[p + P_RETA]
    st[S_TOT + 6] += r * ds
    st[S_TOT + 7] += fg * ds
    st[S_TOT + 8] += D[p + P_AUX] * dt
    if regime < STOPPED:
        st[S_RT + regime] += dt
        st[S_RD + regime] += ds
    st[S_T] += dt
    st[S_S] += ds
    st[S_V] = v1


@_njit
def _apply_envelope_step(D, p, st, dt, a, ds, v1, has_cap, cap):
    """SegmentRun._apply_envelope_step."""
    s, v = st[S_S], st[S_V]
    g = _grade_at(D, s)
    r = _resistance(D, p, s, 0.5 * (v + v1))
    fg = _grade_force_core(D[p + P_M], g)
    net = D[p + P_MEFF] * a + r + fg
    ph = int(st[S_PH])
    if net >= 0:
        if ph == COAST or ph == COAST1 or ph == BRAKE or \
                net > _max_tractive(D, p, v, g, has_cap, cap) + 1e-6 or \
                net * ds > D[p + P_ETA] * D[p + P_PMAX] * dt * (1.0 + 1e-12) or \
                (has_cap and net * ds > D[p + P_ETA] * max(cap, 0.0) * dt):
            return False
        ft, fb = net, 0.0
        regime = CRUISE
    else:
        ft, fb = 0.0, -net
        regime = BRAKE if a < -1e-9 else CRUISE
    _commit(D, p, st, dt, a, ft, fb, r, fg, regime, True, v1, True, ds)
    return True


@_njit
def _f_env(D, p, ma, has_ma, s0, v0, dt, x):
    return x - 0.5 * (v0 + math.sqrt(max(_env_v2(D, p, ma, has_ma, s0 + x), 0.0))) * dt


@_njit
def _follow_envelope(D, p, st, ma, has_ma, dt, has_cap, cap, e_here):
    """SegmentRun._follow_envelope; -1.0 for None. ``e_here``: the envelope's v^2 at the
    train (_env_v2 there, as the caller has it; nan: not known)."""
    s0, v0 = st[S_S], st[S_V]
    s_stop = _stop_point(D, p, ma, has_ma, s0)
    ds_max = max(0.0, s_stop - s0)
    f_hi = _f_env(D, p, ma, has_ma, s0, v0, dt, ds_max)
    if f_hi <= 1e-12:
        tau = 2.0 * ds_max / v0 if v0 > 1e-9 else 0.0
        if tau > 0.0:
            _apply_envelope_step(D, p, st, tau, -v0 / tau, ds_max, 0.0, has_cap, cap)
        st[S_S] = s_stop
        st[S_V] = 0.0
        return max(tau, 1e-12) if tau > 0 else dt
    e0 = e_here if e_here == e_here else _env_v2(D, p, ma, has_ma, s0)
    if _env_v2(D, p, ma, has_ma, s0 + 0.01) >= e0 - 1e-9 and \
            _env_v2(D, p, ma, has_ma, s0 + min(v0 * dt, ds_max)) < e0 - 1e-9:
        # tps._first_true(lambda m: env(m) < e0 - 1e-9, s0 + min(v0 dt, ds_max), 1e-9, lo=s0)[0]
        lo, hi = s0, s0 + min(v0 * dt, ds_max)
        while hi - lo >= 1e-9:
            mid = 0.5 * (lo + hi)
            if _env_v2(D, p, ma, has_ma, mid) < e0 - 1e-9:
                hi = mid
            else:
                lo = mid
        xk = min(lo, _next_break(D, p, s0))
        if xk - s0 > 1e-9:
            tau = (xk - s0) / v0
            if not _apply_envelope_step(D, p, st, tau, 0.0, xk - s0, v0, has_cap, cap):
                return -1.0
            st[S_S] = xk
            return tau
    lo, hi, f_lo = 0.0, ds_max, _f_env(D, p, ma, has_ma, s0, v0, dt, 0.0)
    ds, side = hi, 0
    for _ in range(60):
        ds = (lo * f_hi - hi * f_lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
        fm = _f_env(D, p, ma, has_ma, s0, v0, dt, ds)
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
    xb = _next_break(D, p, s0)
    if s0 + ds > xb:
        ds = xb - s0
        v1 = math.sqrt(max(_env_v2(D, p, ma, has_ma, xb), 0.0))
        if v1 > v0 + 1e-9:
            v1 = v0
        dt = 2.0 * ds / (v0 + v1) if v0 + v1 > 0 else dt
        a = (v1 - v0) / dt
        if not _apply_envelope_step(D, p, st, dt, a, ds, v1, has_cap, cap):
            return -1.0
        st[S_S] = xb
        return dt
    v1 = math.sqrt(max(_env_v2(D, p, ma, has_ma, s0 + ds), 0.0))
    if v1 > v0 + 1e-9 and v1 > math.sqrt(e0) + 1e-9:
        v1 = v0
    ds = 0.5 * (v0 + v1) * dt
    a = (v1 - v0) / dt
    return dt if _apply_envelope_step(D, p, st, dt, a, ds, v1, has_cap, cap) else -1.0


@_njit
def _over_env(D, p, ma, has_ma, s0, v0, a, x):
    v1 = v0 + a * x
    s1 = s0 + 0.5 * (v0 + v1) * x
    return v1 > math.sqrt(max(_env_v2(D, p, ma, has_ma, s1), 0.0)) + 1e-9


@_njit
def _over_coast(D, s0, v0, a, x):
    v1 = v0 + a * x
    s1 = s0 + 0.5 * (v0 + v1) * x
    return v1 > 0.5 and v1 * v1 > _coast_v2(D, s1)


@_njit
def _events(D, p, st, ma, has_ma, mode, drifting, s0, v0, a, dt):
    """The events closure of SegmentRun._free_step: (tau, has v_end, v_end, has snap, snap)."""
    vt = st[S_VT]
    tau = dt
    has_v_end, v_end = False, 0.0
    has_snap, snap = False, 0.0
    if (drifting or mode == BRAKE) and a < -1e-12 and v0 + a * tau < vt:
        tau = (vt - v0) / a
        has_v_end, v_end = True, vt
    if a > 1e-12:
        for k in range(2):
            if k == 0:
                v_t = vt
            elif mode == ACC and D[p + P_HAS_C1] != 0.0:
                v_t = D[p + P_C1]
            else:
                break
            if v0 < v_t - 1e-9 and v0 + a * tau > v_t:
                tau = (v_t - v0) / a
                has_v_end, v_end = True, v_t
    # points in the Python kernel's order: grade change, coasting point, next command
    for k in range(3):
        if k == 0:
            xp = _next_grade_break(D, s0)
        elif k == 1:
            if not (D[p + P_HAS_CS] != 0.0 and mode != COAST and s0 < D[p + P_CS]):
                continue
            xp = D[p + P_CS]
        else:
            n = int(D[H_CMD_N])
            if n == 0:
                continue
            o = int(D[H_CMD])
            i = _bisect_right(D, o, n, s0 + 1e-9)
            if i >= n:
                continue
            xp = D[o + i]
        sp = xp - s0
        if sp > 0 and v0 * tau + 0.5 * a * tau * tau > sp:
            if abs(a) > 1e-12:
                disc = v0 * v0 + 2 * a * sp
                x = (-v0 + math.sqrt(max(disc, 0.0))) / a
            else:
                x = sp / v0
            if 0 < x < tau:
                tau, has_v_end, has_snap, snap = x, False, True, xp
    if _over_env(D, p, ma, has_ma, s0, v0, a, tau):
        lo, hi = 0.0, tau
        while hi - lo >= 1e-7:
            mid = 0.5 * (lo + hi)
            if _over_env(D, p, ma, has_ma, s0, v0, a, mid):
                hi = mid
            else:
                lo = mid
        tau, has_v_end, has_snap = lo, False, False
    if D[H_CC] >= 0 and (mode == CRUISE or mode == ACC or mode == COAST1):
        if _over_coast(D, s0, v0, a, tau) and not _over_coast(D, s0, v0, a, 0.0):
            lo, hi = 0.0, tau
            while hi - lo >= 1e-7:
                mid = 0.5 * (lo + hi)
                if _over_coast(D, s0, v0, a, mid):
                    hi = mid
                else:
                    lo = mid
            tau, has_v_end, has_snap = hi, False, False
    return tau, has_v_end, v_end, has_snap, snap


@_njit
def _free_step(D, p, st, ma, has_ma, dt, has_cap, cap):
    """SegmentRun._free_step; a stall sets st[S_STATUS] = 1."""
    mode = _update_phase(D, p, st)
    meff = D[p + P_MEFF]
    s0, v0 = st[S_S], st[S_V]
    ft, fb, r, fg, g = _forces_for(D, p, mode, s0, v0, has_cap, cap, dt)
    a = (ft - fb - r - fg) / meff
    drifting = False
    if mode == CRUISE and v0 > st[S_VT] + 1e-6 and D[H_CMD_N] > 0 and r + fg > 0.0:
        ft, fb = 0.0, 0.0
        a = -(r + fg) / meff
        drifting = True
    if mode == CRUISE and v0 < st[S_VT] - 1e-6:
        ft, fb, r, fg, g = _forces_for(D, p, ACC, s0, v0, has_cap, cap, dt)
        a = (ft - fb - r - fg) / meff
    tau, has_v_end, v_end, has_snap, snap = _events(D, p, st, ma, has_ma, mode, drifting, s0, v0, a, dt)
    if mode == BRAKE and tau < dt - 1e-12 and fb > 0.0 and v0 > 1e-9:
        i = _active_command(D, st[S_S])
        if i >= 0 and _cmd(D, i, 4) != 0.0:
            f_safe = D[p + P_RPMAX] / (D[p + P_RETA] * v0)
            if fb > f_safe:
                fb = f_safe
                a = (ft - fb - r - fg) / meff
                tau, has_v_end, v_end, has_snap, snap = _events(D, p, st, ma, has_ma, mode, drifting,
                                                                s0, v0, a, dt)
    if tau <= 1e-12:
        return 0.0
    regime = mode
    if mode == CRUISE and a > 1e-9 and ft > 0:
        regime = ACC
    elif drifting:
        regime = COAST
    _commit(D, p, st, tau, a, ft, fb, r, fg, regime, has_v_end, v_end, False, 0.0)
    if has_snap:
        st[S_S] = snap
    L = D[p + P_LEN]
    if st[S_V] <= 1e-9 and a < 0 and L - 0.05 <= st[S_S] and st[S_S] < L:
        st[S_S] = L
    if st[S_V] <= 1e-9 and st[S_S] < L - 0.05 and a < 0:
        st[S_STATUS] = 1.0
        st[S_MODE] = mode
    return tau


@_njit
def advance(D, st, ma, has_ma, dt, has_cap, cap):
    """SegmentRun.advance(dt, cap) on the flattened run; returns the time run [s]; status in
    st[S_STATUS] (0 ok, 1 stall, 2 no progress)."""
    p = int(D[H_P])
    L = D[p + P_LEN]
    st[S_STATUS] = 0.0
    left = dt
    guard = 0
    while left > 1e-12 and st[S_ARR] == 0.0:
        guard += 1
        if guard > 10000:
            st[S_STATUS] = 2.0
            return dt - left
        if st[S_S] >= L - 1e-6 and st[S_V] <= 1e-6:
            st[S_ARR] = 1.0
            break
        stop = _stop_point(D, p, ma, has_ma, st[S_S])
        if st[S_V] <= 1e-9 and stop - st[S_S] <= 1e-6:
            _commit(D, p, st, left, 0.0, 0.0, 0.0, 0.0, 0.0, STOPPED, True, 0.0, True, 0.0)
            st[S_HELD] = 1.0
            left = 0.0
            break
        _update_phase(D, p, st)
        e_here = _env_v2(D, p, ma, has_ma, st[S_S])
        v_env = math.sqrt(max(e_here, 0.0))
        used = -1.0
        if st[S_V] > 0 and st[S_V] >= v_env - 1e-5:
            used = _follow_envelope(D, p, st, ma, has_ma, left, has_cap, cap, e_here)
        if used < 0.0:
            used = _free_step(D, p, st, ma, has_ma, left, has_cap, cap)
            if st[S_STATUS] != 0.0:
                return dt - left
            if used == 0.0:
                used = _free_step(D, p, st, ma, has_ma, left, has_cap, cap)
                if st[S_STATUS] != 0.0:
                    return dt - left
                if used == 0.0 and st[S_V] > 0:
                    used = _follow_envelope(D, p, st, ma, has_ma, left, has_cap, cap, math.nan)
                    if used < 0.0:
                        used = 0.0
        left -= used
        if st[S_S] >= L - 1e-6 and st[S_V] <= 1e-6:
            st[S_S] = L
            st[S_ARR] = 1.0
    return dt - left


@_njit
def _run_from(D, st, ma, has_ma, dt, has_cap, cap, t0, rec):
    """Ticks of dt (:func:`advance`) of a run that began at ``t0`` [s] until it arrives,
    stopping with status 3 once more than st[S_LIMIT] seconds have passed since ``t0``; the
    state at the start of each tick into the rows of ``rec`` (as many as it holds). Returns
    (the time run since ``t0`` [s], the rows written)."""
    nrec = 0
    while st[S_ARR] == 0.0:
        if nrec < rec.shape[0]:
            for q in range(st.shape[0]):
                rec[nrec, q] = st[q]
            nrec += 1
        advance(D, st, ma, has_ma, dt, has_cap, cap)
        if st[S_STATUS] != 0.0:
            break
        if st[S_T] - t0 > st[S_LIMIT]:
            st[S_STATUS] = 3.0
            break
    return st[S_T] - t0, nrec


@njit(cache=True)   # (allocates: reference counted)
def run_to_arrival(D, st, ma, has_ma, dt, has_cap, cap):
    """Ticks of dt (:func:`advance`) until the run arrives, as the loop ``while not
    run.arrived: run.advance(dt)`` does, stopping with status 3 once more than st[S_LIMIT]
    seconds have passed; returns the time run [s]."""
    return _run_from(D, st, ma, has_ma, dt, has_cap, cap, st[S_T], np.empty((0, st.shape[0])))[0]


@_njit
def run_recording(D, st, ma, dt, rec):
    """:func:`run_to_arrival` without movement authority or power cap, writing the state at
    the start of each tick into the rows of ``rec`` (as many as it holds); returns the rows
    written (netsim.tps.CoastTrials: a re-plan's later runs start from one of them)."""
    return _run_from(D, st, ma, False, dt, False, 0.0, st[S_T], rec)[1]


@njit(cache=True)   # (allocates: reference counted)
def run_on(D, st, ma, dt, t0):
    """:func:`run_to_arrival` (no movement authority, no power cap) of a run that began at
    ``t0`` [s] and is in the state ``st`` now: the limit ``st[S_LIMIT]`` counts from ``t0``."""
    return _run_from(D, st, ma, False, dt, False, 0.0, t0, np.empty((0, st.shape[0])))[0]



# --------------------------------------------------------------------------- the re-plan's search
# netsim.driving.replan_rest in one call (issue #15): the keep test, the flat-out run (its
# tick-start states kept), the coast-from-here run and the Illinois iteration on the coasting
# point, with the same runs, arithmetic and stopping rules as its Python form over
# netsim.tps.CoastTrials (tests/simulation/test_replan_search.py). Result codes (R_KIND):
R_KEPT, R_FLAT, R_COAST, R_NO_PROGRESS = 0, 1, 2, 3
R_KIND, R_X, R_T, R_RUNS, R_S, R_V = range(6)     # out: kind, coasting point, predicted time,
                                                  # runs, and where a run made no progress
_NO_MA = np.zeros(4)                              # (no movement authority)


@_njit
def _copy(dst, src):
    """dst[:] = src, element by element (no temporary)."""
    for q in range(src.shape[0]):
        dst[q] = src[q]


@_njit
def _trial(D, p, st, st0, rec, nrec, reach, x, has_x, dt, horizon):
    """netsim.tps.CoastTrials.time_s(x) after its run without a coasting point: the run with
    the coasting point x (``has_x``) from the last kept state more than ``reach`` [m] before it
    (from ``st0`` if fewer than two were kept); returns the run's status (0 arrived, 1 stall,
    2 no progress, 3 over the limit) and its time from st0 [s]."""
    D[p + P_HAS_CS] = 1.0 if has_x else 0.0
    D[p + P_CS] = x if has_x else 0.0
    t0 = st0[S_T]
    if has_x and nrec > 1:
        # numpy.searchsorted(rec[:nrec, S_S], x - 1e-6 - reach, side="left") - 1, at least 0
        key = x - 1e-6 - reach
        i, j = 0, nrec
        while i < j:
            mid = (i + j) // 2
            if rec[mid, S_S] < key:
                i = mid + 1
            else:
                j = mid
        k = i - 1
        if k < 0:
            k = 0
        _copy(st, rec[k])
    else:
        _copy(st, st0)
        st[S_LIMIT] = horizon
    _run_from(D, st, _NO_MA, False, dt, False, 0.0, t0, rec[:0])
    return st[S_STATUS], st[S_T] - t0


@njit(cache=True)   # (allocates: reference counted)
def replan_search(DK, state, v_keep, DF, v_flat, dt, horizon, time_left, keep, keep_early, keep_late,
                  a_hi, rec, xtol, early_tol, out):
    """netsim.driving.replan_rest from the kernel state ``state`` of a run: resumed under its
    own plan (data ``DK``, target speed ``v_keep`` [m/s]; the keep test, if ``keep``) and under
    the flat-out plan (data ``DF``, ``v_flat``: its coasting point is set here and cleared at
    the end), as SegmentRun.resumed_state resumes. ``rec``: CoastTrials' buffer of kept states
    (at least CoastTrials.REC_ROWS rows); ``a_hi``: CoastTrials' acceleration bound [m/s^2].
    Writes out[R_KIND, R_X, R_T, R_RUNS] (R_NO_PROGRESS: a run made no progress at
    out[R_S, R_V])."""
    stk = np.empty(state.shape[0])
    st0 = np.empty(state.shape[0])
    _copy(stk, state)
    stk[S_PH] = 0.0
    stk[S_HELD] = 0.0
    stk[S_VT] = v_keep
    stk[S_VCAP] = v_keep
    for q in range(S_STATUS, state.shape[0]):
        stk[q] = 0.0
    _copy(st0, stk)
    st0[S_VT] = v_flat
    st0[S_VCAP] = v_flat
    # CoastTrials: the kept states' rows (a small buffer when the limit allows few ticks) and
    # the reach of a tick (its _reach_m)
    rows = 1024
    if dt > 0 and horizon / dt < rows:
        rows = int(horizon / dt) + 2
    if rows < 1:
        rows = 1
    v_hi = v_flat if v_flat >= state[S_V] else state[S_V]
    reach = (v_hi + 1.0) * dt + 0.5 * a_hi * dt * dt + 1.0
    _search(DK, stk, DF, st0, dt, horizon, time_left, keep, keep_early, keep_late, reach, rows, rec,
            xtol, early_tol, out)
    p = int(DF[H_P])
    DF[p + P_HAS_CS] = 0.0
    DF[p + P_CS] = 0.0


@njit(cache=True)   # (allocates: reference counted)
def _search(DK, stk, DF, st0, dt, horizon, time_left, keep, keep_early, keep_late, reach, rows,
            rec, xtol, early_tol, out):
    """replan_search's body (its coasting point left set in DF)."""
    p = int(DF[H_P])
    st = np.empty(st0.shape[0])
    out[R_X] = math.nan
    out[R_T] = math.nan
    n0 = 1
    if keep:
        n0 = 2
        _copy(st, stk)
        st[S_LIMIT] = horizon
        t0 = stk[S_T]
        _run_from(DK, st, _NO_MA, False, dt, False, 0.0, t0, rec[:0])
        if st[S_STATUS] == 2.0:
            out[R_KIND], out[R_S], out[R_V] = R_NO_PROGRESS, st[S_S], st[S_V]
            return
        t_cur = st[S_T] - t0
        if st[S_STATUS] == 0.0 and -keep_early <= t_cur - time_left and t_cur - time_left <= keep_late:
            out[R_KIND], out[R_T], out[R_RUNS] = R_KEPT, t_cur, 1.0
            return
    # the flat-out run, its tick-start states kept (CoastTrials.time_s(None))
    DF[p + P_HAS_CS] = 0.0
    DF[p + P_CS] = 0.0
    _copy(st, st0)
    st[S_LIMIT] = horizon
    nrec = int(_run_from(DF, st, _NO_MA, False, dt, False, 0.0, st0[S_T], rec[:rows])[1])
    status = st[S_STATUS]
    t_flat = st[S_T] - st0[S_T]
    out[R_KIND], out[R_RUNS] = R_FLAT, n0
    if status == 2.0:
        out[R_KIND], out[R_S], out[R_V] = R_NO_PROGRESS, st[S_S], st[S_V]
        return
    if status != 0.0:
        return
    out[R_T] = t_flat
    if time_left <= t_flat + 0.5 * dt:
        return
    lo, hi = st0[S_S], DF[p + P_LEN]
    n = n0
    status, t_lo = _trial(DF, p, st, st0, rec, nrec, reach, lo, True, dt, horizon)
    n += 1
    if status == 2.0:
        out[R_KIND], out[R_S], out[R_V] = R_NO_PROGRESS, st[S_S], st[S_V]
        return
    if status == 0.0 and t_lo <= time_left:
        out[R_KIND], out[R_X], out[R_T], out[R_RUNS] = R_COAST, lo, t_lo, n
        return
    f_hi = t_flat - time_left
    best_x, best_t = hi, t_flat
    has_f_lo = status == 0.0
    f_lo = t_lo - time_left if has_f_lo else 0.0
    side = 0
    for _ in range(30):
        if hi - lo <= xtol or time_left - best_t <= early_tol:
            break
        if not has_f_lo or f_lo == f_hi:
            x = 0.5 * (lo + hi)
        else:
            x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
            x = min(max(x, lo + 0.5 * xtol), hi - 0.5 * xtol)
        status, t = _trial(DF, p, st, st0, rec, nrec, reach, x, True, dt, horizon)
        n += 1
        if status == 2.0:
            out[R_KIND], out[R_S], out[R_V] = R_NO_PROGRESS, st[S_S], st[S_V]
            return
        if status == 0.0 and t <= time_left:
            hi, f_hi = x, t - time_left
            best_x, best_t = x, t
            if side == -1 and has_f_lo:
                f_lo *= 0.5
            side = -1
        else:
            lo = x
            has_f_lo = status == 0.0
            f_lo = t - time_left if has_f_lo else 0.0
            if side == 1:
                f_hi *= 0.5
            side = 1
    out[R_RUNS] = n
    if best_x >= DF[p + P_LEN]:
        out[R_T] = t_flat
        return
    out[R_KIND], out[R_X], out[R_T] = R_COAST, best_x, best_t

# --------------------------------------------------------------------------- the day's batch step
# The day simulation (netsim.simulation) steps every train on the line in one call: each train
# has a slot, a row of the arrays below (D in DP, its movement authority's curve in MP, its
# kernel state in ST, its energy counters in EN and its fields in FS). The Python reference of
# step_trains is DaySimulation._step_train (one train, the Python kernel); the two give the
# same day (tests/simulation/test_batch_step.py).

from netsim.tps import (E_AUX, E_CURTAILED, E_CURTAILED_S, E_DIST, E_ONBOARD, E_REGEN,  # noqa: E402
                        E_REPLAN_DUE, E_RESTRICTED, E_STOPS, E_TRACTION, E_WAIT_S, E_WAITING, F_ARR_T,
                        F_AUX, F_CURT_AT, F_DIR, F_EXIT, F_FSP, F_HAS_MA, F_HAS_RUN, F_INDEX, F_JUNCTION,
                        F_LEN, F_MA_LEN, F_ON, F_ORIGIN, F_POWER, F_READY, F_RUNNING, F_SIGNAL, F_SNAP_FSP,
                        F_SNAPPED, F_STALE, F_TRACK, FL_CURTAILED, FL_DEPART, FL_ERROR, FL_REPLAN,
                        FL_SIGNAL_STOP, NS_STATE, O_EVENT, O_POWER, O_RESTEP_OK, O_SPEED, O_TIME, O_TRACK,
                        O_TRAIN, O_X)

assert NS == NS_STATE


@_njit
def step_trains(DP, MP, ST, EN, FS, SNAP_ST, SNAP_EN, idx, sel, caps, OUT, col, FL, XS, PS, RK, t, dt,
                check, snapshot, rewind, low_coast_v, curtail_replan_s):
    """Step the trains ``idx[sel]`` (slots) over (t, t + dt] as DaySimulation._step_train
    does one: joined during the interval (no power), dwelling (auxiliaries), or running
    (:func:`advance`, with the cap ``caps[j]``, nan: none). ``check``: a train whose re-plan
    is due (or that coasts too slowly far from its stop) is not stepped but flagged
    FL_REPLAN (the caller re-plans and steps it with check off); ``snapshot``: keep the
    state before the step (SNAP_*) for ``rewind``, which first restores it (the network's
    re-step; a train without one is left as it is). Writes the trains' columns of OUT
    (col + j, j: the train's position in idx) and FL, and the chainages, powers and re-step
    mask of all the tick's trains to XS, PS, RK (what the supply is given). Returns how many
    trains are flagged (a stall or a kernel without progress stops the call: FL_ERROR) and
    how many of the tick's trains have an event (OUT's O_EVENT)."""
    nflag = 0
    for q in range(sel.shape[0]):
        j = sel[q]
        i = idx[j]
        f = FS[i]
        en = EN[i]
        st = ST[i]
        FL[j] = 0
        fl = 0
        if rewind:
            if f[F_SNAPPED] == 0.0:                  # not stepped this tick: nothing to re-run
                continue
            _copy(st, SNAP_ST[i])
            _copy(en, SNAP_EN[i])
            f[F_FSP] = f[F_SNAP_FSP]
        else:
            f[F_SNAPPED] = 0.0
        if t < f[F_ON] - 1e-9:                       # joined the line during this interval
            f[F_POWER] = 0.0
        elif f[F_RUNNING] == 0.0 or st[S_ARR] != 0.0 or f[F_READY] > t + 1e-9:
            en[E_AUX] += f[F_AUX] * dt               # dwelling (or waiting to depart)
            f[F_POWER] = f[F_AUX]
        else:
            D = DP[i]
            p = int(D[H_P])
            has_ma = f[F_HAS_MA] != 0.0
            ma = MP[i, :int(f[F_MA_LEN])]
            if check:
                ph = int(st[S_PH])
                v = st[S_V]
                s = st[S_S]
                if en[E_REPLAN_DUE] != 0.0 or ((ph == COAST or ph == COAST1) and v < low_coast_v
                                               and D[p + P_LEN] - s > 20.0
                                               and v * v < _env_v2(D, p, ma, has_ma, s) - 1.0):
                    FL[j] = FL_REPLAN
                    nflag += 1
                    continue
            if snapshot:
                _copy(SNAP_ST[i], st)
                _copy(SNAP_EN[i], en)
                f[F_SNAP_FSP] = f[F_FSP]
                f[F_SNAPPED] = 1.0
            e_tr0, e_rg0, s0 = st[S_TOT + 2], st[S_TOT + 5], st[S_S]
            cap = caps[j]
            has_cap = cap == cap
            used = advance(D, st, ma, has_ma, dt, has_cap, cap if has_cap else 0.0)
            f[F_STALE] = 1.0
            if st[S_STATUS] != 0.0:
                FL[j] = FL_ERROR
                return nflag + 1, 0
            v = st[S_V]
            s = st[S_S]
            arrived = st[S_ARR] != 0.0
            # the driver's view of this tick: waiting at a signal, slowed by one, curtailed
            if v <= 1e-9 and s == s0 and not arrived:
                en[E_WAIT_S] += dt
                if en[E_WAITING] == 0.0:
                    en[E_STOPS] += 1.0
                    en[E_WAITING] = 1.0
                    fl |= FL_SIGNAL_STOP
                en[E_RESTRICTED] = 1.0
            else:
                en[E_WAITING] = 0.0
                if has_ma and v * v >= _curve_v2(ma, ma[0], ma[1], ma[2], 3, ma.shape[0] - 3, s) - 0.05:
                    en[E_RESTRICTED] = 1.0
            if f[F_FSP] != 0.0 and s > s0:
                f[F_FSP] = 0.0
                fl |= FL_DEPART
            if arrived:
                f[F_ARR_T] = t + used
            aux = f[F_AUX]
            d_tr = st[S_TOT + 2] - e_tr0
            d_rg = st[S_TOT + 5] - e_rg0
            en[E_TRACTION] += d_tr
            en[E_REGEN] += d_rg
            en[E_AUX] += aux * dt
            en[E_DIST] += s - s0
            f[F_POWER] = (d_tr - d_rg) / dt + aux
            if has_cap and d_tr > 0.0 and d_tr >= 0.999 * cap * used:
                if en[E_CURTAILED] == 0.0 and f[F_CURT_AT] != t:
                    f[F_CURT_AT] = t
                    fl |= FL_CURTAILED
                en[E_CURTAILED] = 1.0
                en[E_CURTAILED_S] += used
            elif en[E_CURTAILED] != 0.0 and not arrived:
                en[E_CURTAILED] = 0.0
                if en[E_CURTAILED_S] >= curtail_replan_s:
                    en[E_REPLAN_DUE] = 1.0
            if d_rg > 0.0:
                en[E_ONBOARD] += min(d_rg, d_tr + aux * dt)
        if fl != 0:
            FL[j] = fl
            nflag += 1
        has_run = f[F_HAS_RUN] != 0.0
        x = f[F_ORIGIN] + f[F_DIR] * st[S_S] if has_run else f[F_ORIGIN]
        arr = has_run and st[S_ARR] != 0.0
        c = col + j
        OUT[O_TIME, c] = t + dt
        OUT[O_TRAIN, c] = f[F_INDEX]
        OUT[O_X, c] = x
        OUT[O_SPEED, c] = 0.0 if (arr or not has_run) else st[S_V]
        OUT[O_POWER, c] = f[F_POWER]
        OUT[O_TRACK, c] = f[F_TRACK]
        OUT[O_RESTEP_OK, c] = 1.0 if (has_run and not arr) else 0.0
        # the tests of TrainOnLine.release_cleared_blocks, in its arithmetic (nan: no such test)
        d = f[F_DIR]
        tail = x - d * f[F_LEN]
        passed = (x - f[F_SIGNAL]) * d > 1e-6 or (tail - f[F_JUNCTION]) * d > 1e-6 \
            or (tail - f[F_EXIT]) * d > 1e-6
        OUT[O_EVENT, c] = (2.0 if (arr and f[F_RUNNING] != 0.0) else 0.0) + (1.0 if passed else 0.0)
    nev = 0
    for j in range(idx.shape[0]):
        c = col + j
        if OUT[O_EVENT, c] != 0.0:
            nev += 1
        XS[j] = OUT[O_X, c]
        PS[j] = OUT[O_POWER, c]
        RK[j] = OUT[O_RESTEP_OK, c] != 0.0
    return nflag, nev


@njit(cache=True)   # (allocates: reference counted)
def step_ticks(DP, MP, ST, EN, FS, SNAP_ST, SNAP_EN, idx, sel, caps, OUT, col, FL, XS, PS, RK, now, dt,
               t_stop, max_ticks, low_coast_v, curtail_replan_s):
    """Ticks of a supply that feeds every train (no caps, no re-steps): :func:`step_trains` for
    the tick ending at ``now``, then for the next ones (now + dt, ... as a clock adds them up)
    while no train is flagged or has an event, the next tick ends before ``t_stop`` (the
    next other event of the day's simulation) and fewer than ``max_ticks`` are done; tick k's
    columns start at col + k len(idx). Returns (flagged, events, ticks done, the last tick's
    end time)."""
    m = idx.shape[0]
    k = 0
    while True:
        nflag, nev = step_trains(DP, MP, ST, EN, FS, SNAP_ST, SNAP_EN, idx, sel, caps, OUT, col + k * m,
                                 FL, XS, PS, RK, now - dt, dt, True, False, False, low_coast_v,
                                 curtail_replan_s)
        k += 1
        if nflag != 0 or nev != 0 or k >= max_ticks or not now + dt < t_stop:
            return nflag, nev, k, now
        now = now + dt
