"""Compiled (numba) form of the reduced Newton iteration of :mod:`power.mesh`.

The same algorithm as ``power.mesh._Solve.newton`` (the numpy reference, ``backend="numpy"``):
unknowns ``V`` of free trains, ``I`` of trains clamped at ``V_max``, one ``V_ref`` per floating
island; a backtracking line search on the max-norm of the residual; the regenerating trains'
active set updated at converged iterates (one element at a time once a state repeats).
Status: 0 converged, 1 no convergence in ``max_iter``, 2 singular Jacobian, 3 the active set
kept changing.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from power._kernel import _lu_solve

V_FLOOR = 1.0
TOL_I = 1e-9
FAST_DIODE_MOVES = 8    # rectifier state moves at unconverged iterates, before converged-only


@njit(cache=True, _nrt=False)
def _matvec_into(a, x, out):
    """``out = a @ x`` for a symmetric ``a``, without BLAS (small systems: a threaded BLAS call
    costs more than it saves on a loaded machine): the rows of the nonzero entries of ``x``
    summed (a conducting rectifier's, an idle or dead train's current is 0)."""
    n = a.shape[0]
    for r in range(n):
        out[r] = 0.0
    for c in range(n):
        xc = x[c]
        if xc != 0.0:
            for r in range(n):
                out[r] += a[c, r] * xc


@njit(cache=True, _nrt=False)
def _currents_into(v, st, regen, i_cl, live, p, rate, imax, vcut, vcl, diode, dg, de, i, d):
    """The elements' currents ``i`` [A] and their derivatives ``d`` [A/V] at ``v``."""
    n = v.shape[0]
    for k in range(n):
        i[k] = 0.0
        d[k] = 0.0
        if not live[k]:
            continue
        if diode[k]:
            # a rectifier as an element at its busbar: state 1 (blocked) cancels the
            # conducting base's Norton current g (E - V), so that its current is 0; state 0
            # (conducting) draws nothing. The states are an active set (V > E blocks,
            # V < E conducts again), updated with the clamps' at converged iterates.
            if st[k] == 1:
                i[k] = dg[k] * (de[k] - v[k])
                d[k] = -dg[k]
        elif regen[k]:
            if st[k] == 1:
                i[k] = i_cl[k]
                d[k] = 1.0
            elif st[k] == 0:
                vs = max(v[k], V_FLOOR)
                i[k] = p[k] / vs
                d[k] = -p[k] / (vs * vs)
        else:
            vk = v[k]
            vs = max(vk, V_FLOOR)
            inv = 1.0 / (vcl - vcut[k])
            frac = (vk - vcut[k]) * inv
            inband = frac > 0.0 and frac < 1.0
            frac = min(max(frac, 0.0), 1.0)
            cap = rate[k] * frac
            pw = min(p[k], cap)
            dp = rate[k] * inv if (inband and cap < p[k]) else 0.0
            pi = imax[k] * vs
            if pi < pw:
                pw = pi
                dp = imax[k] if vk > V_FLOOR else 0.0
            i[k] = pw / vs
            d[k] = (dp - pw / vs) / vs


@njit(cache=True, _nrt=False)
def _residual_into(v, st, regen, i_cl, live, p, rate, imax, vcut, vcl, vmax, z, v0, icomp, vref,
                   ni, diode, dg, de, vv, i, d, zi, res, kcl):
    """The residual at ``v`` into ``vv`` (the voltages, V_max for the clamped), ``i``, ``d``
    (:func:`_currents_into`), ``res`` [V] and ``kcl`` (the islands' current sums [A];
    ``zi``: scratch); returns its max-norm. The Newton iteration calls it once or twice an
    iteration: it writes into the iteration's arrays (made once a solve) instead of making
    six (a 30-train solve made some 175 arrays, with a reference count on each)."""
    n = v.shape[0]
    for k in range(n):
        vv[k] = vmax if (regen[k] and st[k] == 1) else v[k]
    _currents_into(vv, st, regen, i_cl, live, p, rate, imax, vcut, vcl, diode, dg, de, i, d)
    _matvec_into(z, i, zi)
    for k in range(n):
        res[k] = 0.0
    for c in range(ni):
        kcl[c] = 0.0
    rn = 0.0
    for k in range(n):
        if live[k]:
            off = vref[icomp[k]] if icomp[k] >= 0 else 0.0
            res[k] = vv[k] - v0[k] - off + zi[k]
            rn = max(rn, abs(res[k]))
        if icomp[k] >= 0:
            kcl[icomp[k]] += i[k]
    for c in range(ni):
        rn = max(rn, abs(kcl[c]))
    return rn


