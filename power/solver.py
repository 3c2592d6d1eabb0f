"""The nodal solver: pure numpy/scipy on arrays (no config objects, no records).

Network reduction (see ``docs/power.md``)
-----------------------------------------
The network is a set of chains (one per track between adjacent *busbars*) joined at
the busbars.  Busbars are the substations and the WESS sites, where all tracks are
paralleled.  Every non-linear element (train, WESS) is a current injection at a point.
For injections ``I`` [A] (positive = drawn from the network) the linear part gives,
by superposition,

    V = V0 - Z I                                    (1)

with ``V0`` the no-load voltage at the points and ``Z`` the transfer-resistance matrix

    Z = W Z_B W^T + Z_loc                           (2)

``Z_B = Y_B^-1`` is the inverse of the busbar nodal matrix (tridiagonal conductor
conductances, tracks in parallel, plus the source conductance of every conducting
substation).  Row ``i`` of ``W`` splits a point's injection between the two busbars of
its chain in proportion to position (``1 - u/L`` and ``u/L``), and ``Z_loc`` is the
Green's function of a chain with both ends held:  ``r u_min (L - u_max) / L`` for two
points of the same chain (``r u_min`` on an open-ended stub beyond the last busbar),
zero otherwise.  ``Z_B`` is cached per rectifier conduction pattern.

Non-linear elements (outer loop)
--------------------------------
* traction train: ``p(V) = min(P, P_rate s(V), I_max V)``,
  ``s = clip((V - V_min)/(V_cl - V_min), 0, 1)`` (``V_min``: the train's cutout, ``I_max``
  its line-current limit); current ``I = p/V``.
* clamp-type element (regenerating train, WESS): a monotone power-voltage characteristic
  made of constant-power pieces joined by vertical pieces (voltage clamps)::

      state 0: p = p_lo        (V <= V_a)
      state 1: V = V_a,        p_lo <= p <= 0
      state 2: p = 0           (V_a <= V <= V_b)
      state 3: V = V_b,        0 <= p <= p_hi
      state 4: p = p_hi        (V >= V_b)

  regenerating train: ``V_a = V_max``, ``p_lo = P < 0`` (offered), ``V_b = +inf``;
  WESS: ``V_a`` = discharge threshold, ``p_lo = -P_discharge_available``,
  ``V_b`` = charge threshold, ``p_hi = P_charge_available``.

Newton's method solves (1) for the mixed unknowns ``x_i = V_i`` (free states) or
``x_i = I_i`` (clamped states) with a backtracking line search; after each step the
active set (states) is updated from the element's voltage (free) or power (clamped).
Rectifier diodes are an outer active set on the busbar voltages.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv

from netsim.foundation.errors import ConvergenceError

INF = np.inf
V_FLOOR = 1.0          # [V] voltages are kept above this inside the iteration (p/V)
ISLAND_GIVE_UP = 40    # Newton iterations of an island pass before its rectifiers are
                       # tested on the unconverged iterate (the island may need them)
# In an island a clamp is released only at iterates with max|R| <= RELEASE_TOL_V [V]:
# there a WESS released to its charge limit on the first, unconverged iterate (its
# current overshooting) can only come back if the voltage falls below its threshold,
# which braking trains clamped at 900 V prevent (a surplus equal to the WESS limit to
# within the line losses cycled for ever).  Clamps are still added at every iterate.
RELEASE_TOL_V = 1.0
# Release order (RELEASE ORDER): of the clamps to release, those supplying more than they can (a braking train asked to
# inject more than it offers, a WESS at its charge threshold discharging, one at its
# discharge threshold beyond its limit: released to a fixed source or to idle) go before
# those absorbing more than they can (a WESS at its charge threshold beyond its limit:
# released to a fixed load, which the network may be unable to feed).  Two clamps that
# fight (a braking train at 900 V metres from a WESS holding 860 V) are an over-supplier
# and an over-absorber; releasing the absorber first to its limit left a constant-power
# load with no solution (the Newton iterate collapsed) or a WESS that could not come back.
# An island whose iterate runs off with a small deficit, or whose active set still cycles
# after STEP_DOWN_AFTER updates, first steps the WESS at their charge limit back onto their
# thresholds (once per pass).  The surplus left after a WESS limit can be about the line
# losses; then the island level floats high with every other element idle (above other
# WESS thresholds, which clamped would have to discharge) or runs off, and the solution,
# a WESS charging a little below its limit, is reached only if that WESS comes back to its
# threshold, which its voltage (held high by the floating level) never allows.  The
# all-free restart at v_low (below) leaves the WESS idle and cycled with the WESS-clamped
# island start (weekday 22585 s with three.yaml).
STEP_DOWN_AFTER = 10
SAFE_AFTER = 8         # active-set updates before the one-at-a-time mode
# Weight [Ohm] of an island's KCL residual sum(I) [A] in the line search's merit.  The
# convergence test weights it by 1000 Ohm (|sum I| <= 1e-11 A), but in the merit such a
# weight makes the quadratic error of one Newton step in sum(p/V) dominate and forces
# steps of ~1e-3 (a stalled iteration); 1 Ohm is the order of the network's resistances.
MERIT_KCL_OHM = 1.0
# A clamped element holds V = V_clamp + r_d I (a 1 uOhm droop: 5 mV at 5 kA, always on the
# safe side: a braking train injects, I < 0, so it stays below its limit).  It makes the
# split between elements clamped at one electrical node (two braking trains passing a
# substation on both tracks) determinate instead of singular.
CLAMP_DROOP_OHM = 1e-6
# A Newton pass (rectifiers conducting) that has not halved its residual in STALL_AFTER
# iterations (no active-set change between) is stuck where the residual has a local minimum
# off zero: at a kink of a traction train's law (full power / power ramp / line-current
# limit) whose two pieces each have their root on the other piece's side (neither is a
# solution), typically after a warm start from the previous rectifier pass near the low-
# voltage branch.  Such a pass is restarted once cold, from the no-load voltages of its own
# conduction pattern with the states they imply: from there Newton descends onto the
# high-voltage (stable) operating point, as the first pass does (on the constant-power pieces
# V - V0 + Z p/V is convex and Z >= 0: Newton from above moves down onto the highest root).
STALL_AFTER = 6
STALL_FACTOR = 0.5
# LOW_BRANCH: constant-power loads give every pass two operating points near a heavy train,
# the high-voltage (stable) one and a low-voltage one beyond the nose of the P-V curve.  On
# the branch that grows continuously from no load the Jacobian J = diag(free) + Z diag(dI)
# keeps det(J) > 0 (det = 1 at no load; a sign change needs a fold, the nose, or a kink that
# acts as one), so a pass that converges with det(J) < 0 (the last Newton step's LU) is taken
# to sit on the low branch, where a
# warm start from a previous rectifier pass can lead: such a pass is restarted cold once,
# like a stalled one.  A low-branch answer made the rectifier passes cycle (a diode blocked
# on the high branch is conducting on the low one).


class _NoSolution(Exception):
    """A Newton pass given up (``state``: its iterate ``(x, st, v, i, its, vref)``)."""

    def __init__(self, *state):
        super().__init__("Newton pass given up")
        self.state = state


def _diag(err: ConvergenceError, element: int, iteration: int, residual_v: float):
    """Attach the diagnosis (element index, iteration, residual [V]) to the error."""
    err.element = element
    err.iteration = iteration
    err.residual_v = residual_v
    return err


class BusSystem:
    """Busbar nodal matrices for each rectifier conduction pattern (cached).

    Arrays: ``y_cond`` [S] (mb x mb conductor Laplacian), ``sub_bus`` (bus index of each
    substation), ``g`` [S] source conductances, ``e`` [V] no-load voltages.
    """

    def __init__(self, y_cond: np.ndarray, sub_bus: np.ndarray, g: np.ndarray, e: np.ndarray):
        self.y_cond = y_cond
        self.sub_bus = sub_bus
        self.g = g
        self.e = e
        self.mb = y_cond.shape[0]
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def get(self, conducting: np.ndarray):
        """``(Z_B [Ohm], V0_B [V], g_eff [S], island)`` for a conduction pattern.

        With no rectifier conducting the network is an island: ``Z_B`` is then its Green's
        function grounded at busbar 0, ``V0_B = 0``, and the island's potential ``V_ref``
        is an extra unknown of the Newton iteration (with the island's KCL, sum(I) = 0).
        """
        key = conducting.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        island = not conducting.any()
        g_eff = np.where(conducting, self.g, 0.0)
        y = self.y_cond.copy()
        gbus = np.zeros(self.mb)
        np.add.at(gbus, self.sub_bus, g_eff)
        jbus = np.zeros(self.mb)
        np.add.at(jbus, self.sub_bus, g_eff * self.e)
        y[np.diag_indices(self.mb)] += gbus
        zb = np.zeros((self.mb, self.mb))
        if not island:
            zb = np.linalg.inv(y)
        elif self.mb > 1:
            zb[1:, 1:] = np.linalg.inv(y[1:, 1:])
        zb = 0.5 * (zb + zb.T)
        v0b = zb @ jbus
        out = (zb, v0b, g_eff, island)
        if len(self._cache) < 4096:
            self._cache[key] = out
        return out


def evaluate(x, st, clamped_tab, vc_tab, p_tab, trac, p_req, vmin, inv_dv, v0, z, p_rate=None,
             i_max=None):
    """Element voltages, currents, their derivatives and the residual of (1).

    Clamped elements: ``V = V_clamp + r_d I`` (``CLAMP_DROOP_OHM``).

    Returns ``(V, I, dI, R, clamped)``; for clamped elements ``dI`` is 1 (the unknown is
    the current itself) and the Jacobian column is ``Z[:, j]``.
    """
    clamped = clamped_tab[st]
    v = np.where(clamped, vc_tab[st] + CLAMP_DROOP_OHM * x, x)
    vs = np.maximum(v, V_FLOOR)
    frac = (v - vmin) * inv_dv
    inband = (frac > 0.0) & (frac < 1.0)
    frac = np.clip(frac, 0.0, 1.0)
    pconst = p_tab[st]
    # traction: the train's current limit caps its power at rating x frac (rating >= request)
    rate = p_req if p_rate is None else p_rate
    cap = rate * frac
    limited = trac & inband & (cap < p_req)
    p = np.where(trac, np.minimum(p_req, cap), pconst)
    dp = np.where(limited, rate * inv_dv, 0.0)
    if i_max is not None:
        # the train's line-current limit: p <= I_max V (I = I_max, dI/dV = 0 there)
        pi = i_max * vs
        ilim = trac & (pi < p)
        p = np.where(ilim, pi, p)
        dp = np.where(ilim, np.where(v > V_FLOOR, i_max, 0.0), dp)
    i = np.where(clamped, x, p / vs)
    di = np.where(clamped, 1.0, (dp - p / vs) / vs)
    r = v - v0 + z @ i
    return v, i, di, r, clamped


def newton(z, v0, x, st, el, *, tol_v, max_iter, it0=0, island=False, vref=0.0, iscale=1.0,
           give_up=None, island_band=(0.0, INF)):
    """Solve (1) with the element laws; returns ``(x, st, v, i, iterations, vref)``.

    In an island (no rectifier conducting) ``v0`` is ``vref`` everywhere, ``vref`` is an
    extra unknown and ``iscale * sum(I) = 0`` the extra equation.  With ``give_up``,
    :class:`_NoSolution` (holding the present iterate) is raised after that many
    iterations without convergence.

    ``island_band = (v_low, v_high)`` [V]: in an island whose elements draw more than it
    has (a deficit: its solution needs a rectifier or a discharging WESS), Newton on
    ``sum(p/V) = 0`` doubles the voltage at every step (``sum(p/V)`` vanishes at infinity
    too).  When ``V_ref`` passes ``v_high`` (above every source voltage: no solution is
    there) with a deficit (``sum(I) > 0``; a surplus is caught by the clamps as the
    voltage rises) the iteration restarts once with every element free at ``v_low`` (just below
    the lowest no-load voltage, in the state that voltage implies): where a real deficit
    collapses the voltage, so that braking trains let go of their clamp, a WESS at its
    charge limit falls back to its threshold, and the rectifier test sees buses below E.
    A second
    time, with ``give_up``, :class:`_NoSolution` is raised with that low iterate.

    ``el`` holds the per-element arrays (see :func:`element_tables`).  Raises
    :class:`ConvergenceError` with a diagnosis if not converged in ``max_iter``.
    """
    n = x.shape[0]
    if n == 0:
        return x, st, x, x, 0, vref
    (clamped_tab, vc_tab, p_tab, trac, p_req, vmin, inv_dv, lo_tab, hi_tab, qtol_tab,
     has_clamp, p_rate, i_max) = el
    tabs = (lo_tab, hi_tab, qtol_tab)
    diag = np.arange(n) * (n + 1)

    def ev(x, vref):
        vv0 = np.full(n, vref) if island else v0
        v, i, di, r, clamped = evaluate(x, st, clamped_tab, vc_tab, p_tab, trac, p_req, vmin,
                                        inv_dv, vv0, z, p_rate, i_max)
        rn = float(np.abs(r).max())
        s = 0.0
        if island:
            s = float(i.sum())
            rn = max(rn, abs(s) * iscale)
        return v, i, di, r, clamped, rn, s

    def merit(r, s):
        # line-search merit: max|R| [V], an island's KCL weighted by MERIT_KCL_OHM (not by
        # the much larger iscale of the convergence test, see MERIT_KCL_OHM)
        m = float(np.abs(r).max())
        return max(m, abs(s) * MERIT_KCL_OHM) if island else m

    v, i, di, r, clamped, rn, ssum = ev(x, vref)
    it = 0
    history = []
    n_changes = 0
    restarted = False
    stepped = False
    cold = False            # restarted cold after a stall (see STALL_AFTER)
    best, since = rn, 0     # the best residual since the last halving, iterations since
    det_sign = 1.0          # sign of det(J) of the last Newton step (see LOW_BRANCH)
    restart = None          # why the pass restarts cold (once) from its no-load voltages
    while True:
        if restart is not None:
            cold = True
            k5 = np.arange(n) * 5
            x = v0.copy()
            st = initial_states(v0, vc_tab[k5 + 1], vc_tab[k5 + 3], trac)
            v, i, di, r, clamped, rn, ssum = ev(x, vref)
            best, since, n_changes, det_sign = rn, 0, 0, 1.0
            history.append(f"it {it0 + it}: {restart}, restarted from no load")
            restart = None
        changed = False
        # fast mode: update every element's state at every iterate; after SAFE_AFTER
        # updates (a cycling active set) only at converged iterates, one element at a time
        safe = n_changes >= SAFE_AFTER
        if has_clamp and (not safe or rn <= tol_v):
            up, down = _state_moves(x, st, v, i, clamped, rn, tabs, safe, island)
            if up.any() or down.any():
                n_changes += 1
                newst = st + up.astype(np.int64) - down.astype(np.int64)
                newcl = clamped_tab[newst]
                # keep continuity: a newly clamped element starts from its present current,
                # a newly freed one from its clamp voltage
                x = np.where(newcl & ~clamped, i, np.where(~newcl & clamped, v, x))
                st = newst
                v, i, di, r, clamped, rn, ssum = ev(x, vref)
                changed = True
        if not changed and rn <= tol_v:
            if island or cold or det_sign > 0:
                return x, st, v, i, it, vref
            # converged onto the low-voltage branch (see LOW_BRANCH): restart cold once
            restart = "low-voltage branch"
            continue
        if give_up is not None and it >= give_up:
            raise _NoSolution(x, st, v, i, it, vref)
        if it >= max_iter:
            k = int(np.abs(r).argmax())
            raise _diag(ConvergenceError(
                f"power flow did not converge in {it0 + it} iterations: worst element {k} "
                f"(state {int(st[k]) % 5}, V = {v[k]:.6g} V, I = {i[k]:.6g} A) has residual "
                f"{r[k]:.3e} V > tolerance {tol_v:.1e} V"
                + ("; the active set kept changing (" + ", ".join(history[-6:]) + ")"
                   if history else "")), k, it0 + it, float(r[k]))
        it += 1
        dx, det_sign = _newton_direction(z, di, clamped, r, ssum, diag, island, iscale, st,
                                         it0 + it)
        xt, vreft, (vt, it_, dit, rt, clt, rnt, st_) = _line_search(
            ev, merit, x, vref, dx, clamped, r, ssum, tol_v, island)
        x, v, i, di, r, clamped, rn, ssum, vref = xt, vt, it_, dit, rt, clt, rnt, st_, vreft
        if changed or rn < STALL_FACTOR * best:
            best, since = rn, 0
        else:
            since += 1
        if not island and not cold and since >= STALL_AFTER and rn > tol_v:
            # stuck at a kink off the solution: restart cold (see STALL_AFTER)
            restart = "stalled at a kink"
            continue
        runaway = island and vref > island_band[1] and ssum > 0.0
        if island and not stepped and (runaway or n_changes >= STEP_DOWN_AFTER):
            k5 = np.arange(n) * 5
            at_limit = ~trac & (st - k5 == 4)
            if at_limit.any():
                # once per pass, step the WESS at their charge limit back onto their
                # thresholds (clamped, from their present currents), free elements at
                # the lowest of those thresholds (see STEP_DOWN_AFTER)
                stepped = True
                vhold = float(lo_tab[st[at_limit]].min())      # lowest such threshold
                st = np.where(at_limit, st - 1, st)
                x = np.where(at_limit, i, np.where(clamped_tab[st], x, vhold))
                vref = vhold
                v, i, di, r, clamped, rn, ssum = ev(x, vref)
                n_changes = 0
                continue
        if runaway:
            k5 = np.arange(n) * 5
            # restart every element free at v_low, in the state that voltage implies
            vlo = island_band[0]
            st = np.where(trac, k5 + 2, k5 + np.where(vlo < hi_tab[k5], 0,
                                                      np.where(vlo > lo_tab[k5 + 4], 4, 2)))
            x = np.full(n, vlo)
            vref = vlo
            v, i, di, r, clamped, rn, ssum = ev(x, vref)
            if restarted and give_up is not None:
                raise _NoSolution(x, st, v, i, it, vref)
            restarted = True
            n_changes = 0
        if changed:
            history.append(f"it {it0 + it}: states {st.tolist()}")



def _state_moves(x, st, v, i, clamped, rn, tabs, safe, island):
    """The active-set update of one Newton iterate: which elements move up or down a state
    (boolean masks). Free elements move by voltage, clamped ones by power; clamps are added all
    at once but released one per iteration (the one furthest outside its power band), since
    releasing two clamps that fight each other at once can throw the iteration onto a branch
    with no solution; in ``safe`` mode (a cycling active set) one element moves at a time."""
    lo_tab, hi_tab, qtol_tab = tabs
    n = x.shape[0]
    q = np.where(clamped, i * v, v)
    up = q > hi_tab[st] + qtol_tab[st]
    down = q < lo_tab[st] - qtol_tab[st]
    rel = clamped & (up | down)
    if rel.any():
        ex = np.where(rel, np.where(up, q - hi_tab[st], lo_tab[st] - q), -np.inf)
        if not island and (rel & down).any():
            # over-suppliers first (see RELEASE ORDER above)
            ex = np.where(down, ex, -np.inf)
        rel[:] = False
        if rn <= RELEASE_TOL_V or not island:     # (see RELEASE_TOL_V)
            rel[int(ex.argmax())] = True
        keep = ~clamped | rel
        up &= keep
        down &= keep
    if safe:
        add = ~clamped & (up | down)
        first = np.flatnonzero(add)[:1] if add.any() else np.flatnonzero(up | down)[:1]
        keep = np.zeros(n, bool)
        keep[first] = True
        up &= keep
        down &= keep
    return up, down


def _newton_direction(z, di, clamped, r, ssum, diag, island, iscale, st, iteration):
    """The Newton step ``dx`` of (1) (with ``d V_ref`` last in an island).

    Jacobian J = Z diag(dI) + diag(free).  Z is symmetric, so the C-ordered array
    diag(dI) Z + diag(free) is J^T and its transpose view is J in Fortran order, which LAPACK
    takes without a copy. An island is a bordered system: column -1 for V_ref, row
    iscale * dI for the island's KCL."""
    n = r.shape[0]
    jt = z * di[:, None]
    jt.flat[diag] += np.where(clamped, CLAMP_DROOP_OHM, 1.0)
    if island:
        j = np.zeros((n + 1, n + 1))
        j[:n, :n] = jt.T
        j[:n, n] = -1.0
        j[n, :n] = iscale * di
        lu, piv, dx, info = dgesv(j, np.append(r, iscale * ssum), overwrite_a=1)
    else:
        lu, piv, dx, info = dgesv(jt.T, r, overwrite_a=1)
    if info != 0:
        k = max(int(info) - 1, 0)
        raise _diag(ConvergenceError(
            f"power flow: singular Jacobian at iteration {iteration} (element {k}, state "
            f"{int(st[k]) % 5}): two clamped elements at the same point, or an element with "
            "no path to a source"), k, iteration, float("nan"))
    # the sign of det(J) from the LU factors (see LOW_BRANCH)
    d = np.diagonal(lu)
    swaps = int((piv != np.arange(piv.shape[0])).sum())      # (0-based pivots)
    sign = float(np.prod(np.sign(d))) * (-1.0 if swaps % 2 else 1.0)
    return dx, sign


def _line_search(ev, merit, x, vref, dx, clamped, r, ssum, tol_v, island):
    """Backtracking line search on the max-norm of the residual: halve the step until the
    merit falls (or the iterate converges). Returns (x, vref, ev(x, vref))."""
    n = x.shape[0]
    m0 = merit(r, ssum)
    step = 1.0
    for _ in range(30):
        xt = x - step * dx[:n]
        xt = np.where(clamped, xt, np.maximum(xt, V_FLOOR))
        vreft = vref - step * dx[n] if island else vref
        evt = ev(xt, vreft)
        if merit(evt[3], evt[6]) < m0 or evt[5] <= tol_v:
            break
        step *= 0.5
    return xt, vreft, evt


def element_tables(trac, p_req, vmin, vcl, va, vb, p_lo, p_hi, tol_v, tol_p, p_rate=None,
                   i_max=None):
    """Per-element lookup tables indexed by state, flattened for ``take``.

    Returned tables have shape (N, 5) and are indexed with ``st`` given as flat indices
    (``5 * k + state``); the solver works with those flat state indices.
    """
    n = trac.shape[0]
    # degenerate clamps (nothing to give or take) are removed
    va = np.where(p_lo < 0.0, va, -INF)
    vb = np.where(p_hi > 0.0, vb, INF)
    zero = np.zeros(n)
    inf = np.full(n, INF)
    clamped_tab = np.tile(np.array([False, True, False, True, False]), n)
    vc_tab = np.column_stack([zero, va, zero, vb, zero]).ravel()
    p_tab = np.column_stack([p_lo, zero, zero, zero, p_hi]).ravel()
    # bounds on q (V for free states, p for clamped states)
    lo_tab = np.column_stack([-inf, p_lo, va, zero, vb]).ravel()
    hi_tab = np.column_stack([va, zero, vb, p_hi, inf]).ravel()
    tp = np.full(n, tol_p)
    tv = np.full(n, tol_v)
    qtol_tab = np.column_stack([tv, tp, tv, tp, tv]).ravel()
    # traction elements never leave state 2 (free); their bounds are infinite
    lo_tab = lo_tab.reshape(n, 5)
    hi_tab = hi_tab.reshape(n, 5)
    lo_tab[trac, 2] = -INF
    hi_tab[trac, 2] = INF
    inv_dv = 1.0 / (vcl - vmin)
    has_clamp = bool((~trac).any())
    p_rate = p_req if p_rate is None else np.maximum(p_rate, p_req)
    if i_max is not None and not np.isfinite(i_max).any():
        i_max = None
    return (clamped_tab, vc_tab, p_tab, trac, p_req, vmin, inv_dv, lo_tab.ravel(),
            hi_tab.ravel(), qtol_tab, has_clamp, p_rate, i_max), va, vb


def initial_states(v0, va, vb, trac):
    """Start each clamp-type element in the free state its no-load voltage implies."""
    s = np.where(v0 < va, 0, np.where(v0 > vb, 4, 2))
    s = np.where(trac, 2, s)
    return np.arange(v0.shape[0]) * 5 + s


def warm_states(v_w, i_w, st_w, va, vb, trac):
    """``(x, flat states)`` from a previous solution of the same elements: a clamp that still
    exists stays clamped at its previous current; every other element starts free at its
    previous voltage, in the state that voltage implies (traction trains are always free)."""
    n = v_w.shape[0]
    keep = ~trac & (((st_w == 1) & (va > -INF)) | ((st_w == 3) & (vb < INF)))
    s = np.where(keep, st_w, np.where(v_w < va, 0, np.where(v_w > vb, 4, 2)))
    s = np.where(trac, 2, s)
    return np.where(keep, i_w, v_w), np.arange(n) * 5 + s
