"""The same solver as :mod:`power.solver`, compiled with numba (one call per snapshot).

The numpy solver spends almost all its time in per-call overheads of small array
operations (about 1 us each, ~20 per Newton iteration); the network itself is tiny
(13 busbars, <= ~50 elements).  This kernel runs the identical algorithm -- geometry,
reduced matrix (2), Newton with the element active sets, rectifier passes -- as
compiled loops, which is what the per-tick budget of the coupled simulation needs.
The tests check that both give the same snapshot.  ``NETSIM_NO_NUMBA=1`` (or numba
missing) selects the numpy solver.
"""

from __future__ import annotations


import numpy as np
from numba import njit

V_FLOOR = 1.0
SAFE_AFTER = 8   # active-set updates before the one-at-a-time mode
ISLAND_GIVE_UP = 40      # see power.solver.ISLAND_GIVE_UP
MERIT_KCL_OHM = 1.0      # see power.solver.MERIT_KCL_OHM
RELEASE_TOL_V = 1.0      # see power.solver.RELEASE_TOL_V
STEP_DOWN_AFTER = 10     # see power.solver.STEP_DOWN_AFTER
CLAMP_DROOP_OHM = 1e-6   # see power.solver.CLAMP_DROOP_OHM
STALL_AFTER = 6          # see power.solver.STALL_AFTER
# From this many elements on, the Newton step is solved by Woodbury over the busbars
# (_structured_solve, O(n + mb^3)) instead of a dense LU (O(n^3)); below it the dense LU of
# the small Jacobian is cheaper than the 13 x 13 busbar system.
STRUCTURED_FROM = 14
STALL_FACTOR = 0.5


# The solve's per-element arrays are rows of two matrices at the start of its scratch
# (_solve_core: F = fw[:NROW_F n] as (NROW_F, n), I = iw[:NROW_I n] as (NROW_I, n)), passed
# down with row numbers instead of as some twenty arrays: each view numba makes costs a
# reference count up and down, and a small solve made some sixty of them.
# F: the element's two busbars' weights w_a, w_b, its place in the slot u [m] and the
# slot's 1/length [1/m], the traction request [W], the clamp voltages V_a, V_b [V], the
# power band p_lo, p_hi [W], the traction cutout [V], the line-current limit [A], 1 / (V_cl
# - cutout) [1/V], the no-load voltage V0 [V]; the iterate x (V or A), its V [V], I [A],
# dI/dV [A/V] and residual [V]; the line search's trial of each of these five.
F_WA, F_WB, F_U, F_INVL, F_PREQ, F_VA, F_VB, F_PLO, F_PHI, F_VMIN = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9
F_IMAX, F_INVDV, F_V0, F_X, F_V, F_I, F_DI, F_R = 10, 11, 12, 13, 14, 15, 16, 17
F_XT, F_VT, F_IT, F_DIT, F_RT = 18, 19, 20, 21, 22
NROW_F = 23
# I: the two busbars, the chain (slot x tracks + track; WESS: -1 - q), the kind (0
# traction, 1 clamped: regeneration or WESS), the state 0..4 (see power.solver), the slot
# (trains only)
I_IA, I_IB, I_SEG, I_KIND, I_ST, I_SLOT = 0, 1, 2, 3, 4, 5
NROW_I = 6
# where _solve_core leaves its results in the scratch (n elements): voltages fw[R_V n:],
# currents fw[R_I n:], states iw[R_ST n:], busbar voltages fw[R_BUS n:] (mb) and the
# substations' currents after them (ns); the rectifiers conducting bw[cur ns:] (ns)
R_V = F_V
R_I = F_I
R_ST = I_ST
R_BUS = NROW_F


@njit(cache=True)
def _inverse(a):
    """Inverse of a small SPD matrix by Gauss-Jordan with partial pivoting."""
    n = a.shape[0]
    m = a.copy()
    inv = np.eye(n)
    for c in range(n):
        piv = c
        best = abs(m[c, c])
        for r in range(c + 1, n):
            if abs(m[r, c]) > best:
                best = abs(m[r, c])
                piv = r
        if piv != c:
            for k in range(n):
                t = m[c, k]; m[c, k] = m[piv, k]; m[piv, k] = t
                t = inv[c, k]; inv[c, k] = inv[piv, k]; inv[piv, k] = t
        d = 1.0 / m[c, c]
        for k in range(n):
            m[c, k] *= d
            inv[c, k] *= d
        for r in range(n):
            if r != c:
                f = m[r, c]
                if f != 0.0:
                    for k in range(n):
                        m[r, k] -= f * m[c, k]
                        inv[r, k] -= f * inv[c, k]
    return inv


@njit(cache=True, _nrt=False)
def _lu_into(a, b):
    """Solve a x = b in place (a overwritten, x into b); returns (info, sign) with info = 0
    if ok and sign the sign of det(a) (see power.solver.LOW_BRANCH)."""
    n = a.shape[0]
    sign = 1.0
    for c in range(n):
        piv = c
        best = abs(a[c, c])
        for r in range(c + 1, n):
            if abs(a[r, c]) > best:
                best = abs(a[r, c])
                piv = r
        if best == 0.0:
            return c + 1, 0.0
        if piv != c:
            sign = -sign
            for k in range(c, n):
                t = a[c, k]; a[c, k] = a[piv, k]; a[piv, k] = t
            t = b[c]; b[c] = b[piv]; b[piv] = t
        if a[c, c] < 0.0:
            sign = -sign
        d = 1.0 / a[c, c]
        for r in range(c + 1, n):
            f = a[r, c] * d
            if f != 0.0:
                for k in range(c + 1, n):
                    a[r, k] -= f * a[c, k]
                b[r] -= f * b[c]
    for r in range(n - 1, -1, -1):
        s = b[r]
        for k in range(r + 1, n):
            s -= a[r, k] * b[k]
        b[r] = s / a[r, r]
    return 0, sign


@njit(cache=True)
def _lu_solve(a, b):
    """Solve a x = b in place (a, b overwritten); returns (x, info, sign): :func:`_lu_into`
    with x (= b) returned."""
    info, sign = _lu_into(a, b)
    return b, info, sign


@njit(cache=True)
def _bus(y_cond, sub_bus, g, e, conducting):
    """(Z_B, V0_B, g_eff, island).  With no rectifier conducting the network is an island:
    Z_B is then its Green's function grounded at busbar 0 and V0_B = 0 (the island's
    potential V_ref is a separate unknown)."""
    mb = y_cond.shape[0]
    ns = g.shape[0]
    any_on = False
    for k in range(ns):
        if conducting[k]:
            any_on = True
    y = y_cond.copy()
    j = np.zeros(mb)
    geff = np.zeros(ns)
    zb = np.zeros((mb, mb))
    if any_on:
        for k in range(ns):
            if conducting[k]:
                geff[k] = g[k]
                y[sub_bus[k], sub_bus[k]] += g[k]
                j[sub_bus[k]] += g[k] * e[k]
        zb = _inverse(y)
    elif mb > 1:
        m = _inverse(y[1:, 1:].copy())
        for r in range(1, mb):
            for c in range(1, mb):
                zb[r, c] = m[r - 1, c - 1]
    for r in range(mb):
        for c in range(r + 1, mb):
            sym = 0.5 * (zb[r, c] + zb[c, r])
            zb[r, c] = sym
            zb[c, r] = sym
    v0b = zb @ j
    return zb, v0b, geff, not any_on