@njit(cache=True)
def mesh_newton(z, v0, p, rate, imax, vcut, regen, live, icomp, ni, st, v, i_cl, vref,
                vmax, vcl, tol_v, max_iter, diode, dg, de, ntr, zloc, gorder, gstart, gphi, gnphi,
                group, uq, yp, fptr, fidx):
    """Returns ``(status, V, I, V_ref, iterations, states)`` (see the module doc).

    ``yp`` non-empty (with ``ntr`` trains' ``zloc``, the elements' blocks of
    ``woodbury_blocks``, the fill pattern ``fptr``/``fidx``):
    the Newton steps of a system without islands are solved by ``_woodbury_step``; else (or
    where that fails) by the dense LU of the active block."""
    n = v.shape[0]
    structured = yp.shape[0] > 0 and ni == 0
    nk = yp.shape[0]
    kmat = np.zeros((nk, nk))
    kb = np.empty(nk)
    scale = np.empty(nk)
    for r in range(nk):
        scale[r] = abs(yp[r, r])
    nw = n if structured else 0
    maxphi = uq.shape[1]
    ws_blk = np.empty((nw, nw))
    ws_rhs = np.empty((nw, 1 + maxphi))
    ws_q = np.empty((nw, maxphi))
    ws_y = np.empty(nw)
    ws_mem = np.empty(nw, dtype=np.int64)
    isact = np.zeros(n, dtype=np.bool_)
    st = st.copy()
    v = v.copy()
    i_cl = i_cl.copy()
    vref = vref.copy()
    it = 0
    fast = 0
    changes = 0
    max_changes = 4 * n + 20
    hist = np.zeros((1, n), dtype=np.int64)     # grown at the first active-set change
    # the iterate's residual arrays and the line search's trial's (swapped when a trial is
    # taken), the Newton step's: made once a solve
    vv, ii, di, res, kcl = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(ni)
    vvt, iit, dit, rest, kclt = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(ni)
    zi = np.empty(n)
    cbuf = np.empty(n)
    actbuf = np.empty(n, dtype=np.int64)
    dxabuf = np.empty(n + ni)
    dxbuf = np.empty(n + ni)
    vt, it_cl, vrt = np.empty(n), np.empty(n), np.empty(vref.shape[0])
    rn = _residual_into(v, st, regen, i_cl, live, p, rate, imax, vcut, vcl, vmax, z, v0, icomp,
                        vref, ni, diode, dg, de, vv, ii, di, zi, res, kcl)
    have = True         # (vv, ii, di, res, kcl, rn) are those of the iterate (the line search's)
    while True:
        converged = False
        for _ in range(max_iter):
            if not have:
                rn = _residual_into(v, st, regen, i_cl, live, p, rate, imax, vcut, vcl, vmax, z,
                                    v0, icomp, vref, ni, diode, dg, de, vv, ii, di, zi, res, kcl)
            have = False
            if fast < FAST_DIODE_MOVES and it > 0:
                # the rectifiers' states follow every iterate at first (their law is
                # piecewise linear; waiting for convergence costs a Newton run per change)
                # (and braking trains that pass V_max are clamped at once, as the chain
                # solver adds its clamps; releases wait for converged iterates)
                moved = False
                for k in range(n):
                    if diode[k]:
                        if st[k] == 0 and vv[k] > de[k] + tol_v:
                            st[k] = 1
                            moved = True
                        elif st[k] == 1 and vv[k] < de[k] - tol_v:
                            st[k] = 0
                            moved = True
                    elif regen[k] and live[k] and st[k] == 0 and vv[k] > vmax + tol_v:
                        st[k] = 1
                        i_cl[k] = ii[k]
                        moved = True
                if moved:
                    fast += 1
                    rn = _residual_into(v, st, regen, i_cl, live, p, rate, imax, vcut, vcl, vmax,
                                        z, v0, icomp, vref, ni, diode, dg, de, vv, ii, di, zi,
                                        res, kcl)
            if rn <= tol_v:
                converged = True
                break
            it += 1
            # Jacobian J[k, j] = z[k, j] c_j + [free k] delta_kj, c_j = dI_j/dx_j. Columns with
            # c_j = 0 (a conducting rectifier, an idle or dead train) are unit vectors, so the
            # system is block triangular: solve the active block, then the rest row by row
            c = cbuf
            act = actbuf
            na = 0
            for j in range(n):
                c[j] = 0.0
                act[j] = 0
                isact[j] = False
                if live[j]:
                    c[j] = 1.0 if (regen[j] and st[j] == 1) else di[j]
                if c[j] != 0.0 or (regen[j] and st[j] == 1):
                    act[na] = j
                    isact[j] = True
                    na += 1
            ma = na + ni
            dxa = dxabuf[:ma]
            if not (structured and _woodbury_step(na, act, isact, c, res, regen, st, ntr, zloc,
                                                  gorder, gstart, gphi, gnphi, group, uq, yp,
                                                  fptr, fidx, kmat, kb, scale, ws_blk, ws_rhs,
                                                  ws_q, ws_y, ws_mem, dxa)):
                jac = np.zeros((ma, ma))
                rhs = np.zeros(ma)
                for a in range(na):
                    k = act[a]
                    rhs[a] = res[k]
                    for b in range(na):
                        jac[a, b] = z[k, act[b]] * c[act[b]]
                    if not (regen[k] and st[k] == 1):
                        jac[a, a] += 1.0
                    if icomp[k] >= 0:
                        jac[a, na + icomp[k]] = -1.0
                        jac[na + icomp[k], a] = c[k]
                for cc in range(ni):
                    rhs[na + cc] = kcl[cc]
                # a singular Jacobian: an element with no path to a source
                for a in range(ma):
                    s = 0.0
                    for b in range(ma):
                        s += abs(jac[a, b])
                    if s == 0.0:
                        return 2, v, ii, vref, it, st
                # (the chain kernel's elimination; a non-finite pivot or step is a failed
                # solve)
                if not np.isfinite(jac).all():
                    return 2, v, ii, vref, it, st
                dxa, info, _sign = _lu_solve(jac, rhs)
                if info != 0 or not np.isfinite(dxa).all():
                    return 2, v, ii, vref, it, st
            dx = dxbuf
            for k in range(n + ni):
                dx[k] = 0.0
            for a in range(na):
                dx[act[a]] = dxa[a]
            for cc in range(ni):
                dx[n + cc] = dxa[na + cc]
            for k in range(n):
                if isact[k]:
                    continue
                s = res[k]
                if live[k]:
                    for a in range(na):
                        s -= z[k, act[a]] * c[act[a]] * dxa[a]
                    if icomp[k] >= 0:
                        s += dx[n + icomp[k]]
                dx[k] = s
            step = 1.0
            for k in range(n):
                vt[k] = v[k]
                it_cl[k] = i_cl[k]
            for cc in range(vref.shape[0]):
                vrt[cc] = vref[cc]
            for _ in range(30):
                for k in range(n):
                    if regen[k] and st[k] == 1:
                        vt[k] = v[k]
                        it_cl[k] = i_cl[k] - step * dx[k]
                    else:
                        vt[k] = max(v[k] - step * dx[k], V_FLOOR)
                        it_cl[k] = i_cl[k]
                for c in range(ni):
                    vrt[c] = vref[c] - step * dx[n + c]
                mt = _residual_into(vt, st, regen, it_cl, live, p, rate, imax, vcut, vcl, vmax,
                                    z, v0, icomp, vrt, ni, diode, dg, de, vvt, iit, dit, zi,
                                    rest, kclt)
                if mt < rn:
                    break
                step *= 0.5
            v[:] = vt
            i_cl[:] = it_cl
            vref[:] = vrt
            vv, vvt = vvt, vv
            ii, iit = iit, ii
            di, dit = dit, di
            res, rest = rest, res
            kcl, kclt = kclt, kcl
            rn = mt
            have = True
        if not converged:
            return 1, v, ii, vref, it, st
        # the regenerating trains' active set
        up0 = np.zeros(n, dtype=np.bool_)
        over = np.zeros(n, dtype=np.bool_)
        draw = np.zeros(n, dtype=np.bool_)
        low = np.zeros(n, dtype=np.bool_)
        anym = False
        for k in range(n):
            if diode[k]:
                if st[k] == 0 and vv[k] > de[k] + tol_v:
                    up0[k] = True
                elif st[k] == 1 and vv[k] < de[k] - tol_v:
                    over[k] = True
                anym = anym or up0[k] or over[k]
                continue
            if not regen[k]:
                continue
            if st[k] == 0 and vv[k] > vmax + tol_v:
                up0[k] = True
            elif st[k] == 1 and i_cl[k] < p[k] / vmax - TOL_I:
                over[k] = True
            elif st[k] == 1 and i_cl[k] > TOL_I:
                draw[k] = True
            elif st[k] == 2 and vv[k] < vmax - tol_v:
                low[k] = True
            anym = anym or up0[k] or over[k] or draw[k] or low[k]
        if not anym:
            break
        repeat = False
        for h in range(changes):
            same = True
            for k in range(n):
                if hist[h, k] != st[k]:
                    same = False
                    break
            if same:
                repeat = True
                break
        if changes == 0:
            hist = np.zeros((max_changes + 1, n), dtype=np.int64)
        hist[changes, :] = st
        changes += 1
        if changes > max_changes:
            return 3, v, ii, vref, it, st
        if repeat:            # cycling: move the first violator only
            first = -1
            for k in range(n):
                if up0[k] or over[k] or draw[k] or low[k]:
                    if first < 0:
                        first = k
                    else:
                        up0[k] = over[k] = draw[k] = low[k] = False
        for k in range(n):
            if diode[k]:
                if up0[k]:
                    st[k] = 1
                elif over[k]:
                    st[k] = 0
                continue
            if up0[k]:
                st[k] = 1
                i_cl[k] = ii[k]
            elif over[k]:
                st[k] = 0
                v[k] = vmax
            elif draw[k]:
                st[k] = 2
                v[k] = vmax
            elif low[k]:
                st[k] = 1
                i_cl[k] = 0.0
    _residual_into(v, st, regen, i_cl, live, p, rate, imax, vcut, vcl, vmax, z, v0, icomp, vref,
                   ni, diode, dg, de, vv, ii, di, zi, res, kcl)
    _matvec_into(z, ii, zi)
    vlin = np.zeros(n)
    for k in range(n):
        if live[k]:
            off = vref[icomp[k]] if icomp[k] >= 0 else 0.0
            vlin[k] = v0[k] + off - zi[k]
    return 0, vlin, ii, vref, it, st


