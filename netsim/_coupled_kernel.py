"""The coupled tick loop of the day simulation on a chain network, compiled (issue #15).

:func:`coupled_ticks` runs, tick after tick and in one compiled call, what
``DaySimulation._tick_batch`` does per tick with a supply that has the compiled loop
(:meth:`netsim.coupling.NetworkSupply.tick_loop`): the traction caps from the voltages the
trains measured last tick (``netsim.coupling._precap``, with the supply's shortcut: no cap
when last tick had no train below the current-limit voltage and none curtailed), all trains'
step (:func:`netsim._tps_kernel.step_trains`), the network's solve
(:func:`power._kernel.tick_solve`), up to three re-step rounds (the trains the network cut
re-run their tick at what they were granted; the last round's solve allows no re-run), the
booking (:func:`power._kernel.tick_finish`: ledger sums, substation and WESS rows, burnt
regeneration), the trains' voltages into the roster and the series (``O_VOLT``), the supply's
counters and the ticks' times. It is the same sequence of the same compiled calls as the
per-tick path, so the day is the same to the bit.

It returns to Python at the first point that needs it, in a state the per-tick code resumes
(``DaySimulation._tick_network``): ``STOP_FLAGGED`` a step flagged trains (a re-plan, a stall; a
departure, a signal stop or a curtailment when the day is traced, ``IS[I_TRACE]``: else a
departure's Python part is its stop record, booked from ``DEP`` after the call, and the
others' is nothing) in round ``IS[I_ROUND]`` (Python does
their part, ``DaySimulation._step_batch``, and calls again with ``IS[I_ENTRY] = 1``: the
tick goes on from its solve);
``STOP_SOLVE`` a solve did not succeed (its code in ``IS[I_FAIL]``; Python solves again, with
its warm / cold retry and failure report), or met a rectifier pattern not in the network's
cache (status 7: Python fills it, ``TickLoop.fill_pattern``, and calls again with
``IS[I_ENTRY] = 1``); ``STOP_FINISH`` the burnt-regeneration buffer is full (the tick is solved,
its booking left to Python, which grows the buffer); ``STOP_EVENTS`` a tick is done and some
train has an arrival or a signal or block to look at; ``STOP_DONE`` a tick is done and the
next one would end at or after ``t_stop`` (the next SimPy event), or ``IS[I_MAX]`` ticks
were done, or the next tick's substation row (``rows``) or series columns (``OUT``) are not
there (Python grows them).

Arguments are packed: the trains' arrays as ``step_trains`` takes them, the roster (per
train: track, rating, auxiliaries, line-current limit, cutout, voltages), the network's
packed constants and work area (``power.network.TickWork``), the day's booking arrays
(sums, substation and SoC rows, burnt regeneration, each row's tick start ``row_t``), the
solve's scratch (``TickWork.sf``, ``si``, ``sb``: no arrays are made per solve), the
departures seen (``DEP``: train, time), and
two small arrays of integer (``IS``, layout ``I_*``) and float (``FS``, ``X_*``) state.

The loop and everything it calls are compiled without numba's reference counting
(``_nrt=False``): none of them makes an array, and the counts numba otherwise keeps on
every array passed or viewed (an atomic increment and decrement each) were ~7 % of a
network weekday's time.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from netsim._tps_kernel import step_trains
from netsim.coupling import precap_kernel
from netsim.tps import FL_DEPART, FL_ERROR, FL_REPLAN, O_VOLT
from power._kernel import O_VBUS, tick_finish, tick_solve

# IS (int64): in and out
I_COL, I_ROWS, I_NBURN, I_TICKS, I_SOLVES, I_RESTEPS, I_ITERS, I_WARM, I_STOP, I_ROUND, \
    I_NFLAG, I_NEV, I_SOLVED, I_ABOVE, I_NSEL, I_MAX, I_RECORD, I_PRECAP, I_WARM_OK, \
    I_CODE, I_ENTRY, I_TRACE, I_NDEP, I_BEGUN, I_FAIL = range(25)
NI = 25
# FS (float64): in (X_NOW: out, the end of the last tick begun)
X_NOW, X_DT, X_T_STOP, X_LOW_COAST, X_CURTAIL_REPLAN, X_V_CL, X_V_MIN, X_MAX_MOVE, X_TOL = range(9)
NX = 9
MAX_TICKS = 4096          # ticks per call at most (IS[I_MAX])
STOP_DONE, STOP_EVENTS, STOP_FLAGGED, STOP_SOLVE, STOP_FINISH = range(5)


@njit(cache=True, _nrt=False)
def _needs_python(FL, sel, n, trace, DEP, IS, t):
    """Whether a flagged train of ``sel[:n]`` needs Python: a re-plan, a stall; when the day
    is traced, any (a departure, a signal stop, a curtailment: their trace). Else the
    departures' times go into ``DEP`` (train, tick start [s]; ``IS[I_NDEP]`` of them, booked
    by Python on return: its stop record), or to Python if ``DEP`` is full."""
    if trace:
        return True
    nd = IS[I_NDEP]
    for q in range(n):
        j = sel[q]
        f = FL[j]
        if f & (FL_REPLAN | FL_ERROR) != 0:
            return True
        if f & FL_DEPART != 0:
            if nd == DEP.shape[1]:
                return True
            DEP[0, nd] = j          # (counted only if no train of sel needs Python)
            DEP[1, nd] = t
            nd += 1
    IS[I_NDEP] = nd
    return False


@njit(cache=True, _nrt=False)
def coupled_ticks(DP, MP, ST, EN, FS, SNAP_ST, SNAP_EN, idx, every, OUT, FL, XS, PS, RK, CAPS, SEL,
                  track, rating, aux, imax, vcut, volt, no_restep,
                  cf, ci, mats, wf, wi, wb, wout, vout, ckey, czb, cv0b,
                  soc, soc_before, acc, rows, soc_rows, burn, sf, si, sb, row_t, DEP, IS, X):
    """Ticks of the coupled day from the one ending at ``X[X_NOW]`` (see the module's
    docstring; ``IS[I_ENTRY]`` 1: go on with the solve of round ``IS[I_ROUND]`` of the tick
    ending at ``X[X_NOW]``, its flagged trains done in Python, ``IS[I_NEV]`` its events);
    ``IS`` holds the state on return and between calls (the solve counters and
    ``I_BEGUN`` count on from their values on entry, ``I_TICKS`` the ticks this call began,
    ``I_STOP`` why it stopped; see netsim.coupling.TickLoop)."""
    m = idx.shape[0]
    nw = ci[5]
    so = O_VBUS + ci[3] + ci[4]                 # the SoC after the tick in wout
    now = X[X_NOW]
    dt = X[X_DT]
    col = IS[I_COL]
    entry = IS[I_ENTRY]
    IS[I_TICKS] = 0
    k = 0
    while True:
        t = now - dt
        if entry != 0:
            # resumed in the tick: its round IS[I_ROUND] stepped, the flagged trains done
            entry = 0
            ri = IS[I_ROUND]
            nev = IS[I_NEV]
        else:
            IS[I_TICKS] += 1
            IS[I_BEGUN] += 1
            X[X_NOW] = now
            IS[I_COL] = col
            # the caps from last tick's voltages (NetworkSupply.precap_w)
            if IS[I_PRECAP] != 0 and IS[I_ABOVE] == 0:
                precap_kernel(volt, rating, aux, imax, True, vcut, X[X_V_CL], X[X_V_MIN], CAPS)
            else:
                CAPS[:m] = np.nan
            for q in range(nw):
                soc_before[q] = soc[q]
            nflag, nev = step_trains(DP, MP, ST, EN, FS, SNAP_ST, SNAP_EN, idx, every, CAPS, OUT, col,
                                     FL, XS, PS, RK, t, dt, True, True, False, X[X_LOW_COAST],
                                     X[X_CURTAIL_REPLAN])
            IS[I_NEV] = nev
            IS[I_ROUND] = 0
            if nflag != 0 and _needs_python(FL, every, m, IS[I_TRACE] != 0, DEP, IS, t):
                IS[I_NFLAG] = nflag
                IS[I_STOP] = STOP_FLAGGED
                return
            ri = 0
        while True:
            may = ri < 3
            code = tick_solve(cf, ci, mats, track, XS, PS, rating, imax, vcut, aux,
                              RK if may else no_restep, soc, dt, X[X_MAX_MOVE],
                              IS[I_WARM_OK] != 0 and IS[I_SOLVED] != 0, may, X[X_TOL], wf, wi, wb,
                              wout, vout, ckey, czb, cv0b, sf, si, sb)
            if code & 7 != 0:
                IS[I_FAIL] = code
                IS[I_STOP] = STOP_SOLVE
                return
            IS[I_CODE] = code
            IS[I_SOLVED] = 1
            IS[I_SOLVES] += 1
            if code & 8:
                IS[I_WARM] += 1
            IS[I_ITERS] += code >> 24
            ncut = (code >> 4) & 0xFFFFF
            if ncut == 0:
                break
            IS[I_RESTEPS] += ncut
            # a re-step round: the trains cut re-run their tick at what they were granted
            ri += 1
            IS[I_ROUND] = ri
            ns = 0
            for j in range(m):
                if wb[0, j]:
                    SEL[ns] = j
                    ns += 1
                CAPS[j] = wf[4, j]
            IS[I_NSEL] = ns
            nflag, nev = step_trains(DP, MP, ST, EN, FS, SNAP_ST, SNAP_EN, idx, SEL[:ns], CAPS, OUT, col,
                                     FL, XS, PS, RK, t, dt, True, False, True, X[X_LOW_COAST],
                                     X[X_CURTAIL_REPLAN])
            IS[I_NEV] = nev
            if nflag != 0 and _needs_python(FL, SEL, ns, IS[I_TRACE] != 0, DEP, IS, t):
                IS[I_NFLAG] = nflag
                IS[I_STOP] = STOP_FLAGGED
                return
        nb, above = tick_finish(ci, wf, wi, wout, acc, rows, soc_rows, IS[I_ROWS], burn, IS[I_NBURN], t,
                                dt, X[X_V_CL])
        if nb < 0:
            IS[I_STOP] = STOP_FINISH
            return
        IS[I_NBURN] = nb
        row_t[IS[I_ROWS]] = t
        IS[I_ROWS] += 1
        IS[I_ABOVE] = above
        k += 1
        for q in range(nw):
            soc[q] = wout[so + q]
        for j in range(m):
            volt[j] = vout[j]
            OUT[O_VOLT, col + j] = vout[j]
        if nev != 0:
            IS[I_STOP] = STOP_EVENTS
            return
        if (k >= IS[I_MAX] or not now + dt < X[X_T_STOP] or IS[I_ROWS] >= rows.shape[0]
                or (IS[I_RECORD] != 0 and col + 2 * m > OUT.shape[1])):
            IS[I_STOP] = STOP_DONE
            return
        now = now + dt
        if IS[I_RECORD] != 0:
            col += m
