"""Coupling of the multi-train simulation with the DC power network (:mod:`power`).

Every tick, after the trains have stepped, the network is solved with each train's
tick-average electrical power (auxiliaries included; dwelling trains draw auxiliaries
only) and its rating. Where the network cannot deliver a train's traction (the train's
current limit at low voltage: min(request, rating x f(V))), that train's tick is run again
with its average traction power capped at what the network gives, and the network is solved
again (up to three rounds), so the train's motion and the network's energy agree.
Regeneration the network cannot take is burnt on board; the train brakes the same either
way. :class:`NetworkSupply` implements :class:`netsim.supply.Supply` (arrays in, arrays out).

Each tick's last solve is booked in :class:`power.ledger.EnergyLedger` (its docstring
defines the regeneration split: on board, reused, to WESS, returned, burnt). The day's balance

    substation energy + WESS discharge + regen accepted
        = traction + auxiliaries delivered + line loss + substation loss + WESS charge

is checked, and the trains' own energy (from the kernel) must equal what the network
delivered; the larger relative error is ``energy_balance_error``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from netsim.foundation.errors import ConvergenceError, InputError
from netsim.foundation.paths import DEFAULT_NETWORK, resolve_data_file
from netsim.supply import TickResult
from power.ledger import ACC_FIELDS, EnergyLedger, LedgerTerms
from power.results import ledger_terms

try:                                   # the chain snapshot's compiled ledger, where numba is
    from power._kernel import ledger_terms as _ledger_kernel
    from power._kernel import same_trains as _same_trains
    from power._kernel import O_N as _O_N
    from power._kernel import tick_finish as _tick_finish
except ImportError:                    # (numba missing: power._kernel cannot load)
    _ledger_kernel = _same_trains = None
    _O_N, _tick_finish = 16, None       # (unused without the compiled kernel)


def _precap(voltage_v, rating_w, aux_w, max_current_a, has_imax, cutout_v, v_cl, v_min, out):
    """The caps of :meth:`NetworkSupply.precap_w` into ``out`` (nan: none); returns whether
    any train is capped. Compiled with numba where it is (the numpy form cost ~15 us a tick
    in small-array calls)."""
    anyl = False
    for k in range(voltage_v.shape[0]):
        v = voltage_v[k]
        ilim = has_imax and max_current_a[k] * v < rating_w[k]
        if v < v_cl or ilim:                   # (nan compares False)
            anyl = True
            c = cutout_v[k]
            vmin = v_min if c != c else c
            f = (v - vmin) / (v_cl - vmin)
            f = 0.0 if f < 0.0 else (1.0 if f > 1.0 else f)
            cap = rating_w[k] * f
            if has_imax:
                ci = max_current_a[k] * v
                if ci < cap:
                    cap = ci
            cap -= aux_w[k]
            out[k] = cap if cap > 0.0 else 0.0
        else:
            out[k] = np.nan
    return anyl


try:                                   # (as the chain solver's kernel: numba where it is)
    import os as _os
    if _os.environ.get("NETSIM_NO_NUMBA"):
        raise ImportError("disabled by NETSIM_NO_NUMBA")
    from numba import njit as _njit
    precap_kernel = _njit(cache=True, _nrt=False)(_precap)   # (allocates nothing)
except ImportError:
    precap_kernel = _precap


def same_positions(track0, x0, track, x, max_move_m: float) -> bool:
    """As many trains, on the same tracks, none moved more than ``max_move_m`` [m]."""
    track = np.asarray(track, np.int64)
    x = np.asarray(x, float)
    if _same_trains is not None:
        return bool(_same_trains(track0, x0, track, x, float(max_move_m)))
    return (len(x0) == len(x) and np.array_equal(track0, track)
            and bool((np.abs(x0 - x) <= max_move_m).all()))

PRECAP = True                 # the limiter acts on the voltage measured last tick (see precap_w)
CURTAIL_TOL_W = 100.0         # re-step a train whose traction is cut by more than this [W]
# Warm start: a solve starts from the previous solve's voltages, element states and rectifier
# pattern (power.Network.solve(warm=...)) when the trains look like the same ones in the same
# order: as many, on the same tracks, none moved more than WARM_MAX_MOVE_M per second of tick.
WARM = True
WARM_MAX_MOVE_M = 60.0
# Fast path: on a chain network with the compiled backend each solve and each tick's booking
# is one compiled call on preallocated arrays (power.network.TickWork), no Snapshot objects;
# the numbers are those of the Snapshot path (the same compiled solve and ledger, the sums
# in the same order). False: the Snapshot path (the reference; a railway's mesh always).
FAST = True
# The compiled coupled loop (NetworkSupply.tick_loop, netsim._coupled_kernel): on the fast
# path the simulation runs many ticks per compiled call (the same calls in the same order as
# tick by tick); False: one tick at a time from Python (the reference of the loop).
LOOP = True
BURN_EVENTS = 256             # the burnt-regeneration events a day's buffer holds at first
DEPARTURES = 64              # the departures a call of the coupled loop books before it returns

# the ledger's terms a run summary reports (power.ledger.EnergyLedger.summary), in order
RUN_SUMMARY_KEYS = ("substation_energy_kwh", "substation_loss_kwh", "line_loss_kwh", "feeder_loss_kwh",
                    "delivered_to_trains_kwh", "regen_offered_kwh", "regen_used_on_board_kwh",
                    "regen_reused_by_trains_kwh", "regen_to_wess_kwh",
                    "regen_returned_to_substations_kwh", "regen_burnt_kwh", "wess_charge_kwh",
                    "wess_discharge_kwh", "wess_loss_kwh", "receptivity", "energy_balance_error",
                    "network_balance_error", "train_network_mismatch", "min_train_voltage_v",
                    "max_train_voltage_v")
_NO_CAP = np.empty(0)


class NetworkSupply:
    """The DC network (:mod:`power`) as a :class:`netsim.supply.Supply`."""

    name = "network"
    can_restep = True         # a tick whose traction the network cuts is run again

    def __init__(self, net, cfg, source: str = "") -> None:
        self.net = net
        self.cfg = cfg
        self.source = source
        self.soc = net.initial_state()
        self.begin_day()

    @classmethod
    def from_files(cls, network: str | None, wess: str | None, line) -> "NetworkSupply":
        import power
        path = resolve_data_file(network or DEFAULT_NETWORK, "networks")
        cfg = power.load_network(path)
        if wess:
            cfg = power.with_wess(cfg, power.load_wess(resolve_data_file(wess, "wess")))
        lo = min(s.chainage_m for s in line.stations)
        hi = max(s.chainage_m for s in line.stations)
        net = power.build_network(cfg)
        if net.line_start_m > lo + 1e-6 or net.line_end_m < hi - 1e-6:
            raise InputError(f"the network covers {net.line_start_m:.0f}-{net.line_end_m:.0f} m but the "
                             f"line runs {lo:.0f}-{hi:.0f} m", file=path)
        return cls(net, cfg, str(path))

    # ------------------------------------------------------------------ per day
    @property
    def led(self) -> EnergyLedger:
        """The day's ledger (the fast path's sums taken in first)."""
        if self._acc is not None:
            self._led.set_sums(self._acc)
        return self._led

    @led.setter
    def led(self, value: EnergyLedger) -> None:
        self._led = value

    def _tick_work(self):
        """The network's work area of the fast path (one compiled call per solve and per
        finish, no Snapshot objects: power.network.TickWork), or None where there is none
        (the numpy backend, a railway's mesh)."""
        from power.network import Network
        net = self.net
        if not FAST or not isinstance(net, Network) or not net.has_tick_work:
            return None
        work = getattr(self, "_work", None)
        if work is None or work.net is not net:
            work = net.tick_work()
            work.curtail_tol_w = CURTAIL_TOL_W
        work.out[_O_N] = -1.0                 # a day starts cold
        return work

    def begin_day(self) -> None:
        self.soc = self._initial_soc()
        self._acc = None
        self.led = EnergyLedger()
        self._work = self._tick_work()
        if self._work is not None:
            # the day's sums (power._kernel.tick_finish) and the burnt-regeneration events
            self._acc = np.zeros(len(ACC_FIELDS))
            self._acc[ACC_FIELDS.index("min_train_voltage_v")] = np.inf
            self._acc[ACC_FIELDS.index("max_train_voltage_v")] = -np.inf
            self._burn = np.zeros((4, BURN_EVENTS))   # (time, chainage, track, W) x event
            self._soc_rows = np.zeros((0, self._work._nw), np.float32)   # (tick, WESS)
            self._nburn = 0
            self._last_tick = None
            self._solved = False             # the work area holds a solution of this day
        self.solves = 0
        self.resteps = 0
        self.iterations = 0
        # per tick: the substations' currents [A] and busbar voltages [V] (their power is
        # computed for the whole day in series(): a numpy expression per tick cost ~3 us)
        self._sub_rows = np.zeros((0, 2, self._nsub_rows()))    # (tick, [I, V], substation)
        self._n_rows = 0
        self.soc_series: list[np.ndarray] = []
        self.t_series: list[float] = []
        self._nsub = len(self.cfg.substations)
        self._last = None
        self._prev = None           # the last solved snapshot (the next solve's warm start)
        self.warm_starts = 0
        self.warm_failures = 0      # warm-started solves that failed and were solved cold
        self._above_v = None        # the last voltages if no train was below v_cl
        self.burn_t: list[float] = []
        self.burn_x: list[float] = []
        self.burn_track: list[int] = []
        self.burn_w: list[float] = []

    def _initial_soc(self):
        return self.net.initial_state()

    def precap_w(self, voltage_v: np.ndarray, rating_w: np.ndarray, aux_w: np.ndarray,
                 max_current_a: np.ndarray | None = None,
                 cutout_v: np.ndarray | None = None) -> np.ndarray | None:
        """Each train's current limiter acts on the line voltage it measured last tick: below
        the current-limit voltage its traction is capped at rating x f(V) - aux [W] (the
        network's own law, f falling to zero at the train's cutout), and at I_max x V - aux
        where its line-current limit binds; if the voltage falls further in this tick, the
        re-step cuts more. ``nan``: no cap (above the band, or not solved yet); None: no
        train is capped."""
        if not PRECAP:
            return None
        net = self.net
        if voltage_v is self._above_v:          # last tick's answer, no train limited
            return None
        n = voltage_v.shape[0]
        out = np.empty(n)
        imax = _EMPTY if max_current_a is None else max_current_a
        cut = np.full(n, np.nan) if cutout_v is None else cutout_v
        if not precap_kernel(voltage_v, rating_w, aux_w, imax, max_current_a is not None, cut,
                             float(net.v_cl), float(net.v_min), out):
            return None
        return out

    def solve_tick(self, track, chainage_m, power_w, rating_w, aux_w, restep_ok,
                   t: float, dt: float, max_current_a=None, cutout_v=None, route=None) -> TickResult:
        """Solve the network with the trains' tick powers; a train whose traction the network
        cuts by more than CURTAIL_TOL_W (and whose tick ``restep_ok`` allows to re-run; None:
        no re-run is possible) is to be re-run with its traction capped at what it was
        granted less its auxiliaries. ``route``: the trains' routes (a railway's supply)."""
        work = self._work
        if work is not None:
            return self._solve_tick_fast(work, track, chainage_m, power_w, rating_w, aux_w,
                                         restep_ok, t, dt, max_current_a, cutout_v)
        try:
            # each train's current limit acts on its rating (full traction + auxiliaries), so
            # a train asking for part power in the low-voltage band is not cut
            kw = dict(rating_w=rating_w, max_current_a=max_current_a, cutout_v=cutout_v)
            snap = self._snapshot(track, chainage_m, power_w, dt, kw, route)
        except ConvergenceError as e:
            raise self._failure(e, track, chainage_m, power_w, rating_w, t, dt) from None
        self.solves += 1
        self._prev = snap
        self.iterations += snap.iterations
        volt = snap.train_voltage_v
        self._last = (snap, t, dt, power_w, volt)
        restep = None
        cap = _NO_CAP
        if restep_ok is not None and snap.terms().traction_curtailed_w > CURTAIL_TOL_W:
            cut = (snap.curtailed_w > np.maximum(CURTAIL_TOL_W, 1e-5 * np.abs(power_w))) & restep_ok
            if cut.any():
                restep = cut
                self.resteps += int(cut.sum())
                cap = np.maximum(0.0, snap.granted_power_w - aux_w)
        return TickResult(volt, cap, restep)

    def _solve_tick_fast(self, work, track, chainage_m, power_w, rating_w, aux_w, restep_ok,
                         t, dt, max_current_a, cutout_v) -> TickResult:
        """solve_tick without Snapshot objects: the network's TickWork holds the solution,
        its terms and the re-step decision (the same compiled solve and ledger)."""
        work.aux_w = aux_w
        work.restep_ok = restep_ok
        work.max_move_m = WARM_MAX_MOVE_M * (dt if dt > 1.0 else 1.0)
        warm = work if WARM and self._solved else None
        net = self.net
        try:
            try:
                net.solve(track, chainage_m, power_w, self.soc, dt, rating_w=rating_w,
                          max_current_a=max_current_a, cutout_v=cutout_v, warm=warm, out=work)
            except ConvergenceError as e:
                if warm is None or not getattr(e, "warm_started", True):
                    raise
                # a warm start is only a start: the cold one decides
                self.warm_starts += 1
                self.warm_failures += 1
                net.solve(track, chainage_m, power_w, self.soc, dt, rating_w=rating_w,
                          max_current_a=max_current_a, cutout_v=cutout_v, out=work)
        except ConvergenceError as e:
            raise self._failure(e, track, chainage_m, power_w, rating_w, t, dt) from None
        self._solved = True
        self.solves += 1
        code = work.code
        if code & 8:
            self.warm_starts += 1
        self.iterations += code >> 24
        volt = work.volt
        self._last_tick = (t, dt, volt)
        if code & 0xFFFFF0:
            n = len(volt)
            self.resteps += (code >> 4) & 0xFFFFF
            return TickResult(volt, work.wf[4, :n].copy(), work.wb[0, :n].copy())
        return TickResult(volt, _NO_CAP, None)

    def tick_loop(self) -> "TickLoop | None":
        """The optional capability of :class:`netsim.supply.Supply` behind the simulation's
        compiled coupled loop (:mod:`netsim._coupled_kernel`): this day's arrays and state
        for it, or None where there is none (the Snapshot path, a railway's mesh, no numba).
        Call it after :meth:`begin_day`."""
        if self._work is None or not LOOP:
            return None
        return TickLoop(self, self._work)

    def _failure(self, e, track, chainage_m, power_w, rating_w, t, dt) -> ConvergenceError:
        """The solve's error with what `netsim powerflow` needs to reproduce it (the
        simulation writes it)."""
        err = ConvergenceError(f"at {t:.0f} s: {e}")
        err.snapshot = {"time_s": t, "dt_s": dt, "network": self.source,
                        "track": np.array(track), "chainage_m": np.array(chainage_m, float),
                        "power_w": np.array(power_w, float), "rating_w": np.array(rating_w, float),
                        "wess_soc": [float(v) for v in self.soc], "diagnosis": str(e)}
        return err

    def _room_for_a_row(self, work) -> None:
        """At least one free row in the substation and SoC rows of the day (grown by
        doubling, at least 1024 rows: one row copy per tick)."""
        k = self._n_rows
        if k == len(self._sub_rows):
            more = max(k, 1024)
            self._sub_rows = np.concatenate([self._sub_rows,
                                             np.empty((more,) + self._sub_rows.shape[1:])])
            self._soc_rows = np.concatenate([self._soc_rows,
                                             np.empty((more, work._nw), np.float32)])

    def _finish_tick_fast(self, work) -> None:
        t, dt, volt = self._last_tick
        k = self._n_rows
        self._room_for_a_row(work)
        net = self.net
        while True:
            nb, above = _tick_finish(net._pack_i, work.wf, work.wi, work.out, self._acc,
                                     self._sub_rows, self._soc_rows, k, self._burn, self._nburn,
                                     t, dt, net.v_cl)
            if nb >= 0:
                break
            self._burn = np.concatenate([self._burn, np.zeros_like(self._burn)], axis=1)
        self._nburn = nb
        self._n_rows = k + 1
        # no train below the current-limit band and none current-limited: the next precap_w
        # need not look (nan: none)
        self._above_v = volt if above else None
        self.t_series.append(t)
        if work._nw:
            self.soc = work.soc_after

    def _snapshot(self, track, chainage_m, power_w, dt, kw, route):
        """The solved snapshot of the tick (warm-started where the trains allow)."""
        warm = self._warm_start(track, chainage_m, dt)
        try:
            return self.net.solve(track, chainage_m, power_w, self.soc, dt, warm=warm, **kw)
        except ConvergenceError:
            if warm is None:
                raise
            # a warm start is only a start: the cold one decides
            self.warm_failures += 1
            return self.net.solve(track, chainage_m, power_w, self.soc, dt, **kw)

    def _warm_start(self, track, chainage_m, dt):
        """The previous snapshot if it holds the same trains in the same order, else None."""
        prev = self._prev
        if (not WARM or prev is None or not len(chainage_m)
                or not self.net.fits(prev, track, chainage_m, WARM_MAX_MOVE_M * max(dt, 1.0))):
            return None
        self.warm_starts += 1
        return prev

    def finish_tick(self) -> None:
        """Book the tick's last solved snapshot in the ledger."""
        if self._work is not None:
            return self._finish_tick_fast(self._work)
        snap, t, dt, p, volt = self._last
        # what the trains' own kernels drew (traction + aux): the positive requests, the
        # snapshot's traction_requested_w
        terms = self.led.add(snap, dt)
        # no train below the current-limit band and none current-limited: the next precap_w
        # need not look (nan: none)
        self._above_v = (volt if not terms.min_train_voltage_v < self.net.v_cl
                         and not terms.traction_curtailed_w > 0.0 else None)
        self.soc = snap.soc
        self.t_series.append(t)
        k = self._n_rows
        if k == self._sub_rows.shape[0]:           # grown by doubling: one row copy per tick
            self._sub_rows = np.concatenate([self._sub_rows, np.empty((max(k, 1024),) +
                                                                      self._sub_rows.shape[1:])])
        self._substation_rows(snap, self._sub_rows[k])
        self._n_rows = k + 1
        if terms.regen_burnt_w > 0.0:        # where regeneration was burnt (WESS siting input)
            b = snap.burnt_w
            for k in np.flatnonzero(b > 0.0):
                self.burn_t.append(t)
                self.burn_x.append(float(snap.chainage_m[k]))
                self.burn_track.append(int(snap.track[k]))
                self.burn_w.append(float(b[k]))
        if len(self.soc):
            self.soc_series.append(np.asarray(self.soc, dtype=np.float32))

    def finish_day(self, on_board_j: float) -> None:
        """The regeneration the braking trains used themselves [J] (kernel side)."""
        self.led.add_on_board(on_board_j)

    # ------------------------------------------------------------------ results
    def summary(self) -> dict[str, Any]:
        led = self.led.summary()
        return {
            "network": self.source,
            **{k: led[k] for k in RUN_SUMMARY_KEYS},
            "network_solves": self.solves,
            "network_resteps": self.resteps,
            "mean_solver_iterations": self.iterations / max(self.solves, 1),
            "wess_soc_end": [float(s) for s in self.soc],
        }

    def _substation_chainage_m(self) -> np.ndarray:
        return np.array([sb.chainage_m for sb in self.cfg.substations])

    def _nsub_rows(self) -> int:
        return len(self.cfg.substations)

    def _substation_rows(self, snap, out) -> None:
        """``out[0]``: the substations' currents [A], ``out[1]``: their busbar voltages [V]."""
        out[0] = snap.substation_current_a
        out[1] = snap.bus_voltage_v[self.net.sub_bus]

    def _substation_power_w(self) -> np.ndarray:
        """Power from the supply per tick and substation [W] (float32): V_bus I +
        (R_loss + R_feed) I^2, as ``Snapshot.substation_power_w``."""
        rows = self._sub_rows[:self._n_rows]
        i, vb = rows[:, 0], rows[:, 1]
        r = self.net.sub_r_loss + self.net.sub_r_feed
        return ((vb + r * i) * i).astype(np.float32)

    def series(self) -> dict[str, np.ndarray]:
        """Per tick (``time_s`` = tick start [s]): ``substation_power_w`` (ticks x substations,
        E I [W]), ``wess_soc`` (ticks x WESS), ``substation_name`` and ``wess_name``; and the
        regeneration burnt on board as sparse events ``burnt_time_s``, ``burnt_chainage_m``, ``burnt_track``, ``burnt_w``."""
        return {"time_s": np.asarray(self.t_series),
                "substation_power_w": self._substation_power_w(),
                "substation_chainage_m": self._substation_chainage_m(),
                "substation_name": np.array([sb.name for sb in self.cfg.substations], dtype=object),
                "wess_name": np.array([w.name for w in getattr(self.cfg, "wess", ())], dtype=object),
                "wess_soc": self._wess_soc_series(),
                **self._burnt_series()}

    def _wess_soc_series(self) -> np.ndarray:
        if self._work is not None:
            if not (self._work._nw and self._n_rows):
                return np.zeros((0, 0))
            return self._soc_rows[:self._n_rows].copy()
        return np.vstack(self.soc_series) if self.soc_series else np.zeros((0, 0))

    def _burnt_series(self) -> dict[str, np.ndarray]:
        if self._work is not None:
            b = self._burn[:, :self._nburn]
            return {"burnt_time_s": b[0].copy(), "burnt_chainage_m": b[1].copy(),
                    "burnt_track": b[2].astype(np.int64), "burnt_w": b[3].copy()}
        return {"burnt_time_s": np.asarray(self.burn_t), "burnt_chainage_m": np.asarray(self.burn_x),
                "burnt_track": np.asarray(self.burn_track, dtype=np.int64),
                "burnt_w": np.asarray(self.burn_w)}


class TickLoop:
    """A :class:`NetworkSupply`'s part of the compiled coupled loop (see
    :meth:`NetworkSupply.tick_loop`).

    Between calls the loop's state -- the booked rows and burnt-regeneration events, the
    solution held for the warm start, the precap shortcut, the solve counters, the tick
    times (``row_t``, beside the substation rows), the WESS state -- lives in the kernel's
    ``IS`` and arrays, not in the supply's attributes: :meth:`prepare` loads it from the
    supply when the supply holds it (the day's first call, after Python booked or solved a
    tick itself, after a buffer was grown), and otherwise only checks what a call changes
    (the trains' voltage array); :meth:`flush` puts it back into the supply, as the per-tick
    calls (``solve_tick``, ``finish_tick``) would have left it. The simulation flushes where
    Python takes over a tick, where a buffer is full and at the end of the day. (Copying it
    both ways at every call was ~10 us of Python a call, most of the loop's glue.)"""

    __slots__ = ("supply", "work", "vout", "soc", "soc_before", "_rows0", "_m", "_args", "ck", "IS",
                 "X", "row_t", "dep", "unbooked_volt", "live", "_volt", "_dt", "rows_cap")

    def __init__(self, supply: NetworkSupply, work) -> None:
        from netsim import _coupled_kernel
        self.ck = _coupled_kernel
        self.supply = supply
        self.work = work
        self.vout = np.empty(16)
        self.soc = np.zeros(work._nw)
        self.soc_before = np.zeros(work._nw)
        self._rows0 = 0
        self._m = 0
        self._args = ()
        self.live = False                # the kernel's IS holds the state (not the supply)
        self._volt = None                # the trains' voltages of the last call
        self._dt = 0.0
        self.rows_cap = 0                # the rows the day's arrays hold
        # the trains' voltages of a tick the call solved and left to Python's booking
        # (STOP_FINISH: the burnt-regeneration buffer full), else None
        self.unbooked_volt = None
        # the loop's integer and float state, and the tick start times of the booked rows
        self.IS = np.zeros(_coupled_kernel.NI, np.int64)
        self.X = np.zeros(_coupled_kernel.NX)
        self.row_t = np.zeros(0)
        # the trains that departed in a call (index in the call's roster, tick start [s]):
        # their stop records, booked by the simulation on return (I_NDEP of them)
        self.dep = np.zeros((2, DEPARTURES))
        ck, IS, X, net = _coupled_kernel, self.IS, self.X, supply.net
        X[ck.X_V_CL] = net.v_cl
        X[ck.X_V_MIN] = net.v_min
        X[ck.X_TOL] = work.curtail_tol_w
        IS[ck.I_PRECAP] = PRECAP
        IS[ck.I_WARM_OK] = WARM

    def prepare(self, m: int, volt, dt: float) -> tuple:
        """Ready for a call over ``m`` trains whose voltages are ``volt`` (the roster's
        array): the state loaded into ``IS`` if the supply holds it, room for ``m`` trains
        and at least one more tick; returns the network's and the booking's arrays in the
        kernel's order."""
        if self.live and m <= self._m:
            if volt is not self._volt:
                # a new roster: its voltages are not last tick's answer (cf. precap_w)
                self.IS[self.ck.I_ABOVE] = 0
                self._volt = volt
            return self._args
        if self.live:
            self.flush()
        ck, IS, X = self.ck, self.IS, self.X
        sup, work = self.supply, self.work
        if m > work.capacity:
            work._alloc(max(m, 2 * work.capacity))
        if self.vout.shape[0] < m:
            self.vout = np.empty(max(m, 2 * self.vout.shape[0]))
        k = sup._n_rows
        sup._room_for_a_row(work)
        rows = sup._sub_rows
        if self.row_t.shape[0] != len(rows):
            t = np.zeros(len(rows))
            t[:k] = self.row_t[:k]
            self.row_t = t
        self._rows0 = k
        self.rows_cap = len(rows)
        self._m = min(work.capacity, self.vout.shape[0])   # trains a call may have
        args = self._args
        if (not args or args[3] is not work.wf or args[6] is not work.out or args[7] is not self.vout
                or args[14] is not rows or args[16] is not sup._burn or args[17] is not work.sf
                or args[20] is not self.row_t):
            net = sup.net
            args = self._args = (
                net._pack_f, net._pack_i, net._pack_m, work.wf, work.wi, work.wb, work.out,
                self.vout, *net._bus_cache, self.soc, self.soc_before, sup._acc, rows,
                sup._soc_rows, sup._burn, work.sf, work.si, work.sb, self.row_t)
        if work._nw:
            self.soc[:] = sup.soc
        IS[ck.I_ROWS] = k
        IS[ck.I_NBURN] = sup._nburn
        IS[ck.I_SOLVED] = sup._solved
        IS[ck.I_ABOVE] = volt is sup._above_v
        IS[ck.I_SOLVES:ck.I_WARM + 1] = 0          # (the counters count from 0)
        IS[ck.I_BEGUN] = 0
        IS[ck.I_MAX] = ck.MAX_TICKS
        X[ck.X_MAX_MOVE] = WARM_MAX_MOVE_M * (dt if dt > 1.0 else 1.0)
        self._volt = volt
        self._dt = dt
        self.live = True
        return args

    def fill_pattern(self) -> None:
        """Compute and cache the rectifier pattern a call's solve did not find (it stopped
        with status 7; see power.network.TickWork.fill_pattern): the call then goes on with
        that solve."""
        self.work.fill_pattern()

    def flush(self) -> None:
        """The loop's state into the supply (see the class): its counters, rows, sums, WESS
        state, tick times and warm start / precap state."""
        if not self.live:
            return
        self.live = False
        ck = self.ck
        sup, work = self.supply, self.work
        s = self.IS.tolist()
        dt, volt = self._dt, self._volt
        sup.solves += s[ck.I_SOLVES]
        sup.resteps += s[ck.I_RESTEPS]
        sup.iterations += s[ck.I_ITERS]
        sup.warm_starts += s[ck.I_WARM]
        sup._solved = s[ck.I_SOLVED] != 0
        work.code = s[ck.I_CODE]
        work._dt = dt
        k = s[ck.I_ROWS]
        if k > self._rows0:                         # ticks booked
            sup.t_series.extend(self.row_t[self._rows0:k].tolist())
            sup._n_rows = k
            sup._nburn = s[ck.I_NBURN]
            sup._above_v = volt if s[ck.I_ABOVE] else None
            sup._last_tick = (float(self.row_t[k - 1]), dt, volt)
            if work._nw:
                sup.soc = self.soc.copy()
        self.unbooked_volt = None
        if s[ck.I_STOP] == ck.STOP_FINISH:
            # what _finish_tick_fast books from, as solve_tick would have left it
            n = len(volt)
            self.unbooked_volt = self.vout[:n].copy()
            sup._last_tick = (float(self.X[ck.X_NOW]) - dt, dt, self.unbooked_volt)
        if work._nw and s[ck.I_BEGUN]:
            # the state of charge at the start of the last tick begun (the work's snapshot()
            # reads it), also when that tick was solved but not booked (STOP_FINISH)
            work._soc_before = self.soc_before.copy()


_EMPTY = np.zeros(0)
_SUB_INDEX: dict[int, np.ndarray] = {}


def _sub_index(n: int) -> np.ndarray:
    """0..n-1: a mesh snapshot's busbar voltages are per substation already."""
    a = _SUB_INDEX.get(n)
    if a is None:
        a = _SUB_INDEX[n] = np.arange(n, dtype=np.int64)
    return a


class _MeshTick:
    """A solved :class:`power.mesh.MeshSnapshot` seen as the ledger and the tick booking see a
    chain snapshot: named terms (:class:`power.ledger.LedgerTerms`, from the same
    :func:`power.results.ledger_terms` as the chain's), no WESS, the trains' route positions."""

    __slots__ = ("snap", "net", "chainage_m", "track", "route", "train_voltage_v", "iterations",
                 "_terms")

    class _NoWess:
        n_wess = 0

    def __init__(self, snap, chainage_m, track, route) -> None:
        self.snap = snap
        self.net = self._NoWess
        self.chainage_m = np.asarray(chainage_m, float)
        self.track = np.asarray(track, np.int64)
        self.route = route
        self.train_voltage_v = snap.train_voltage_v
        self.iterations = snap.iterations
        self._terms = None

    def terms(self):
        if self._terms is None:
            s, m = self.snap, self.snap.net
            args = (np.asarray(s.requested_w, float), s.train_voltage_v, s.train_current_a,
                    len(s.train_voltage_v), m.sub_e, s.substation_current_a, s.bus_voltage_v,
                    _sub_index(len(m.sub_names)), _EMPTY, _EMPTY, m.sub_r_loss, m.sub_r_feed)
            kernel = _ledger_kernel if _ledger_kernel is not None and m.backend == "numba" \
                else ledger_terms
            self._terms = LedgerTerms.from_array(kernel(*args))
        return self._terms

    @property
    def curtailed_w(self):
        return self.snap.curtailed_w

    @property
    def granted_power_w(self):
        return self.snap.granted_power_w

    @property
    def burnt_w(self):
        return self.snap.burnt_w

    @property
    def substation_power_w(self):
        return self.snap.substation_power_w

    @property
    def soc(self):
        return np.zeros(0)


class RailwayNetworkSupply(NetworkSupply):
    """The DC supply of a railway network (:mod:`netsim.network_supply`: the infrastructure
    graph electrified, solved by the general nodal solve :mod:`power.mesh`) as a
    :class:`netsim.supply.Supply`: the simulation hands it each train's route with its route
    chainage and track, so that trains of several routes share the substations, busbars and
    rails they meet on, and regeneration crosses from one line to another. The tick protocol,
    the re-steps, the warm start (from the last tick's snapshot of the same trains) and the
    ledger are :class:`NetworkSupply`'s; there is no WESS on a railway supply (yet)."""

    name = "network"
    railway = True            # DaySimulation: a supply that places trains by route

    def __init__(self, rs, source: str = "") -> None:
        self.rs = rs
        mesh = rs.mesh
        # what NetworkSupply reads of the network: the limiter's band, the substations
        self.net = mesh
        self.cfg = rs.cfg
        self.source = source
        self.begin_day()

    @classmethod
    def from_files(cls, supply_file, network) -> "RailwayNetworkSupply":
        from netsim.network_supply import load_railway_supply
        return cls(load_railway_supply(supply_file, network), str(supply_file))

    def begin_day(self) -> None:
        super().begin_day()
        self.burn_route: list[str] = []
        self._routes = None                 # the route list last seen, and its indices
        self._route_ix = None

    def _initial_soc(self):
        return np.zeros(0)

    def _substation_chainage_m(self) -> np.ndarray:
        return np.full(self._nsub, np.nan)          # the sites are on a graph (substation_site)

    def _substation_rows(self, snap, out) -> None:
        out[0] = snap.snap.substation_current_a
        out[1] = snap.snap.bus_voltage_v               # (per substation already)

    def _snapshot(self, track, chainage_m, power_w, dt, kw, route):
        if route is None:
            raise ValueError("a railway's supply needs the trains' routes (DaySimulation(railway=...))")
        warm = self._warm_start_routes(route, track, chainage_m, dt)
        if route is not self._routes:      # the simulation's list, rebuilt when trains join/leave
            self._routes = route
            self._route_ix = np.array([self.rs.route_index(r) for r in route], dtype=np.int64)
        # (a warm start that does not settle is followed by the cold one inside the solve)
        snap = self.rs.solve(self._route_ix, track, chainage_m, power_w, warm=warm, **kw)
        return _MeshTick(snap, chainage_m, track, route)

    def _warm_start_routes(self, route, track, chainage_m, dt):
        """The last mesh snapshot if it holds the same trains in the same order (as many, on
        the same routes and tracks, none moved more than WARM_MAX_MOVE_M per second), else
        None."""
        prev = self._prev
        if (not WARM or prev is None or len(prev.route) != len(route) or not len(route)
                or prev.route != route
                or not same_positions(prev.track, prev.chainage_m, track, chainage_m,
                                      WARM_MAX_MOVE_M * max(dt, 1.0))):
            return None
        self.warm_starts += 1
        return prev.snap

    def solve_tick(self, track, chainage_m, power_w, rating_w, aux_w, restep_ok, t, dt,
                   max_current_a=None, cutout_v=None, route=None) -> TickResult:
        try:
            return super().solve_tick(track, chainage_m, power_w, rating_w, aux_w, restep_ok, t,
                                      dt, max_current_a, cutout_v, route)
        except ConvergenceError as e:
            who = ", ".join(f"{r} track {int(k)} {x:.0f} m {p / 1e3:.0f} kW"
                            for r, k, x, p in list(zip(route or [], track, chainage_m, power_w))[:8])
            # no `snapshot`: `netsim powerflow` reproduces a line's network, not a railway's
            raise ConvergenceError(f"{e} (trains: {who})") from None

    def finish_tick(self) -> None:
        n0 = len(self.burn_t)
        super().finish_tick()
        if len(self.burn_t) > n0:            # where regeneration was burnt: on which route
            snap = self._last[0]
            self.burn_route.extend(snap.route[k] for k in np.flatnonzero(snap.burnt_w > 0.0))

    def summary(self) -> dict[str, Any]:
        out = super().summary()
        out["railway_supply"] = out.pop("network")
        return out

    def series(self) -> dict[str, np.ndarray]:
        out = super().series()
        out["substation_site"] = np.array([self.rs.site_node[n] for n in self.rs.sub_names],
                                          dtype=object)
        out["substation_name"] = np.array(self.rs.sub_names, dtype=object)
        out["burnt_route"] = np.array(self.burn_route, dtype=object)
        return out