@njit(cache=True)
def point_weights(lane_p, lane_r, off, lane_a, lane_b, lane_res, lane_len):
    """Sparse ``W`` (each train's four static DOFs ``wi`` and weights ``wv``) and ``Z_loc``."""
    n = off.shape[0]
    wi = np.zeros((n, 4), dtype=np.int64)
    wv = np.zeros((n, 4))
    for k in range(n):
        lp, lr = lane_p[k], lane_r[k]
        fp, fr = off[k] / lane_len[lp], off[k] / lane_len[lr]
        wi[k, 0], wv[k, 0] = lane_a[lp], 1.0 - fp
        wi[k, 1], wv[k, 1] = lane_b[lp], fp
        wi[k, 2], wv[k, 2] = lane_a[lr], -(1.0 - fr)
        wi[k, 3], wv[k, 3] = lane_b[lr], -fr
    zloc = np.zeros((n, n))
    for k in range(n):
        for j in range(k, n):
            s = 0.0
            umin = min(off[k], off[j])
            umax = max(off[k], off[j])
            if lane_p[k] == lane_p[j]:
                li = lane_p[k]
                s += lane_res[li] * umin * (1.0 - umax / lane_len[li])
            if lane_r[k] == lane_r[j]:
                li = lane_r[k]
                s += lane_res[li] * umin * (1.0 - umax / lane_len[li])
            zloc[k, j] = s
            zloc[j, k] = s
    return wi, wv, zloc