def bus_cache_layout(ns, mb, max_outer, slots, max_bytes=16 << 20):
    """(words per pattern, slots) of the cache of rectifier patterns of a network of ``ns``
    substations and ``mb`` busbars: a pattern is a bit mask in (ns + 61) // 62 int64 words;
    the slots are a power of two, ``slots`` or fewer if their matrices would pass
    ``max_bytes``, but at least 2 max_outer: a solve uses at most ``max_outer`` patterns and
    the cache is emptied when half full (see :func:`bus_fill`), so a solve that fills its
    missing patterns one by one and starts again finishes."""
    need = 2 * max(int(max_outer), 1)
    fit = max(1, int(max_bytes) // max(1, 8 * int(mb) * int(mb)))
    want = min(int(slots), fit)
    k = 1
    while 2 * k <= want:
        k *= 2
    while k < need:
        k *= 2
    return bus_words(ns), k


@njit(cache=True, _nrt=False)
def bus_words(ns):
    """The int64 words of a rectifier pattern's bit mask: 62 substations each, at least one."""
    return 1 if ns <= 62 else (ns + 61) // 62


@njit(cache=True, _nrt=False)
def _bus_word(bw, oc, ns, w):
    """Word ``w`` of the bit mask of the rectifier pattern ``bw[oc:oc + ns]`` (62 each)."""
    key = 0
    k0 = 62 * w
    k1 = k0 + 62 if k0 + 62 < ns else ns
    for k in range(k0, k1):
        if bw[oc + k]:
            key |= 1 << (k - k0)
    return key


@njit(cache=True, _nrt=False)
def _bus_home(bw, oc, ns, words, nslot):
    """The first slot a pattern's probe looks at (a multiplicative hash of its words)."""
    h = 0
    for w in range(words):
        h = (h * 1000003) ^ _bus_word(bw, oc, ns, w)
    h = h * 0x2545F4914F6CDD1D              # (int64, wrapping)
    return (h >> 29) & (nslot - 1)


@njit(cache=True, _nrt=False)
def _bus_find(bw, oc, ns, ckey, words):
    """The slot of the cache of rectifier patterns holding the pattern ``bw[oc:oc + ns]``, -1
    if none. ``ckey`` (slots x words + 2; slots a power of two): each slot's pattern as
    ``words`` bit masks of 62 substations (-1: empty), found by linear probing from its
    home (:func:`_bus_home`), then the patterns stored since the cache was last emptied and
    all stores (see :func:`bus_fill`); ``czb`` (slots, mb, mb) and ``cv0b`` (slots, mb) their
    Z_B and V0_B (the numbers :func:`_bus` computes: a pattern's matrices do not change).
    A coupled day sees some 150 patterns and rebuilt each of them (a 13 x 13 inverse, ~2 us)
    at every pass before there was a cache."""
    nslot = (ckey.shape[0] - 2) // words
    s = _bus_home(bw, oc, ns, words, nslot)
    for _ in range(nslot):
        if ckey[s * words] == -1:
            return -1
        same = True
        for w in range(words):
            if ckey[s * words + w] != _bus_word(bw, oc, ns, w):
                same = False
                break
        if same:
            return s
        s = (s + 1) & (nslot - 1)
    return -1


@njit(cache=True)
def bus_fill(cf, ci, mats, bw, oc, ckey, czb, cv0b):
    """Compute (:func:`_bus`) the Z_B and V0_B of the rectifier pattern ``bw[oc:oc + ns]`` of
    the network packed in ``cf``, ``ci``, ``mats`` and store them in its cache (see
    :func:`_bus_find`; a cache half full is emptied first, which changes no number). The
    solve allocates nothing (it is compiled without reference counting), so a pattern it
    does not find ends it (status 7) and its caller fills the pattern here and solves again:
    the same numbers as a solve that built the matrices itself."""
    ns = ci[4]
    mb = ci[3]
    words = bus_words(ns)
    nslot = (ckey.shape[0] - 2) // words
    if _bus_find(bw, oc, ns, ckey, words) >= 0:
        return
    if 2 * ckey[nslot * words] >= nslot:
        for q in range(nslot * words):
            ckey[q] = -1
        ckey[nslot * words] = 0
    osb = NI_HEAD + 2 * (mb + 1)
    og = NF_HEAD + mb + 3 * (mb + 1)
    conducting = np.empty(ns, np.bool_)
    for k in range(ns):
        conducting[k] = bw[oc + k]
    zb, v0b, geff, island = _bus(mats[0], ci[osb:osb + ns], cf[og:og + ns],
                                 cf[og + ns:og + 2 * ns], conducting)
    s = _bus_home(bw, oc, ns, words, nslot)
    while ckey[s * words] != -1:
        s = (s + 1) & (nslot - 1)
    for w in range(words):
        ckey[s * words + w] = _bus_word(bw, oc, ns, w)
    ckey[nslot * words] += 1
    ckey[nslot * words + 1] += 1
    czb[s] = zb
    cv0b[s] = v0b


@njit(cache=True, inline="always")
def _evaluate(F, I, z, rx, rv, ri, rdi, rr):
    """Voltages, currents, dI/dV and the residual (1) of the iterate ``F[rx]`` into the
    rows ``rv``, ``ri``, ``rdi``, ``rr`` of ``F`` (the element rows: F_*, I_*); returns
    max|R| [V]."""
    n = F.shape[1]
    for k in range(n):
        s = I[I_ST, k]
        if s == 1 or s == 3:
            F[rv, k] = (F[F_VA, k] if s == 1 else F[F_VB, k]) + CLAMP_DROOP_OHM * F[rx, k]
            F[ri, k] = F[rx, k]
            F[rdi, k] = 1.0
        else:
            vk = F[rx, k]
            F[rv, k] = vk
            vs = vk if vk > V_FLOOR else V_FLOOR
            dp = 0.0
            if I[I_KIND, k] == 0:
                # traction: current limit caps the power at rating x f (rating in phi),
                # f falling to zero at the train's cutout F[F_VMIN, k]
                f = (vk - F[F_VMIN, k]) * F[F_INVDV, k]
                if f <= 0.0:
                    pk = 0.0
                elif f >= 1.0:
                    pk = F[F_PREQ, k]
                else:
                    cap = F[F_PHI, k] * f
                    if cap < F[F_PREQ, k]:
                        pk = cap
                        dp = F[F_PHI, k] * F[F_INVDV, k]
                    else:
                        pk = F[F_PREQ, k]
                # the train's line-current limit: p <= I_max V (I = I_max, dI/dV = 0)
                pi = F[F_IMAX, k] * vs
                if pi < pk:
                    pk = pi
                    dp = F[F_IMAX, k] if vk > V_FLOOR else 0.0
            else:
                pk = F[F_PLO, k] if s == 0 else (0.0 if s == 2 else F[F_PHI, k])
            F[ri, k] = pk / vs
            F[rdi, k] = (dp - pk / vs) / vs
    rn = 0.0
    for a in range(n):
        acc = F[rv, a] - F[F_V0, a]
        for b in range(n):
            acc += z[a, b] * F[ri, b]
        F[rr, a] = acc
        if abs(acc) > rn:
            rn = abs(acc)
    return rn


@njit(cache=True)
def scratch_sizes(n, mb, ns, max_outer):
    """(float, int, bool) lengths of the scratch a solve of ``n`` elements (trains + WESS)
    needs (:func:`_solve_core`, :func:`_newton`)."""
    m = n + 1
    # F, vbus, isub; zloc, the groups' ca, cb, Y_B; z; geff, v0b, c; _newton's jac, rhs
    # and _structured_step's
    nf = (NROW_F * n + mb + ns + n * n + 2 * n + mb * mb + n * n + ns + 2 * mb
          + m * m + m + 3 * n + mb + mb * mb + n * n + 3 * n)
    # I; the groups' order, starts and busbars, the sort key (_group)
    ni = NROW_I * n + 5 * n + 1
    nb = 2 * ns + (max_outer + 1) * ns
    return nf, ni, nb


@njit(cache=True)
def _pack_solve(bus_x, slot_ia, slot_ib, slot_x0, slot_sign, slot_inv_len, tracks, r_own,
                r_common, y_cond, sub_bus, g, e, reversible, wess_bus, wess_vd, wess_vc, vmax,
                vcl, vmin_net, tol_v, tol_p, max_iter, max_outer, zb_all, v0b_all, line_start,
                line_end, island_lo, island_hi):
    """The constants :func:`_solve_core` reads, packed as power.network.Network packs them
    for :func:`tick_solve` (``cf``, ``ci``, ``mats``: the layout above tick_solve; the
    ledger's and the WESS update's constants at the end of ``cf`` are not packed)."""
    mb = bus_x.shape[0]
    ns = g.shape[0]
    nw = wess_bus.shape[0]
    ci = np.empty(NI_HEAD + 2 * (mb + 1) + 2 * ns + nw, np.int64)
    ci[0] = tracks
    ci[1] = max_iter
    ci[2] = max_outer
    ci[3] = mb
    ci[4] = ns
    ci[5] = nw
    o = NI_HEAD
    for a in range(mb + 1):
        ci[o + a] = slot_ia[a]
        ci[o + mb + 1 + a] = slot_ib[a]
    o += 2 * (mb + 1)
    for k in range(ns):
        ci[o + k] = sub_bus[k]
        ci[o + ns + k] = 1 if reversible[k] else 0
    o += 2 * ns
    for q in range(nw):
        ci[o + q] = wess_bus[q]
    cf = np.empty(NF_HEAD + mb + 3 * (mb + 1) + 2 * ns + mb + 2 * nw)
    cf[0] = r_own
    cf[1] = r_common
    cf[2] = vmax
    cf[3] = vcl
    cf[4] = vmin_net
    cf[5] = tol_v
    cf[6] = tol_p
    cf[7] = line_start
    cf[8] = line_end
    cf[9] = island_lo
    cf[10] = island_hi
    o = NF_HEAD
    for a in range(mb):
        cf[o + a] = bus_x[a]
    o += mb
    for a in range(mb + 1):
        cf[o + a] = slot_x0[a]
        cf[o + mb + 1 + a] = slot_sign[a]
        cf[o + 2 * (mb + 1) + a] = slot_inv_len[a]
    o += 3 * (mb + 1)
    for k in range(ns):
        cf[o + k] = g[k]
        cf[o + ns + k] = e[k]
    o += 2 * ns
    for a in range(mb):
        cf[o + a] = v0b_all[a]
    o += mb
    for q in range(nw):
        cf[o + q] = wess_vd[q]
        cf[o + nw + q] = wess_vc[q]
    mats = np.empty((2, mb, mb))
    mats[0] = y_cond
    mats[1] = zb_all
    return cf, ci, mats


@njit(cache=True)
def solve_kernel(track, xpos, preq_in, prate_in, imax_in, vcut_in, ntr, bus_x, slot_ia, slot_ib,
                 slot_x0, slot_sign, slot_inv_len, tracks, r_own, r_common, y_cond, sub_bus, g,
                 e, reversible, wess_bus, wess_vd, wess_vc, pc, pd, vmax, vcl, vmin_net, tol_v,
                 tol_p, max_iter, max_outer,
                 zb_all, v0b_all, line_start, line_end, island_lo, island_hi,
                 warm, v_w, i_w, st_w, cond_w, ckey, czb, cv0b):
    """:func:`_solve_core` with a scratch of its own. Returns (status, v, i, st, vbus, isub,
    conducting, iterations, elem, resid); see _solve_core for ``status``, ``elem`` and
    ``resid``."""
    cf, ci, mats = _pack_solve(bus_x, slot_ia, slot_ib, slot_x0, slot_sign, slot_inv_len,
                               tracks, r_own, r_common, y_cond, sub_bus, g, e, reversible,
                               wess_bus, wess_vd, wess_vc, vmax, vcl, vmin_net, tol_v, tol_p,
                               max_iter, max_outer, zb_all, v0b_all, line_start, line_end,
                               island_lo, island_hi)
    n = ntr + wess_bus.shape[0]
    mb = bus_x.shape[0]
    ns = g.shape[0]
    nw = wess_bus.shape[0]
    nf, ni, nb = scratch_sizes(n, mb, ns, max_outer)
    fw = np.empty(nf + 2 * nw)
    iw = np.empty(ni, np.int64)
    bw = np.empty(nb, np.bool_)
    for q in range(nw):
        fw[nf + q] = pc[q]
        fw[nf + nw + q] = pd[q]
    # the warm start as tick_solve's work area holds it
    m = v_w.shape[0]
    wf = np.empty((2, m))
    wi = np.empty((1, m), np.int64)
    for k in range(m):
        wf[0, k] = v_w[k]
        wf[1, k] = i_w[k]
        wi[0, k] = st_w[k]
    wb = np.empty((2, ns), np.bool_)
    for k in range(ns):
        wb[1, k] = cond_w[k]
    for _ in range(czb.shape[0] + 1):
        status, its, elem, resid, cur = _solve_core(
            cf, ci, mats, track, xpos, preq_in, prate_in, imax_in, vcut_in, ntr, nf, warm, wf,
            wi, wb, ckey, czb, cv0b, fw, iw, bw)
        if status != 7:
            break
        bus_fill(cf, ci, mats, bw, elem, ckey, czb, cv0b)
    if status == 5:
        return (5, np.zeros(0), np.zeros(0), np.zeros(0, np.int64), np.zeros(mb),
                np.zeros(ns), np.ones(ns, np.bool_), 0, elem, 0.0)
    o = R_BUS * n
    return (status, fw[R_V * n:R_V * n + n], fw[R_I * n:R_I * n + n],
            iw[R_ST * n:R_ST * n + n], fw[o:o + mb], fw[o + mb:o + mb + ns],
            bw[cur * ns:cur * ns + ns], its, elem, resid)




@njit(cache=True, _nrt=False)
def _solve_core(cf, ci, mats, track, xpos, preq_in, prate_in, imax_in, vcut_in, ntr, opw, warm,
                wf, wi, wb, ckey, czb, cv0b, fw, iw, bw):
    """The solve (see :func:`solve_kernel`) of the network packed in ``cf``, ``ci``, ``mats``
    (the layout above :func:`tick_solve`) on the scratch ``fw``, ``iw``, ``bw`` (float, int,
    bool; at least :func:`scratch_sizes` long: the caller's): a coupled day solves ~100k
    small snapshots, and their thirty-odd arrays made and freed per solve were a third of
    it; so were the views of the constants and the arrays passed and returned (each view a
    reference count up and down), hence packed constants and results at known places.

    Returns (status, iterations, elem, resid, cur); the solution is in the scratch (R_V,
    R_I, R_ST, R_BUS; the rectifiers conducting in ``bw[cur ns:(cur + 1) ns]``).

    ``ckey``, ``czb``, ``cv0b``: the network's cache of rectifier patterns (see
    :func:`_bus_find`; compiled without reference counting, the solve makes no arrays: a
    pattern not in the cache ends it with status 7, the caller fills it, :func:`bus_fill`,
    and solves again). ``fw[opw:opw + nw]``,
    ``fw[opw + nw:opw + 2 nw]``: the WESS charge and discharge limits [W] (after the solve's
    scratch).

    ``warm``: start from a previous solution of the same elements (voltages ``wf[0]`` [V],
    currents ``wf[1]`` [A], states ``wi[0]`` 0..4) and its rectifier pattern ``wb[1]``
    instead of every rectifier conducting at no load (an island's pattern: the cold start).

    status 0 = converged; 1 = Newton not converged; 2 = singular Jacobian;
    5 = bad input (elem = the train);
    4 = rectifier passes exhausted (elem = a substation still changing, resid = its
    busbar voltage); 7 = a rectifier pattern not in the cache (elem = its place in ``bw``).
    """
    tracks, max_iter, max_outer, mb, ns, nw = ci[0], ci[1], ci[2], ci[3], ci[4], ci[5]
    words = bus_words(ns)
    oia = NI_HEAD                  # slot_ia (mb + 1), slot_ib (mb + 1)
    oib = oia + mb + 1
    osb = oib + mb + 1             # sub_bus (ns), reversible (ns), wess_bus (nw)
    orv = osb + ns
    owb = orv + ns
    r_own, r_common, vmax, vcl, vmin_net = cf[0], cf[1], cf[2], cf[3], cf[4]
    tol_v, tol_p, line_start, line_end = cf[5], cf[6], cf[7], cf[8]
    island_lo, island_hi = cf[9], cf[10]
    obx = NF_HEAD                  # bus_x (mb), slot_x0, slot_sign, slot_inv_len (mb + 1)
    ox0 = obx + mb
    osg = ox0 + mb + 1
    oil = osg + mb + 1
    og = oil + mb + 1              # g, e (ns), v0b_all (mb), wess_vd, wess_vc (nw)
    oe = og + ns
    ov0 = oe + ns
    ovd = ov0 + mb
    ovc = ovd + nw
    n = ntr + nw
    for k in range(ntr):
        vc = vcut_in[k]
        if (track[k] < 0 or track[k] >= tracks or not (xpos[k] >= line_start)
                or not (xpos[k] <= line_end) or not np.isfinite(preq_in[k])
                or not (imax_in[k] > 0.0) or (vc == vc and not (0.0 <= vc < vcl))):
            return 5, 0, k, 0.0, 0
    # the per-element arrays as rows of the scratch (F_*, I_*: a small solve spent ~2 us in
    # sixty allocations, then ~1 us in the reference counts of sixty views)
    F = fw[0:NROW_F * n].reshape((NROW_F, n))
    I = iw[0:NROW_I * n].reshape((NROW_I, n))
    of = NROW_F * n + mb + ns      # (R_BUS: vbus, isub)
    oi = NROW_I * n
    for k in range(n):
        I[I_KIND, k] = 0
        F[F_PREQ, k] = 0.0
        F[F_PLO, k] = 0.0
        F[F_PHI, k] = 0.0
        F[F_VMIN, k] = vmin_net      # traction power zero here [V]
        F[F_IMAX, k] = np.inf        # line-current limit [A]
        F[F_I, k] = 0.0
    for k in range(ntr):
        # the slot: np.searchsorted(bus_x, x, side="right") (xpos is finite: checked above)
        lo = 0
        hi = mb
        while lo < hi:
            mid = (lo + hi) // 2
            if cf[obx + mid] <= xpos[k]:
                lo = mid + 1
            else:
                hi = mid
        s = lo
        I[I_IA, k] = ci[oia + s]
        I[I_IB, k] = ci[oib + s]
        F[F_U, k] = (xpos[k] - cf[ox0 + s]) * cf[osg + s]
        F[F_INVL, k] = cf[oil + s]
        F[F_WB, k] = F[F_U, k] * F[F_INVL, k]
        F[F_WA, k] = 1.0 - F[F_WB, k]
        I[I_SEG, k] = s * tracks + track[k]
        I[I_SLOT, k] = s
        if preq_in[k] < 0.0:
            I[I_KIND, k] = 1
            F[F_PLO, k] = preq_in[k]
            F[F_VA, k] = vmax
        else:
            F[F_PREQ, k] = preq_in[k]
            F[F_PHI, k] = prate_in[k] if prate_in[k] > preq_in[k] else preq_in[k]
            if vcut_in[k] == vcut_in[k]:        # nan: the network's min_voltage_v
                F[F_VMIN, k] = vcut_in[k]
            F[F_IMAX, k] = imax_in[k]
            F[F_VA, k] = -np.inf
        F[F_VB, k] = np.inf
    for q in range(nw):
        k = ntr + q
        I[I_IA, k] = ci[owb + q]
        I[I_IB, k] = ci[owb + q]
        F[F_WA, k] = 1.0
        F[F_WB, k] = 0.0
        F[F_U, k] = 0.0
        F[F_INVL, k] = 0.0
        I[I_SEG, k] = -1 - q
        I[I_KIND, k] = 1
        F[F_PLO, k] = -fw[opw + nw + q]
        F[F_PHI, k] = fw[opw + q]
        F[F_VA, k] = cf[ovd + q] if fw[opw + nw + q] > 0.0 else -np.inf
        F[F_VB, k] = cf[ovc + q] if fw[opw + q] > 0.0 else np.inf
    for k in range(n):
        F[F_INVDV, k] = 1.0 / (vcl - F[F_VMIN, k])
    zloc = fw[of:of + n * n].reshape((n, n))
    of += n * n
    zloc[:, :] = 0.0
    for a in range(ntr):
        for b in range(ntr):
            # own conductor of the same track's chain; the cross-bonded return (r_common)
            # is shared by every track's chain of the same slot
            if I[I_SLOT, a] == I[I_SLOT, b]:
                umin = F[F_U, a] if F[F_U, a] < F[F_U, b] else F[F_U, b]
                umax = F[F_U, a] if F[F_U, a] > F[F_U, b] else F[F_U, b]
                gg = umin * (1.0 - umax * F[F_INVL, a])
                zloc[a, b] = ((r_own + r_common) * gg if I[I_SEG, a] == I[I_SEG, b]
                              else r_common * gg)
    # elements grouped by slot (trains of one chain, all tracks; each WESS alone): Z_loc is
    # block diagonal in these groups, each group loads two busbars (see _structured_solve)
    structured = n >= STRUCTURED_FROM
    ng = 0
    ofs = of                       # the groups' (see _structured_step)
    ois = oi
    if structured:
        ng = _group(F, I, ntr, nw, mb, fw, iw, ofs, ois)
        of += 2 * n + mb * mb
        oi += 5 * n + 1
    if warm:
        any_on = False
        all_on = True
        for k in range(ns):
            if wb[1, k]:
                any_on = True
            else:
                all_on = False
        warm = any_on
        warm_zb = warm and not all_on      # all on: the precomputed Z_B
    else:
        warm_zb = False
    for k in range(ns):
        bw[k] = wb[1, k] if warm else True
    cur = 0                            # conducting: bw[0:ns] (0) or bw[ns:2 ns] (1)
    oc = 0                             # (cur ns)
    osn = 2 * ns                       # the patterns seen, (max_outer + 1) x ns
    nseen = 0
    single = False
    was_island = False
    entries = 0
    by_wess = False
    last = -1
    lastv = 0.0
    z = fw[of:of + n * n].reshape((n, n))
    of += n * n
    ovb = R_BUS * n                # vbus (mb), isub (ns)
    osu = ovb + mb
    oge = of                       # geff (ns), v0b, c (mb each)
    ov0b = oge + ns
    occ = ov0b + mb
    of = occ + mb
    for k in range(ns):
        fw[osu + k] = 0.0
        fw[oge + k] = 0.0
    total = 0
    vref = 0.0
    iscale = 1000.0                # [Ohm] weight of an island's KCL: |sum I| <= tol_v / 1000
    for outer in range(max_outer):
        if outer == 0 and not warm_zb:     # all rectifiers conducting: precomputed
            zb = mats[1]
            island = False
            for a in range(mb):
                fw[ov0b + a] = cf[ov0 + a]
            for k in range(ns):
                fw[oge + k] = cf[og + k]
        else:                     # (outer 0: the previous solution's pattern)
            slot = _bus_find(bw, oc, ns, ckey, words)
            if slot < 0:
                # not in the cache: the caller fills it (bus_fill) and solves again
                return 7, total, oc, 0.0, cur
            zb = czb[slot]
            island = True
            for k in range(ns):
                if bw[oc + k]:
                    island = False
                    fw[oge + k] = cf[og + k]
                else:
                    fw[oge + k] = 0.0
            for a in range(mb):
                fw[ov0b + a] = cv0b[slot, a]
        if island:
            for a in range(mb):
                fw[ov0b + a] = vref
        elif structured:
            # the busbar admittance matrix of this pattern: Z_B^-1 (see _structured_solve)
            ybus = fw[ofs + 2 * n:ofs + 2 * n + mb * mb].reshape((mb, mb))
            for a in range(mb):
                for b in range(mb):
                    ybus[a, b] = mats[0, a, b]
            for k in range(ns):
                ybus[ci[osb + k], ci[osb + k]] += fw[oge + k]
        for a in range(n):
            wa, wb, pa, qa = F[F_WA, a], F[F_WB, a], I[I_IA, a], I[I_IB, a]
            F[F_V0, a] = wa * fw[ov0b + pa] + wb * fw[ov0b + qa]
            for b in range(a, n):
                pb, qb = I[I_IA, b], I[I_IB, b]
                zz = (wa * (F[F_WA, b] * zb[pa, pb] + F[F_WB, b] * zb[pa, qb])
                      + wb * (F[F_WA, b] * zb[qa, pb] + F[F_WB, b] * zb[qa, qb]))
                zz += zloc[a, b]
                z[a, b] = zz
                z[b, a] = zz
        if outer == 0 and warm:
            _warm_start(F, I, wf, wi)
        elif outer == 0:
            for k in range(n):
                F[F_X, k] = F[F_V0, k]
                if I[I_KIND, k] == 0:
                    I[I_ST, k] = 2
                elif F[F_V0, k] < F[F_VA, k]:
                    I[I_ST, k] = 0
                elif F[F_V0, k] > F[F_VB, k]:
                    I[I_ST, k] = 4
                else:
                    I[I_ST, k] = 2
        if island and not was_island:
            # entering an island (every rectifier blocked): start from its physical branch
            # (see power.network.Network._island_start); each further entry tries the
            # other start
            surplus = 0.0
            for k in range(ntr):
                surplus -= preq_in[k]
            room = 0.0
            for q in range(nw):
                if fw[opw + q] > 0.0:
                    room += fw[opw + q]
            by_wess = (room > 0.0 and surplus <= room) != (entries % 2 == 1)
            entries += 1
            vref = _island_start(F, I, fw[opw:opw + nw], cf[ovc:ovc + nw], ntr, vmax, by_wess)
        was_island = island
        # an island may have no solution (a deficit only the blocked rectifiers can
        # supply): after ISLAND_GIVE_UP iterations the rectifier test is made on the
        # unconverged iterate, and the pass is finished only if it changes nothing
        give_up = ISLAND_GIVE_UP if island and outer + 1 < max_outer else -1
        alt = island
        while True:
            status, its, vref, worst, resid = _newton(
                z, F, I, tol_v, tol_p, max_iter, island, vref, iscale, give_up, island_lo,
                island_hi, zloc, mb, ng, fw, iw, ofs, ois, of)
            if status != 0 and status != 3:
                return status, total + its, worst, resid, cur
            total += its
            # rectifier diodes: busbar voltages from the currents
            for a in range(mb):
                fw[occ + a] = 0.0
            for k in range(n):
                fw[occ + I[I_IA, k]] += F[F_WA, k] * F[F_I, k]
                fw[occ + I[I_IB, k]] += F[F_WB, k] * F[F_I, k]
            # (V_B = V0_B - Z_B c, column by column, skipping the busbars that carry no
            # element, c = 0: each V_B[a] is the same sum in the same order)
            for a in range(mb):
                fw[ovb + a] = vref if island else fw[ov0b + a]
            for b in range(mb):
                cb_ = fw[occ + b]
                if cb_ != 0.0:
                    for a in range(mb):
                        fw[ovb + a] -= zb[a, b] * cb_
            change = False
            for k in range(ns):
                vs = fw[ovb + ci[osb + k]]
                ek = cf[oe + k]
                if bw[oc + k] and ci[orv + k] == 0 and vs > ek + tol_v:
                    change = True
                elif (not bw[oc + k]) and vs < ek - tol_v:
                    change = True
            if status == 0 or change:
                break
            if alt:
                alt = False
                by_wess = not by_wess
                vref = _island_start(F, I, fw[opw:opw + nw], cf[ovc:ovc + nw], ntr, vmax, by_wess)
            else:
                give_up = -1
        if island:
            for a in range(mb):
                fw[ov0b + a] = vref
            for a in range(n):
                F[F_V0, a] = vref
        vref = fw[ovb + 0]
        if not change:
            for k in range(ns):
                fw[osu + k] = fw[oge + k] * (cf[oe + k] - fw[ovb + ci[osb + k]])
            # node voltages from the linear map (exact Kirchhoff for these currents)
            for a in range(n):
                acc = F[F_V0, a]
                for b in range(n):
                    acc -= z[a, b] * F[F_I, b]
                F[F_V, a] = acc
            return 0, total, -1, 0.0, cur
        on = ns - oc                   # the next pattern's (the other half)
        for k in range(ns):
            bw[osn + nseen * ns + k] = bw[oc + k]
            bw[on + k] = bw[oc + k]
        nseen += 1
        first = -1
        for k in range(ns):
            vs = fw[ovb + ci[osb + k]]
            ek = cf[oe + k]
            if bw[oc + k] and ci[orv + k] == 0 and vs > ek + tol_v:
                bw[on + k] = False
                if first < 0:
                    first = k
            elif (not bw[oc + k]) and vs < ek - tol_v:
                bw[on + k] = True
                if first < 0:
                    first = k
        if single or _seen(bw, osn, nseen, on, ns):
            # the all-at-once update cycles: from now on change only the lowest-index
            # violator (Murty's least-index rule, finite for the linear complementarity
            # problem of a P-matrix such as this network's)
            single = True
            for k in range(ns):
                bw[on + k] = bw[oc + k]
            bw[on + first] = not bw[on + first]
        cur = 1 - cur
        oc = on
        last = first
        lastv = fw[ovb + ci[osb + first]]
    return 4, total, last, lastv, cur


@njit(cache=True, _nrt=False)
def _group(F, I, ntr, nw, mb, fw, iw, ofs, ois):
    """The elements grouped by slot (trains of one chain, all tracks; each WESS alone): Z_loc
    is block diagonal in these groups, each group loads two busbars (see _structured_solve).
    Writes the arrays of :func:`_structured_step` (ca, cb from ``fw[ofs:]``; the order, the
    groups' starts and busbars from ``iw[ois:]``, a sort key after them); returns the
    number of groups."""
    n = F.shape[1]
    key = iw[ois + 4 * n + 1:ois + 5 * n + 1]
    for k in range(ntr):
        key[k] = I[I_SLOT, k]
    for q in range(nw):
        key[ntr + q] = mb + 1 + q
    gorder = iw[ois:ois + n]
    # np.argsort(key, kind="mergesort") (stable) by insertion: no array made, and the keys
    # (the trains' slots in the roster's order) come nearly sorted
    for a in range(n):
        k = a
        while k > 0 and key[gorder[k - 1]] > key[a]:
            gorder[k] = gorder[k - 1]
            k -= 1
        gorder[k] = a
    gstart = iw[ois + n:ois + 2 * n + 1]
    ng = 0
    for a in range(n):
        k = gorder[a]
        if a == 0 or key[k] != key[gorder[a - 1]]:
            gstart[ng] = a
            ng += 1
    gstart[ng] = n
    # each group's two busbars after its starts
    gia = iw[ois + n + ng + 1:ois + n + 2 * ng + 1]
    gib = iw[ois + n + 2 * ng + 1:ois + n + 3 * ng + 1]
    for q in range(ng):
        k = gorder[gstart[q]]
        gia[q] = I[I_IA, k]
        gib[q] = I[I_IB, k]
    # each element's share of its group's two busbars (one busbar: all in ca)
    ca = fw[ofs:ofs + n]
    cb = fw[ofs + n:ofs + 2 * n]
    for k in range(n):
        if I[I_IA, k] == I[I_IB, k]:
            ca[k] = F[F_WA, k] + F[F_WB, k]
            cb[k] = 0.0
        else:
            ca[k] = F[F_WA, k]
            cb[k] = F[F_WB, k]
    return ng


@njit(cache=True, _nrt=False)
def _island_start(F, I, pc, wess_vc, ntr, vmax, by_wess):
    """Set the island start in ``F[F_X]``, ``I[I_ST]``; returns V_ref (see
    power.network.Network._island_start)."""
    nw = pc.shape[0]
    vlow = np.inf
    for q in range(nw):
        if pc[q] > 0.0 and wess_vc[q] < vlow:
            vlow = wess_vc[q]
    if vlow == np.inf:
        by_wess = False
    vref = vlow if by_wess else vmax
    for k in range(ntr):
        if I[I_KIND, k] == 1:
            if by_wess:
                F[F_X, k] = vref
                I[I_ST, k] = 0
            else:
                F[F_X, k] = 0.5 * F[F_PLO, k] / vmax    # a current inside the clamp's band
                I[I_ST, k] = 1
    for q in range(nw):
        if pc[q] > 0.0:
            k = ntr + q
            if by_wess:
                F[F_X, k] = 0.5 * pc[q] / wess_vc[q]
                I[I_ST, k] = 3
            else:
                F[F_X, k] = vmax
                I[I_ST, k] = 4
    return vref


@njit(cache=True, _nrt=False)
def _residual(F, I, z, rx, rv, ri, rdi, rr, island, vref, iscale):
    n = F.shape[1]
    if island:
        for a in range(n):
            F[F_V0, a] = vref
    rn = _evaluate(F, I, z, rx, rv, ri, rdi, rr)
    s = 0.0
    if island:
        for a in range(n):
            s += F[ri, a]
        if abs(s) * iscale > rn:
            rn = abs(s) * iscale
    return rn, s


@njit(cache=True, _nrt=False)
def _newton(z, F, I, tol_v, tol_p, max_iter, island, vref, iscale, give_up, island_lo,
            island_hi, zloc, mb, ng, fw, iw, ofs, ois, ow0):
    """Newton with active sets on (1); in an island the extra unknown is V_ref and the
    extra equation is the island's KCL, sum(I) = 0.  Returns (status, its, vref, k, res);
    status 3: given up after ``give_up`` (>= 0) iterations (see power.solver.newton, also
    for the island restart band ``island_lo``, ``island_hi``).

    The elements' rows ``F``, ``I`` (F_*, I_*: _solve_core's); ``ng`` > 0: the Newton step
    by _structured_solve over ``ng`` groups (see STRUCTURED_FROM; their arrays in the
    scratch ``fw`` from ``ofs`` and ``iw`` from ``ois``, see :func:`_structured_step`);
    ``fw[ow0:]``: this function's scratch (see scratch_sizes). (Rows and offsets, not an
    array each: every view made costs a reference count up and down, and a small solve
    made some sixty.)"""
    n = F.shape[1]
    m = n + 1 if island else n
    jac = fw[ow0:ow0 + m * m].reshape((m, m))
    rhs = fw[ow0 + m * m:ow0 + m * m + m]
    ows = ow0 + m * m + m              # _structured_step's
    odx = ows                          # where the Newton step is
    structured = ng > 0
    rn, s = _residual(F, I, z, F_X, F_V, F_I, F_DI, F_R, island, vref, iscale)
    its = 0
    n_changes = 0
    restarted = False
    stepped = False
    cold = False           # restarted cold after a stall (see power.solver.STALL_AFTER)
    best_rn = rn           # the best residual since the last halving
    since = 0
    det_sign = 1.0
    while True:
        changed = False
        # fast mode: update every element's state at every iterate; after SAFE_AFTER
        # updates (a cycling active set) only at converged iterates, one element at a time
        safe = n_changes >= SAFE_AFTER
        # clamps are added all at once, but released one per iteration (the one furthest
        # outside its power band): releasing two clamps that fight each other at once can
        # throw the iteration onto a branch with no solution
        best = -1
        best_ex = 0.0
        best_ns = 0
        best_down = False
        for k in range(n):
            if I[I_KIND, k] == 0 or (safe and (changed or rn > tol_v)):
                continue
            sk = I[I_ST, k]
            ns_ = sk
            ex = 0.0
            if sk == 0:
                if F[F_V, k] > F[F_VA, k] + tol_v:
                    ns_ = 1
            elif sk == 2:
                if F[F_V, k] < F[F_VA, k] - tol_v:
                    ns_ = 1
                elif F[F_V, k] > F[F_VB, k] + tol_v:
                    ns_ = 3
            elif sk == 4:
                if F[F_V, k] < F[F_VB, k] - tol_v:
                    ns_ = 3
            elif sk == 1:
                q = F[F_I, k] * F[F_V, k]
                if q < F[F_PLO, k] - tol_p:
                    ns_ = 0
                    ex = F[F_PLO, k] - q
                elif q > tol_p:
                    ns_ = 2
                    ex = q
            else:
                q = F[F_I, k] * F[F_V, k]
                if q < -tol_p:
                    ns_ = 2
                    ex = -q
                elif q > F[F_PHI, k] + tol_p:
                    ns_ = 4
                    ex = q - F[F_PHI, k]
            if ns_ != sk:
                if sk == 1 or sk == 3:
                    # over-suppliers (released down) before over-absorbers (up), see
                    # RELEASE ORDER in power.solver
                    down = ns_ < sk and not island
                    if down and not best_down:
                        best_ex = 0.0
                    if (down or not best_down) and ex > best_ex:
                        best_down = down
                        best_ex = ex
                        best = k
                        best_ns = ns_
                else:
                    F[F_X, k] = F[F_I, k]
                    I[I_ST, k] = ns_
                    changed = True
        if best >= 0 and not (safe and changed) and (rn <= RELEASE_TOL_V or not island):
            F[F_X, best] = F[F_V, best]
            I[I_ST, best] = best_ns
            changed = True
        if changed:
            n_changes += 1
            rn, s = _residual(F, I, z, F_X, F_V, F_I, F_DI, F_R, island, vref, iscale)
        if (not changed) and rn <= tol_v:
            if island or cold or det_sign > 0.0:
                return 0, its, vref, -1, 0.0
            # converged onto the low-voltage branch (det J < 0, see power.solver.LOW_BRANCH):
            # restart once from the no-load voltages
            cold = True
            _cold_start(F, I)
            rn, s = _residual(F, I, z, F_X, F_V, F_I, F_DI, F_R, island, vref, iscale)
            best_rn = rn
            since = 0
            n_changes = 0
            det_sign = 1.0
            continue
        if give_up >= 0 and its >= give_up:
            return 3, its, vref, -1, 0.0
        if its >= max_iter:
            worst = 0
            for k in range(n):
                if abs(F[F_R, k]) > abs(F[F_R, worst]):
                    worst = k
            return 1, its, vref, worst, F[F_R, worst]
        its += 1
        if structured and not island:
            info, det_sign = _structured_step(F, I, zloc, mb, ng, fw, iw, ofs, ois, ows)
            odx = ows                  # the step dx in fw[odx:]
        else:
            info = 1
        for a in range(n if info != 0 else 0):
            for b in range(n):
                jac[a, b] = z[a, b] * F[F_DI, b]
            if not (I[I_ST, a] == 1 or I[I_ST, a] == 3):
                jac[a, a] += 1.0
            else:
                jac[a, a] += CLAMP_DROOP_OHM
            rhs[a] = F[F_R, a]
        if info != 0:
            if island:
                for a in range(n):
                    jac[a, n] = -1.0
                    jac[n, a] = F[F_DI, a] * iscale
                jac[n, n] = 0.0
                rhs[n] = s * iscale
            info, det_sign = _lu_into(jac, rhs)
            odx = ow0 + m * m          # (rhs)
            if info != 0:
                return 2, its, vref, min(info - 1, n - 1), np.nan
        # line search on max|R|, an island's KCL weighted by MERIT_KCL_OHM
        m0 = 0.0
        for k in range(n):
            if abs(F[F_R, k]) > m0:
                m0 = abs(F[F_R, k])
        if island and abs(s) * MERIT_KCL_OHM > m0:
            m0 = abs(s) * MERIT_KCL_OHM
        step = 1.0
        rnt = 0.0
        st_ = 0.0
        vreft = vref
        for _ in range(30):
            for k in range(n):
                xv = F[F_X, k] - step * fw[odx + k]
                if not (I[I_ST, k] == 1 or I[I_ST, k] == 3):
                    if xv < V_FLOOR:
                        xv = V_FLOOR
                F[F_XT, k] = xv
            if island:
                vreft = vref - step * fw[odx + n]
            rnt, st_ = _residual(F, I, z, F_XT, F_VT, F_IT, F_DIT, F_RT, island, vreft,
                                 iscale)
            mt = 0.0
            for k in range(n):
                if abs(F[F_RT, k]) > mt:
                    mt = abs(F[F_RT, k])
            if island and abs(st_) * MERIT_KCL_OHM > mt:
                mt = abs(st_) * MERIT_KCL_OHM
            if mt < m0 or rnt <= tol_v:
                break
            step *= 0.5
        for k in range(n):
            F[F_X, k] = F[F_XT, k]
            F[F_V, k] = F[F_VT, k]
            F[F_I, k] = F[F_IT, k]
            F[F_DI, k] = F[F_DIT, k]
            F[F_R, k] = F[F_RT, k]
        vref = vreft
        rn = rnt
        s = st_
        if changed or rn < STALL_FACTOR * best_rn:
            best_rn = rn
            since = 0
        else:
            since += 1
        if (not island) and (not cold) and since >= STALL_AFTER and rn > tol_v:
            # stuck at a kink off the solution: restart once from the no-load voltages
            # of this conduction pattern, in the states they imply
            cold = True
            _cold_start(F, I)
            det_sign = 1.0
            rn, s = _residual(F, I, z, F_X, F_V, F_I, F_DI, F_R, island, vref, iscale)
            best_rn = rn
            since = 0
            n_changes = 0
            continue
        runaway = island and vref > island_hi and s > 0.0
        if island and (not stepped) and (runaway or n_changes >= STEP_DOWN_AFTER):
            # a deficit island (sum I > 0) running off to infinite voltage, or an island
            # active set still cycling: once per pass, step the WESS at their charge limit
            # back onto their thresholds (see power.solver.STEP_DOWN_AFTER)
            vhold = np.inf
            for k in range(n):
                if I[I_KIND, k] == 1 and I[I_ST, k] == 4 and F[F_VB, k] < vhold:
                    vhold = F[F_VB, k]
            if vhold < np.inf:
                stepped = True
                for k in range(n):
                    if I[I_KIND, k] == 1 and I[I_ST, k] == 4:
                        I[I_ST, k] = 3
                        F[F_X, k] = F[F_I, k]
                    elif not (I[I_ST, k] == 1 or I[I_ST, k] == 3):
                        F[F_X, k] = vhold
                vref = vhold
                rn, s = _residual(F, I, z, F_X, F_V, F_I, F_DI, F_R, island, vref, iscale)
                n_changes = 0
                continue
        if runaway:
            # then restart low (see power.solver.newton)
            for k in range(n):
                F[F_X, k] = island_lo
                if I[I_KIND, k] == 0:
                    I[I_ST, k] = 2
                elif island_lo < F[F_VA, k]:
                    I[I_ST, k] = 0
                elif island_lo > F[F_VB, k]:
                    I[I_ST, k] = 4
                else:
                    I[I_ST, k] = 2
            vref = island_lo
            rn, s = _residual(F, I, z, F_X, F_V, F_I, F_DI, F_R, island, vref, iscale)
            if restarted and give_up >= 0:
                return 3, its, vref, -1, 0.0
            restarted = True
            n_changes = 0


@njit(cache=True, _nrt=False)
def _lu_multi(a, b, g):
    """Solve the leading g x g block of ``a`` for the g x 3 right-hand sides ``b`` in place
    (partial pivoting); returns (info, sign of det)."""
    sign = 1.0
    for c in range(g):
        piv = c
        best = abs(a[c, c])
        for r in range(c + 1, g):
            if abs(a[r, c]) > best:
                best = abs(a[r, c])
                piv = r
        if best == 0.0:
            return c + 1, 0.0
        if piv != c:
            sign = -sign
            for k in range(c, g):
                t = a[c, k]; a[c, k] = a[piv, k]; a[piv, k] = t
            for k in range(3):
                t = b[c, k]; b[c, k] = b[piv, k]; b[piv, k] = t
        if a[c, c] < 0.0:
            sign = -sign
        d = 1.0 / a[c, c]
        for r in range(c + 1, g):
            f = a[r, c] * d
            if f != 0.0:
                for k in range(c + 1, g):
                    a[r, k] -= f * a[c, k]
                for k in range(3):
                    b[r, k] -= f * b[c, k]
    for r in range(g - 1, -1, -1):
        for k in range(3):
            acc = b[r, k]
            for q in range(r + 1, g):
                acc -= a[r, q] * b[q, k]
            b[r, k] = acc / a[r, r]
    return 0, sign


@njit(cache=True, _nrt=False)
def _structured_step(F, I, zloc, mb, ng, fw, iw, ofs, ois, ow):
    """:func:`_structured_solve` on the arrays _solve_core grouped (``fw[ofs:]``: ca, cb (n
    each), Y_B (mb x mb); ``iw[ois:]``: the order (n), the groups' starts (ng + 1) and their
    two busbars (ng each)) with its work arrays from ``fw[ow:]``; returns (info, sign), the
    step in ``fw[ow:ow + n]``."""
    n = F.shape[1]
    ca = fw[ofs:ofs + n]
    cb = fw[ofs + n:ofs + 2 * n]
    ybus = fw[ofs + 2 * n:ofs + 2 * n + mb * mb].reshape((mb, mb))
    gorder = iw[ois:ois + n]
    gstart = iw[ois + n:ois + n + ng + 1]
    gia = iw[ois + n + ng + 1:ois + n + 2 * ng + 1]
    gib = iw[ois + n + 2 * ng + 1:ois + n + 3 * ng + 1]
    y = fw[ow:ow + n]
    qa = fw[ow + n:ow + 2 * n]
    qb = fw[ow + 2 * n:ow + 3 * n]
    ow += 3 * n
    rb = fw[ow:ow + mb]
    ow += mb
    cap = fw[ow:ow + mb * mb].reshape((mb, mb))
    ow += mb * mb
    blk = fw[ow:ow + n * n].reshape((n, n))
    ow += n * n
    rhs = fw[ow:ow + 3 * n].reshape((n, 3))
    return _structured_solve(F[F_DI], I[I_ST], F[F_R], zloc, ybus, gorder, gstart, gia, gib, ca,
                             cb, y, qa, qb, cap, rb, blk, rhs)


@njit(cache=True, _nrt=False)
def _structured_solve(di, st, r, zloc, ybus, gorder, gstart, gia, gib, ca, cb, y, qa, qb, cap,
                      rb, blk, rhs):
    """The Newton step J dx = r without forming J (a rectifier conducting).

    J = D + Z diag(dI) with Z = W Z_B W^T + Z_loc (see power.solver, (2)) is A + W Z_B V with
    A = D + Z_loc diag(dI) block diagonal (one block per slot, ``gorder``/``gstart``) and
    V = W^T diag(dI).  Woodbury: dx = y - Q (Y_B + V Q)^-1 V y with y = A^-1 r, Q = A^-1 W and
    Y_B = Z_B^-1 the busbar admittance matrix; every block loads at most two busbars, so the
    cost is the blocks plus one mb x mb solve instead of an n x n one.  det J has the sign of
    det(A) det(Y_B + V Q) (det Z_B > 0).  Returns (info, sign), dx in ``y``; info != 0: use
    the dense solve."""
    mb = ybus.shape[0]
    for a in range(mb):
        rb[a] = 0.0
        for b in range(mb):
            cap[a, b] = ybus[a, b]
    sign = 1.0
    for g in range(gstart.shape[0] - 1):
        m0 = gstart[g]
        gg = gstart[g + 1] - m0
        for a in range(gg):
            ka = gorder[m0 + a]
            for b in range(gg):
                kb = gorder[m0 + b]
                blk[a, b] = zloc[ka, kb] * di[kb]
            blk[a, a] += CLAMP_DROOP_OHM if (st[ka] == 1 or st[ka] == 3) else 1.0
            rhs[a, 0] = r[ka]
            rhs[a, 1] = ca[ka]
            rhs[a, 2] = cb[ka]
        info, sg = _lu_multi(blk, rhs, gg)
        if info != 0:
            return info, 0.0
        sign *= sg
        p = gia[g]
        q = gib[g]
        saa = sab = sba = sbb = sa = sb = 0.0
        for a in range(gg):
            ka = gorder[m0 + a]
            y[ka] = rhs[a, 0]
            qa[ka] = rhs[a, 1]
            qb[ka] = rhs[a, 2]
            wa_ = ca[ka] * di[ka]
            wb_ = cb[ka] * di[ka]
            saa += wa_ * rhs[a, 1]
            sab += wa_ * rhs[a, 2]
            sba += wb_ * rhs[a, 1]
            sbb += wb_ * rhs[a, 2]
            sa += wa_ * rhs[a, 0]
            sb += wb_ * rhs[a, 0]
        cap[p, p] += saa
        cap[p, q] += sab
        cap[q, p] += sba
        cap[q, q] += sbb
        rb[p] += sa
        rb[q] += sb
    info, sc = _lu_into(cap, rb)
    if info != 0:
        return info, 0.0
    for g in range(gstart.shape[0] - 1):
        p = gia[g]
        q = gib[g]
        for a in range(gstart[g], gstart[g + 1]):
            k = gorder[a]
            y[k] = y[k] - qa[k] * rb[p] - qb[k] * rb[q]
    return 0, sign * sc


@njit(cache=True)
def same_trains(track_a, x_a, track_b, x_b, max_move):
    """Whether two snapshots' trains look like the same ones in the same order: as many, on
    the same tracks, none moved more than ``max_move`` [m]."""
    if track_a.shape[0] != track_b.shape[0]:
        return False
    for k in range(track_a.shape[0]):
        if track_a[k] != track_b[k] or abs(x_a[k] - x_b[k]) > max_move:
            return False
    return True


@njit(cache=True, _nrt=False)
def _warm_start(F, I, wf, wi):
    """Start from a previous solution (voltages ``wf[0]``, currents ``wf[1]``, states
    ``wi[0]``): a clamp that still exists stays clamped at its previous current; every other
    element starts free at its previous voltage, in the state that voltage implies (traction
    trains are always free)."""
    for k in range(F.shape[1]):
        s = wi[0, k]
        if I[I_KIND, k] == 0:
            I[I_ST, k] = 2
            F[F_X, k] = wf[0, k]
        elif (s == 1 and F[F_VA, k] > -np.inf) or (s == 3 and F[F_VB, k] < np.inf):
            I[I_ST, k] = s
            F[F_X, k] = wf[1, k]
        else:
            F[F_X, k] = wf[0, k]
            if wf[0, k] < F[F_VA, k]:
                I[I_ST, k] = 0
            elif wf[0, k] > F[F_VB, k]:
                I[I_ST, k] = 4
            else:
                I[I_ST, k] = 2


@njit(cache=True, _nrt=False)
def _cold_start(F, I):
    """Every element free at its no-load voltage, in the state that voltage implies."""
    for k in range(F.shape[1]):
        F[F_X, k] = F[F_V0, k]
        if I[I_KIND, k] == 0:
            I[I_ST, k] = 2
        elif F[F_V0, k] < F[F_VA, k]:
            I[I_ST, k] = 0
        elif F[F_V0, k] > F[F_VB, k]:
            I[I_ST, k] = 4
        else:
            I[I_ST, k] = 2


@njit(cache=True, _nrt=False)
def _seen(bw, osn, nseen, oc, ns):
    """Whether the pattern ``bw[oc:oc + ns]`` is one of the ``nseen`` at ``bw[osn:]``."""
    for q in range(nseen):
        same = True
        for k in range(ns):
            if bw[osn + q * ns + k] != bw[oc + k]:
                same = False
                break
        if same:
            return True
    return False


@njit(cache=True)
def ledger_terms(req, v, i, n, sub_e, isub, vbus, sub_bus, eta_c, eta_d, r_loss, r_feed):
    """The scalar ledger terms of a snapshot in one pass (see power.results.ledger_terms)."""
    m = v.shape[0]
    mb = vbus.shape[0]
    ns = sub_e.shape[0]
    nw = m - n
    sf = np.empty(2 * m + mb + ns)
    sf[0:m] = v
    sf[m:2 * m] = i
    sf[2 * m:2 * m + mb] = vbus
    sf[2 * m + mb:] = isub
    cf = np.empty(2 * ns + 2 * nw)
    cf[0:ns] = r_loss
    cf[ns:2 * ns] = r_feed
    cf[2 * ns:2 * ns + nw] = eta_c[:nw]
    cf[2 * ns + nw:] = eta_d[:nw]
    out = np.zeros(16)
    _ledger_terms_into(req, n, m, sf, 0, 2 * m, mb, cf, 0, 2 * ns, sub_bus, 0, ns, nw, out)
    return out


@njit(cache=True, _nrt=False)
def _ledger_terms_into(req, n, m, sf, ov, ovb, mb, cf, orl, oec, ci, osb, ns, nw, out):
    """:func:`ledger_terms` into ``out`` (16) from a solution and constants at offsets (no
    array views: tick_solve's): voltages ``sf[ov:ov + m]`` then currents (m), busbar voltages
    ``sf[ovb:ovb + mb]`` then substation currents (ns); ``cf``: the substations'
    rectifier then feeder resistances from ``orl`` (ns each), WESS charge then discharge
    efficiencies from ``oec`` (nw each); busbars of the substations ``ci[osb:osb + ns]``."""
    for k in range(16):
        out[k] = 0.0
    sub_w = 0.0
    sub_loss = 0.0
    feed = 0.0
    back = 0.0
    bus_w = 0.0
    for k in range(ns):
        vb = sf[ovb + ci[osb + k]]
        ik = sf[ovb + mb + k]
        # from the supply: busbar power + rectifier loss + feeder loss (the lossless part of
        # the regulation drops voltage without taking power)
        pk = (vb + (cf[orl + k] + cf[orl + ns + k]) * ik) * ik
        sub_w += pk
        sub_loss += cf[orl + k] * ik * ik
        feed += cf[orl + ns + k] * ik * ik
        bus_w += vb * ik
        if pk < 0.0:
            back -= pk
    pts = 0.0
    vmin = np.inf
    vmax = -np.inf
    for k in range(m):
        pk = sf[ov + k] * sf[ov + m + k]
        pts += pk
        if k < n:
            rk = req[k]
            vk = sf[ov + k]
            if vk < vmin:
                vmin = vk
            if vk > vmax:
                vmax = vk
            if rk > 0.0:
                out[2] += rk
                if pk > 0.0:
                    out[3] += pk
                if rk - pk > 0.0:
                    out[4] += rk - pk
            elif rk < 0.0:
                out[5] -= rk
                if pk > rk:
                    out[7] += pk - rk
            if pk < 0.0:
                out[6] -= pk
            elif rk <= 0.0 and pk > 0.0:
                out[3] += pk
        else:
            q = k - n
            if pk > 0.0:
                out[9] += pk
                out[11] += (1.0 - cf[oec + q]) * pk
            else:
                out[10] -= pk
                out[11] += (1.0 / cf[oec + nw + q] - 1.0) * (-pk)
    out[0] = sub_w
    out[1] = sub_loss
    out[8] = bus_w - pts
    out[12] = back
    out[13] = vmin if n > 0 else np.nan
    out[14] = vmax if n > 0 else np.nan
    out[15] = feed


@njit(cache=True)
def wess_limits(soc, dt, soc_min, soc_max, energy_j, pmax, eta_c, eta_d):
    """(charge_w, discharge_w) available over a tick (see Network.wess_available)."""
    n = soc.shape[0]
    pc = np.empty(n)
    pd = np.empty(n)
    _wess_limits_into(soc, dt, soc_min, soc_max, energy_j, pmax, eta_c, eta_d, pc, pd)
    return pc, pd


@njit(cache=True, _nrt=False)
def _wess_limits_into(soc, dt, soc_min, soc_max, energy_j, pmax, eta_c, eta_d, pc, pd):
    """:func:`wess_limits` into ``pc``, ``pd``."""
    n = soc.shape[0]
    for k in range(n):
        room = max(soc_max[k] - soc[k], 0.0) * energy_j[k]
        left = max(soc[k] - soc_min[k], 0.0) * energy_j[k]
        pc[k] = min(pmax[k], room / (eta_c[k] * dt))
        pd[k] = min(pmax[k], left * eta_d[k] / dt)


@njit(cache=True)
def wess_update(pw, soc, dt, soc_min, soc_max, energy_j, eta_c, eta_d):
    """(loss_w, soc_after) of the WESS for network-side powers ``pw`` (+ charging)."""
    n = soc.shape[0]
    loss = np.empty(n)
    out = np.empty(n)
    _wess_update_into(pw, soc, dt, soc_min, soc_max, energy_j, eta_c, eta_d, loss, out)
    return loss, out


@njit(cache=True, _nrt=False)
def _wess_update_into(pw, soc, dt, soc_min, soc_max, energy_j, eta_c, eta_d, loss, out):
    """:func:`wess_update` into ``loss``, ``out``."""
    n = soc.shape[0]
    for k in range(n):
        if pw[k] > 0.0:
            loss[k] = (1.0 - eta_c[k]) * pw[k]
        else:
            loss[k] = (1.0 / eta_d[k] - 1.0) * (-pw[k])
        s = soc[k] + (pw[k] - loss[k]) * dt / energy_j[k]
        lo = min(soc_min[k], soc[k])
        hi = max(soc_max[k], soc[k])
        out[k] = min(max(s, lo), hi)


# ---------------------------------------------------------------------- the tick's one call
# The coupled simulation solves the network 1-2 times a tick with 1-6 trains: the solve itself
# takes a few microseconds, and calling solve_kernel from Python with its 44 arguments and six
# returned arrays cost more (~0.1 us per argument; ~1.5 us per returned array, which numba boxes
# through a pickled dtype: serialize._numba_unpickle). ``tick_solve`` is the same solve with
# the network's constants packed once (power.network.Network: ``_pack_f``, ``_pack_i``,
# ``_pack_m``; the layout below), its results, the ledger terms, the WESS update and the
# re-step decision written into a preallocated work area (power.network.TickWork), and an
# int returned; ``tick_finish`` books a solved tick.
#
# _pack_i: [tracks, max_iter, max_outer, mb, ns, nw] + slot_ia (mb+1) + slot_ib (mb+1)
#          + sub_bus (ns) + reversible (ns, 0/1) + wess_bus (nw)
# _pack_f: [r_own, r_common, v_max, v_cl, v_min, tol_v, tol_p, line_start, line_end,
#          island_lo, island_hi] + bus_x (mb) + slot_x0, slot_sign, slot_inv_len (mb+1 each)
#          + g, sub_e (ns each) + v0b_all (mb) + wess_vd, wess_vc (nw each)
#          + sub_r_loss, sub_r_feed (ns each) + wess soc_min, soc_max, energy_j, pmax, eta_c,
#          eta_d (nw each)
# _pack_m: (2, mb, mb): y_cond, zb_all
# work: wf rows (float): 0 voltages, 1 currents (trains then WESS), 2 chainages, 3 requests,
#       4 re-step caps; wi rows (int): 0 element states, 1 tracks; wb rows (bool): 0 re-step
#       mask, 1 rectifiers conducting; out (float): O_TERMS.. the 16 ledger terms, O_N trains
#       of the stored solution (-1: none), O_ITS, (unused), O_NCUT, O_ELEM,
#       O_RESID, O_STORED (WESS sum of power - loss [W]), then vbus (mb), isub (ns), the
#       SoC after the tick (nw).
# tick_solve's scalars: dt [s], max_move [m] (the warm start's fit), warm allowed, re-step
# allowed, the curtailment tolerance [W]; it returns status + 8 warm-started + 16 x re-steps
# + 2**24 x Newton iterations.
O_N = 16
O_ITS = 17
O_NCUT = 19
O_ELEM = 20
O_RESID = 21
O_STORED = 22
O_VBUS = 23
NF_HEAD = 11
NI_HEAD = 6


@njit(cache=True, _nrt=False)
def _store(n, nw, mb, ns, x, track, p, sf, ov, ovb, oterms, osoc, si, ost, sb, oc, its, stored,
           aux, restep_ok, restep, tol_w, wf, wi, wb, out):
    """A solved tick into the work area, with the re-step decision of
    netsim.coupling.NetworkSupply.solve_tick (a train whose traction is cut by more than
    max(tol_w, 1e-5 |p|) re-runs at its granted power less its auxiliaries). The solution
    at offsets (no array views: tick_solve's): voltages ``sf[ov:]`` then currents (n + nw
    each), busbar voltages ``sf[ovb:]`` (mb) then substation currents (ns), the 16 ledger
    terms ``sf[oterms:]``, the WESS SoC after the tick ``sf[osoc:]`` (nw), the states
    ``si[ost:]``, the rectifiers conducting ``sb[oc:]``."""
    m = n + nw
    for k in range(m):
        wf[0, k] = sf[ov + k]
        wf[1, k] = sf[ov + m + k]
        wi[0, k] = si[ost + k]
    for k in range(n):
        wf[2, k] = x[k]
        wf[3, k] = p[k]
        wi[1, k] = track[k]
    for k in range(16):
        out[k] = sf[oterms + k]
    out[O_N] = n
    out[O_ITS] = its
    out[O_STORED] = stored
    for a in range(mb):
        out[O_VBUS + a] = sf[ovb + a]
    for k in range(ns):
        out[O_VBUS + mb + k] = sf[ovb + mb + k]
        wb[1, k] = sb[oc + k]
    for q in range(nw):
        out[O_VBUS + mb + ns + q] = sf[osoc + q]
    ncut = 0
    if restep and sf[oterms + 4] > tol_w:
        for k in range(n):
            g = sf[ov + k] * sf[ov + m + k]
            c = 0.0
            if p[k] > 0.0:
                c = p[k] - g
                if not c > 0.0:
                    c = 0.0
            thr = 1e-5 * abs(p[k])
            if not thr > tol_w:
                thr = tol_w
            if c > thr and restep_ok[k]:
                wb[0, k] = True
                ncut += 1
                cap = g - aux[k]
                wf[4, k] = cap if cap > 0.0 else 0.0
            else:
                wb[0, k] = False
                wf[4, k] = np.nan
    out[O_NCUT] = ncut


@njit(cache=True, _nrt=False)
def tick_solve(cf, ci, mats, track, x, p, rate, imax, vcut, aux, restep_ok, soc, dt, max_move,
               warm_ok, restep, tol_w, wf, wi, wb, out, vout, ckey, czb, cv0b, sf, si, sb):
    """One tick's solve (see the layout above): 0 = solved and stored; else the status of
    solve_kernel (``out[O_ITS]``, ``out[O_ELEM]``, ``out[O_RESID]`` hold its diagnosis and the
    stored solution is left as it was; 7: fill the pattern at ``sb[out[O_ELEM]:]``,
    :func:`bus_fill`, and call again), 6 = arrays of unequal lengths or a scratch too short.
    ``sf``, ``si``, ``sb``: the solve's scratch (float, int, bool; at least
    :func:`tick_scratch_sizes` long): a tick makes no arrays (compiled without reference
    counting: each array passed or viewed cost an atomic count up and down)."""
    n = x.shape[0]
    if (track.shape[0] != n or p.shape[0] != n or rate.shape[0] != n or imax.shape[0] != n
            or vcut.shape[0] != n or aux.shape[0] < n or wf.shape[1] < n + ci[5]):
        return 6
    nf, ni, nb = tick_scratch_sizes(ci, n)
    if sf.shape[0] < nf or si.shape[0] < ni or sb.shape[0] < nb:
        return 6
    mb, ns, nw = ci[3], ci[4], ci[5]
    m = n + nw
    osb = NI_HEAD + 2 * (mb + 1)
    oe = NF_HEAD + mb + 3 * (mb + 1) + ns
    o = oe + ns + mb + 2 * nw      # r_loss, r_feed (ns each), the WESS (nw each)
    # the tick's own scratch (16 ledger terms, then 5 per WESS) after the solve's
    nf0 = scratch_sizes(m, mb, ns, ci[2])[0]
    t = nf0 + 16
    if nw > 0:
        pc = sf[t:t + nw]
        pd = sf[t + nw:t + 2 * nw]
        _wess_limits_into(soc, dt, cf[o + 2 * ns:o + 2 * ns + nw],
                          cf[o + 2 * ns + nw:o + 2 * ns + 2 * nw],
                          cf[o + 2 * ns + 2 * nw:o + 2 * ns + 3 * nw],
                          cf[o + 2 * ns + 3 * nw:o + 2 * ns + 4 * nw],
                          cf[o + 2 * ns + 4 * nw:o + 2 * ns + 5 * nw],
                          cf[o + 2 * ns + 5 * nw:o + 2 * ns + 6 * nw], pc, pd)
    # the warm start: the stored solution if it holds the same trains in the same order (as
    # many, on the same tracks, none moved more than max_move)
    warm = warm_ok and n > 0 and out[O_N] == n
    for k in range(n if warm else 0):
        if wi[1, k] != track[k] or abs(wf[2, k] - x[k]) > max_move:
            warm = False
            break
    # (the stored solution is read before anything is stored: no copy)
    status, its, elem, resid, cur = _solve_core(
        cf, ci, mats, track, x, p, rate, imax, vcut, n, t, warm, wf, wi, wb, ckey, czb, cv0b,
        sf, si, sb)
    out[O_ITS] = its
    if status != 0:
        out[O_ELEM] = elem
        out[O_RESID] = resid
        return status + (8 if warm else 0)
    _ledger_terms_into(p, n, m, sf, R_V * m, R_BUS * m, mb, cf, o, o + 2 * ns + 4 * nw, ci, osb,
                       ns, nw, sf[nf0:nf0 + 16])
    stored = 0.0
    if nw > 0:
        soc_after = sf[t + 4 * nw:t + 5 * nw]
        pw = sf[t + 2 * nw:t + 3 * nw]
        wloss = sf[t + 3 * nw:t + 4 * nw]
        for q in range(nw):
            pw[q] = sf[R_V * m + n + q] * sf[R_I * m + n + q]
        _wess_update_into(pw, soc, dt, cf[o + 2 * ns:o + 2 * ns + nw],
                          cf[o + 2 * ns + nw:o + 2 * ns + 2 * nw],
                          cf[o + 2 * ns + 2 * nw:o + 2 * ns + 3 * nw],
                          cf[o + 2 * ns + 4 * nw:o + 2 * ns + 5 * nw],
                          cf[o + 2 * ns + 5 * nw:o + 2 * ns + 6 * nw], wloss, soc_after)
        for q in range(nw):
            stored += pw[q] - wloss[q]
    _store(n, nw, mb, ns, x, track, p, sf, R_V * m, R_BUS * m, nf0, t + 4 * nw, si, R_ST * m, sb,
           cur * ns, its, stored, aux, restep_ok, restep, tol_w, wf, wi, wb, out)
    for k in range(n if vout.shape[0] >= n else 0):
        vout[k] = sf[R_V * m + k]
    return (8 if warm else 0) + 16 * int(out[O_NCUT]) + (its << 24)


@njit(cache=True)
def tick_scratch_sizes(ci, n):
    """(float, int, bool) lengths of :func:`tick_solve`'s scratch for ``n`` trains."""
    mb, ns, nw = ci[3], ci[4], ci[5]
    nf, ni, nb = scratch_sizes(n + nw, mb, ns, ci[2])
    return nf + 16 + 5 * nw, ni, nb


@njit(cache=True)
def tick_store(ci, x, track, p, v, i, st, vbus, isub, conducting, its, terms, soc_after, stored,
               aux, restep_ok, dt, restep, tol_w, wf, wi, wb, out):
    """A tick solved elsewhere (a power.results.Snapshot) into the work area (as tick_solve
    stores its own)."""
    nw = ci[5]
    m = x.shape[0] + nw
    mb = ci[3]
    ns = ci[4]
    sf = np.empty(2 * m + mb + ns + 16 + nw)
    sf[0:m] = v[:m]
    sf[m:2 * m] = i[:m]
    sf[2 * m:2 * m + mb] = vbus[:mb]
    sf[2 * m + mb:2 * m + mb + ns] = isub[:ns]
    o = 2 * m + mb + ns
    sf[o:o + 16] = terms[:16]
    sf[o + 16:] = soc_after[:nw]
    _store(x.shape[0], ci[5], ci[3], ci[4], x, track, p, sf, 0, 2 * m, o, o + 16, st, 0,
           conducting, 0, its, stored, aux, restep_ok, restep, tol_w, wf, wi, wb, out)


# acc (float), the day's sums in the order of power.ledger.EnergyLedger.add_terms [J]:
# substation, substation loss, line loss, feeder loss, traction requested, delivered,
# curtailed, regen offered, accepted, burnt, returned, to WESS, WESS charge, discharge, loss,
# train drawn, min / max train voltage [V], ticks, duration [s], WESS stored
N_ACC = 21


@njit(cache=True, _nrt=False)
def tick_finish(ci, wf, wi, out, acc, rows, soc_rows, k, burn, nburn, t, dt, v_cl):
    """Book the stored solution of a tick held for ``dt`` [s] starting at ``t`` [s]: its
    ledger terms into ``acc`` (as power.ledger.EnergyLedger.add), the substations' currents and
    busbar voltages into ``rows[k]``, the WESS state of charge after it into ``soc_rows[k]``
    (float32), each train that burnt regeneration into ``burn[:, nburn:]``
    (time, chainage, track, burnt power [W]). Returns (burn events now, or -1 if ``burn`` is
    full and nothing was booked; 1 if no train is below ``v_cl`` and none was curtailed)."""
    n = int(out[O_N])
    mb, ns, nw = ci[3], ci[4], ci[5]
    nb = nburn
    if out[7] > 0.0:
        for q in range(n):
            r = wf[3, q]
            if r < 0.0 and wf[0, q] * wf[1, q] - r > 0.0:
                nb += 1
        if nb > burn.shape[1]:
            return -1, 0
        nb = nburn
        for q in range(n):
            r = wf[3, q]
            if r < 0.0:
                b = wf[0, q] * wf[1, q] - r
                if b > 0.0:
                    burn[0, nb] = t
                    burn[1, nb] = wf[2, q]
                    burn[2, nb] = wi[1, q]
                    burn[3, nb] = b
                    nb += 1
    acc[0] += out[0] * dt
    acc[1] += out[1] * dt
    acc[2] += out[8] * dt
    acc[3] += out[15] * dt
    acc[4] += out[2] * dt
    acc[5] += out[3] * dt
    acc[6] += out[4] * dt
    acc[7] += out[5] * dt
    acc[8] += out[6] * dt
    acc[9] += out[7] * dt
    accepted = out[6]
    ret = out[12]
    returned = ret if ret < accepted else accepted          # min(accepted, returned)
    rest = accepted - ret
    if 0.0 > rest:                                           # max(rest, 0.0)
        rest = 0.0
    to_wess = rest if rest < out[9] else out[9]              # min(charge, rest)
    acc[10] += returned * dt
    acc[11] += to_wess * dt
    acc[12] += out[9] * dt
    acc[13] += out[10] * dt
    acc[14] += out[11] * dt
    acc[15] += out[2] * dt
    if out[13] < acc[16]:
        acc[16] = out[13]
    if out[14] > acc[17]:
        acc[17] = out[14]
    acc[18] += 1.0
    acc[19] += dt
    if nw > 0:
        acc[20] += out[O_STORED] * dt
    for s in range(ns):
        rows[k, 0, s] = out[O_VBUS + mb + s]
        rows[k, 1, s] = out[O_VBUS + ci[NI_HEAD + 2 * (mb + 1) + s]]
    for q in range(nw):
        soc_rows[k, q] = out[O_VBUS + mb + ns + q]
    above = 1 if (not out[13] < v_cl) and (not out[4] > 0.0) else 0
    return nb, above