@njit(cache=True)
def reduced_system(wi, wv, zs, u0s, zat, zbb, v0b, zloc):
    """The compiled path's system over trains then diodes: ``Z`` and ``V0`` (see
    ``_snapshot``), from the sparse ``W``."""
    n = wi.shape[0]
    m = zbb.shape[0]
    ns = zs.shape[0]
    wz = np.zeros((n, ns))
    v0 = np.zeros(n + m)
    for k in range(n):
        for q in range(4):
            d, w = wi[k, q], wv[k, q]
            v0[k] += w * u0s[d]
            for c in range(ns):
                wz[k, c] += w * zs[d, c]
    z = np.zeros((n + m, n + m))
    for k in range(n):
        for j in range(n):
            s = zloc[k, j]
            for q in range(4):
                s += wz[k, wi[j, q]] * wv[j, q]
            z[k, j] = s
        for b in range(m):
            s = 0.0
            for q in range(4):
                s += wv[k, q] * zat[wi[k, q], b]
            z[k, n + b] = s
            z[n + b, k] = s
    for a in range(m):
        v0[n + a] = v0b[a]
        for b in range(m):
            z[n + a, n + b] = zbb[a, b]
    for k in range(n):                   # symmetric up to rounding
        for j in range(k + 1, n):
            s = 0.5 * (z[k, j] + z[j, k])
            z[k, j] = s
            z[j, k] = s
    return z, v0


@njit(cache=True)
def static_potentials(wi, wv, i_t, dio_p, dio_r, j, zs, u0s):
    """``u = u0_S - Z_S (W^T I + A^T j)`` [V] (trains' and diodes' currents)."""
    ns = zs.shape[0]
    inj = np.zeros(ns)
    for k in range(wi.shape[0]):
        for q in range(4):
            inj[wi[k, q]] += wv[k, q] * i_t[k]
    for a in range(j.shape[0]):
        inj[dio_p[a]] += j[a]
        inj[dio_r[a]] -= j[a]
    u = u0s.copy()
    for r in range(ns):
        s = 0.0
        for c in range(ns):
            s += zs[r, c] * inj[c]
        u[r] -= s
    return u


def pack(arrays, dtype):
    """1-D arrays (or scalars) as one array of ``dtype`` behind a header of offsets (see
    ``_part``): one kernel argument instead of many (each costs its unboxing per call)."""
    parts = [np.atleast_1d(np.asarray(a, dtype=dtype)) for a in arrays]
    head = len(parts) + 1
    off = np.cumsum([head] + [a.size for a in parts])
    return np.concatenate([off.astype(dtype)] + parts)


@njit(cache=True)
def _part(packed, j):
    """The ``j``-th array of ``pack``."""
    return packed[int(packed[j]):int(packed[j + 1])]


@njit(cache=True)
def compiled_snapshot(section, track, off, p, rate, imax, vcut, out_f, out_i, out_b, warm_f,
                      warm_i, warm_b, ipk, fpk, lane_of, zs, zat, zbb, yp):
    """``_snapshot`` with the network's 1-D arrays packed: ``ipk`` (int64: the sections'
    tracks and components, fed components, lane ends, diodes, substation nodes and
    components, static-node positions, fill pattern, ``maxphi``, ``max_iter``) and ``fpk``
    (float: section and lane lengths, lane resistances, ``u0_S``, ``v0_B``, substation
    conductances and no-load voltages, ``V_max``, ``V_cl``, ``tol_v``), see
    ``power.mesh.MeshNetwork``."""
    return _snapshot(section, track, off, p, rate, imax, vcut, out_f, out_i, out_b, warm_f,
                     warm_i, warm_b, _part(ipk, 0), _part(fpk, 0), _part(ipk, 1), _part(ipk, 2), lane_of,
                     _part(ipk, 3), _part(ipk, 4), _part(fpk, 1), _part(fpk, 2), zs,
                     _part(fpk, 3), zat, zbb, _part(fpk, 4), _part(ipk, 5), _part(ipk, 6),
                     _part(ipk, 7), _part(fpk, 5), _part(fpk, 6), _part(ipk, 8), _part(ipk, 9),
                     yp, _part(ipk, 10), _part(ipk, 11), ipk[int(ipk[12])],
                     fpk[int(fpk[7])], fpk[int(fpk[8])], fpk[int(fpk[9])],
                     ipk[int(ipk[13])])


@njit(cache=True)
def _snapshot(section, track, off, p, rate, imax, vcut, out_f, out_i, out_b, warm_f, warm_i,
              warm_b, sec_tracks,
              sec_len, sec_comp, fed, lane_of, lane_a, lane_b, lane_res, lane_len, zs, u0s, zat,
              zbb, v0b, dio, sub_p, sub_rn, sub_g, sub_e, sub_comp, dofpos, yp, fptr, fidx,
              maxphi, vmax, vcl, tol_v, max_iter):
    """One snapshot of the compiled path in one call: the trains' lanes and weights, the
    reduced system over trains then diodes, the Newton (its steps by ``_woodbury_step``), the
    static potentials and the substations. Returns ``(status, its)``; status 0 solved, 1-3 as
    ``mesh_newton``, 5 a bad input (``its``: the train), 6 an island left floating (the
    caller solves it by the outer-pass algorithm). Fills ``out_f`` with the trains' ``V``
    [V] and ``I`` [A], the static potentials ``u`` [V], the substations' busbar voltages [V]
    and currents [A]; ``out_i`` with the trains' states; ``out_b`` with the substations'
    conduction and the trains' ``live`` (the output arrays cost no boxing on return).
    ``warm_f``, ``warm_i``, ``warm_b``: those buffers of a previous snapshot of the same
    trains, the Newton's start (empty: the cold start, every rectifier conducting at the
    no-load voltages; a warm start that fails is followed by the cold one)."""
    n = p.shape[0]
    m = dio.shape[0]
    ns_sub = sub_p.shape[0]
    nst = u0s.shape[0]
    bad = first_bad_input(section, track, off, p, sec_tracks, sec_len)
    if bad >= 0:
        return 5, bad
    lp = np.empty(n, dtype=np.int64)
    lr = np.empty(n, dtype=np.int64)
    live = out_b[ns_sub:]
    for k in range(n):
        lp[k] = lane_of[section[k], 0, track[k]]
        lr[k] = lane_of[section[k], 1, track[k]]
        live[k] = fed[sec_comp[section[k]]] != 0
    wi, wv, zloc = point_weights(lp, lr, off, lane_a, lane_b, lane_res, lane_len)
    z, v0 = reduced_system(wi, wv, zs, u0s, zat, zbb, v0b, zloc)
    pe = np.zeros(n + m)
    re = np.zeros(n + m)
    ie = np.full(n + m, np.inf)
    ve = np.zeros(n + m)
    rg = np.zeros(n + m, dtype=np.bool_)
    lv = np.ones(n + m, dtype=np.bool_)
    di = np.zeros(n + m, dtype=np.bool_)
    dg = np.zeros(n + m)
    de = np.zeros(n + m)
    # Woodbury blocks: a train's key is its return lane, a diode is a block of its own
    ekey = np.empty(n + m, dtype=np.int64)
    ewp = np.full((n + m, 4), -1, dtype=np.int64)
    ewv = np.zeros((n + m, 4))
    for k in range(n):
        pe[k], re[k], ie[k], ve[k] = p[k], rate[k], imax[k], vcut[k]
        rg[k] = p[k] < 0.0
        lv[k] = live[k]
        ekey[k] = lr[k]
        for q in range(4):
            ewp[k, q] = dofpos[wi[k, q]]
            ewv[k, q] = wv[k, q]
    nl = lane_a.shape[0]
    for a in range(m):
        di[n + a] = True
        dg[n + a] = sub_g[dio[a]]
        de[n + a] = sub_e[dio[a]]
        ekey[n + a] = nl + a
        ewp[n + a, 0] = dofpos[sub_p[dio[a]]]
        ewp[n + a, 1] = dofpos[sub_rn[dio[a]]]
        ewv[n + a, 0] = 1.0
        ewv[n + a, 1] = -1.0
    blocks = woodbury_blocks(ekey, ewp, ewv, maxphi)
    x0 = np.empty(n + m)
    st0 = np.zeros(n + m, dtype=np.int64)
    icl0 = np.zeros(n + m)
    warm = warm_f.shape[0] > 0
    if warm:
        # the previous snapshot of these trains: its voltages, clamp currents and states,
        # its rectifiers' busbar voltages and conduction
        o = 2 * n + nst
        for k in range(n):
            x0[k] = max(warm_f[k], V_FLOOR)
            if rg[k] and lv[k]:
                st0[k] = warm_i[k]
                if st0[k] == 1:
                    icl0[k] = warm_f[n + k]
        for a in range(m):
            x0[n + a] = max(warm_f[o + dio[a]], V_FLOOR)
            st0[n + a] = 0 if warm_b[dio[a]] else 1
    else:
        for k in range(n + m):
            x0[k] = max(v0[k], V_FLOOR)
    icomp = np.full(n + m, -1, dtype=np.int64)
    status, v, i, _, its, st = mesh_newton(
        z, v0, pe, re, ie, ve, rg, lv, icomp, 0, st0, x0, icl0, np.zeros(0), vmax, vcl, tol_v,
        max_iter, di, dg, de, n, zloc, *blocks, yp, fptr, fidx)
    if status != 0 and warm:
        # a warm start that does not settle: the cold start
        for k in range(n + m):
            x0[k] = max(v0[k], V_FLOOR)
            st0[k] = 0
            icl0[k] = 0.0
        status, v, i, _, its2, st = mesh_newton(
            z, v0, pe, re, ie, ve, rg, lv, icomp, 0, st0, x0, icl0, np.zeros(0), vmax, vcl,
            tol_v, max_iter, di, dg, de, n, zloc, *blocks, yp, fptr, fidx)
        its += its2
    u = static_potentials(wi, wv, i[:n], sub_p[dio], sub_rn[dio], i[n:], zs, u0s)
    for k in range(n):
        out_f[k] = v[k]
        out_f[n + k] = i[k]
        out_i[k] = st[k]
    for d in range(nst):
        out_f[2 * n + d] = u[d]
    o = 2 * n + nst
    conducting = out_b[:ns_sub]
    for b in range(ns_sub):
        conducting[b] = True
    for a in range(m):
        conducting[dio[a]] = st[n + a] == 0
    comp_on = np.zeros(fed.shape[0], dtype=np.bool_)
    for b in range(ns_sub):
        vb = u[sub_p[b]] - u[sub_rn[b]]
        out_f[o + b] = vb
        out_f[o + ns_sub + b] = 0.0
        if conducting[b]:
            out_f[o + ns_sub + b] = sub_g[b] * (sub_e[b] - vb)
            comp_on[sub_comp[b]] = True
    if status == 0:
        for cc in range(fed.shape[0]):
            if fed[cc] != 0 and not comp_on[cc]:
                # a floating island: in this formulation its level is fixed only through the
                # cancelled base conductances (ill-conditioned); the outer-pass algorithm
                # solves it with its own unknown V_ref and KCL
                status = 6
    return status, its


@njit(cache=True)
def first_bad_input(section, track, off, p, section_tracks, section_length):
    """Index of the first train with an impossible position or power (-1: none)."""
    ns = section_tracks.shape[0]
    for k in range(p.shape[0]):
        s = section[k]
        if s < 0 or s >= ns or track[k] < 0 or track[k] >= section_tracks[s]:
            return k
        if not (off[k] >= 0.0 and off[k] <= section_length[s]) or not np.isfinite(p[k]):
            return k
    return -1


@njit(cache=True)
def _lu_cols(a, b, g, ncol):
    """Solve the leading ``g x g`` block of ``a`` for the first ``ncol`` columns of ``b`` in
    place (partial pivoting); returns 0, or the failing column + 1 (a zero pivot)."""
    for c in range(g):
        piv = c
        best = abs(a[c, c])
        for r in range(c + 1, g):
            if abs(a[r, c]) > best:
                best = abs(a[r, c])
                piv = r
        if best == 0.0:
            return c + 1
        if piv != c:
            for k in range(c, g):
                t = a[c, k]
                a[c, k] = a[piv, k]
                a[piv, k] = t
            for k in range(ncol):
                t = b[c, k]
                b[c, k] = b[piv, k]
                b[piv, k] = t
        d = 1.0 / a[c, c]
        for r in range(c + 1, g):
            f = a[r, c] * d
            if f != 0.0:
                for k in range(c + 1, g):
                    a[r, k] -= f * a[c, k]
                for k in range(ncol):
                    b[r, k] -= f * b[c, k]
    for r in range(g - 1, -1, -1):
        d = 1.0 / a[r, r]
        for k in range(ncol):
            acc = b[r, k]
            for q in range(r + 1, g):
                acc -= a[r, q] * b[q, k]
            b[r, k] = acc * d
    return 0


@njit(cache=True)
def sparse_lu_solve(k, b, fptr, fidx, scale):
    """Solve ``k x = b`` in place by LU without pivoting over a fixed fill pattern (column
    ``c``'s later rows/columns ``fidx[fptr[c]:fptr[c + 1]]``, a symmetric pattern in
    elimination order, see ``power.mesh.elimination_plan``). False where a pivot falls below
    ``1e-10 scale[c]`` (the caller then solves densely with pivoting)."""
    nk = b.shape[0]
    for c in range(nk):
        piv = k[c, c]
        if not abs(piv) > 1e-10 * scale[c]:
            return False
        inv = 1.0 / piv
        for t in range(fptr[c], fptr[c + 1]):
            r = fidx[t]
            f = k[r, c] * inv
            if f != 0.0:
                k[r, c] = f
                for t2 in range(fptr[c], fptr[c + 1]):
                    q = fidx[t2]
                    k[r, q] -= f * k[c, q]
                b[r] -= f * b[c]
    for c in range(nk - 1, -1, -1):
        acc = b[c]
        for t in range(fptr[c], fptr[c + 1]):
            acc -= k[c, fidx[t]] * b[fidx[t]]
        b[c] = acc / k[c, c]
        if not np.isfinite(b[c]):
            return False
    return True


@njit(cache=True)
def woodbury_blocks(ekey, ewp, ewv, maxphi):
    """The blocks of ``_woodbury_step`` for one snapshot's elements (fixed while the active
    set changes): ``(gorder, gstart, gphi, gnphi, group, uq)``, elements in block order,
    block starts, each block's static nodes (positions in elimination order) and their
    count, every element's block and its ``W`` row on its block's nodes."""
    ne = ekey.shape[0]
    gorder = np.argsort(ekey, kind="mergesort")
    gstart = np.empty(ne + 1, dtype=np.int64)
    gphi = np.full((ne, maxphi), -1, dtype=np.int64)
    gnphi = np.zeros(ne, dtype=np.int64)
    group = np.empty(ne, dtype=np.int64)
    uq = np.zeros((ne, maxphi))
    ng = 0
    for t in range(ne):
        k = gorder[t]
        if t == 0 or ekey[k] != ekey[gorder[t - 1]]:
            gstart[ng] = t
            ng += 1
        g = ng - 1
        group[k] = g
        for q in range(4):
            d = ewp[k, q]
            if d < 0 or ewv[k, q] == 0.0:
                continue
            f = 0
            while f < gnphi[g] and gphi[g, f] != d:
                f += 1
            if f == gnphi[g]:
                gphi[g, f] = d
                gnphi[g] += 1
            uq[k, f] += ewv[k, q]
    gstart[ng] = ne
    return gorder, gstart[:ng + 1], gphi[:ng], gnphi[:ng], group, uq


@njit(cache=True)
def _woodbury_step(na, act, isact, c, res, regen, st, ntr, zloc, gorder, gstart, gphi, gnphi,
                   group, uq, yp, fptr, fidx, kmat, kb, scale, ws_blk, ws_rhs, ws_q, ws_y,
                   ws_mem, dxa):
    """The Newton step over the active elements ``J_aa dx = res_a`` without forming J.

    ``J = D + Z C`` with ``Z = W Z_S W^T + Z_loc`` (trains then diodes, ``W`` their rows of
    the static potentials) is ``A + W Z_S W^T C`` with ``A = D + Z_loc C`` block diagonal:
    elements that share a return lane (and so their conductor lanes too) form a block
    (``woodbury_blocks``). Woodbury (as ``power._kernel._structured_solve`` over the chain's
    busbars): ``dx = y - Q K^-1 W^T C y`` with ``y = A^-1 res``, ``Q = A^-1 W`` and
    ``K = Y_S + W^T C Q``, the static network's admittance matrix (sparse, ``yp`` in
    elimination order) plus every block's coupling of the few static nodes it touches; ``K``
    keeps the fill pattern precomputed for the network, so the step costs the blocks plus
    a sparse LU instead of a dense ``na x na`` one. ``ws_*``: work arrays. Fills
    ``dxa[:na]``; False where a block or a pivot of ``K`` is singular (the caller then
    solves the dense system)."""
    nk = yp.shape[0]
    # K = Y_S on its fill pattern (the LU never touches entries outside it)
    for r in range(nk):
        kb[r] = 0.0
        kmat[r, r] = yp[r, r]
        for t in range(fptr[r], fptr[r + 1]):
            q = fidx[t]
            kmat[r, q] = yp[r, q]
            kmat[q, r] = yp[q, r]
    for g in range(gstart.shape[0] - 1):
        gg = 0
        for t in range(gstart[g], gstart[g + 1]):
            k = gorder[t]
            if isact[k]:
                ws_mem[gg] = k
                gg += 1
        if gg == 0:
            continue
        nphi = gnphi[g]
        for a in range(gg):
            k = ws_mem[a]
            for b in range(gg):
                j = ws_mem[b]
                ws_blk[a, b] = zloc[k, j] * c[j] if (k < ntr and j < ntr) else 0.0
            if not (regen[k] and st[k] == 1):
                ws_blk[a, a] += 1.0
            ws_rhs[a, 0] = res[k]
            for f in range(nphi):
                ws_rhs[a, 1 + f] = uq[k, f]
        if _lu_cols(ws_blk, ws_rhs, gg, 1 + nphi) != 0:
            return False
        for f in range(nphi):
            kf = gphi[g, f]
            for a in range(gg):
                k = ws_mem[a]
                ck = c[k] * uq[k, f]
                if ck != 0.0:
                    kb[kf] += ck * ws_rhs[a, 0]
                    for h in range(nphi):
                        kmat[kf, gphi[g, h]] += ck * ws_rhs[a, 1 + h]
        for a in range(gg):
            k = ws_mem[a]
            ws_y[k] = ws_rhs[a, 0]
            for f in range(nphi):
                ws_q[k, f] = ws_rhs[a, 1 + f]
    if not sparse_lu_solve(kmat, kb, fptr, fidx, scale):
        return False
    for a in range(na):
        k = act[a]
        g = group[k]
        acc = ws_y[k]
        for f in range(gnphi[g]):
            acc -= ws_q[k, f] * kb[gphi[g, f]]
        dxa[a] = acc
    return True

