"""Build (config objects -> arrays, once per network) and the per-tick ``solve``.

>>> net = build_network(load_network("data/networks/babylon.yaml"))
>>> soc = net.initial_state()
>>> res = net.solve(track, chainage_m, power_w, soc, dt_s=1.0)
>>> soc = res.soc            # carry the WESS state of charge to the next tick
"""

from __future__ import annotations

import os

import numpy as np

from netsim.foundation.errors import ConvergenceError
from power.config import NetworkConfig
from power.ledger import LedgerTerms
from power.results import Snapshot
from power.solver import (ISLAND_GIVE_UP, BusSystem, _NoSolution, element_tables,
                          initial_states, newton, warm_states)

try:  # the compiled kernel (same algorithm); numpy is the fallback and the reference
    if os.environ.get("NETSIM_NO_NUMBA"):
        raise ImportError("disabled by NETSIM_NO_NUMBA")
    from power import _kernel
    from power._kernel import same_trains, solve_kernel, wess_limits
except ImportError:  # pragma: no cover - depends on the environment
    solve_kernel = wess_limits = same_trains = _kernel = None

_EMPTY_I = np.zeros(0, dtype=np.int64)
_F64 = np.dtype(np.float64)
_I64 = np.dtype(np.int64)
_EMPTY_F = np.zeros(0)
# rectifier patterns whose busbar matrices the compiled solve keeps (power._kernel._bus_find,
# bus_cache_layout: fewer for a network of many busbars, at least 2 x max_outer); a Babylon
# weekday sees ~150
BUS_CACHE_SLOTS = 512
# shares of the braking trains' offers a failed cold solve is tried again with (Network._solve_spilling)
SPILL_SCALES = (0.9, 0.75, 0.5)


class Network:
    """A DC traction network as arrays, ready to be solved every tick.

    Attributes (SI): ``bus_x`` [m] busbar chainages (substations, WESS sites and
    track-paralleling huts, where all tracks are paralleled); ``sub_*`` per substation
    (``sub_e`` [V], ``sub_r`` [Ohm] the regulation slope, ``sub_r_loss`` [Ohm] its
    dissipating part, ``sub_r_feed`` [Ohm] the feeder cable, ``sub_reversible``); ``wess_*``
    per WESS (``wess_energy_j`` [J], ``wess_pmax_w`` [W], ``wess_eta_c``, ``wess_eta_d``,
    SoC window, thresholds [V]); ``r_ohm_per_m``: loop resistance (conductor + return) of
    one track; ``r_own_per_m`` and ``r_common_per_m``: the part of it only the track's own
    trains load and the part every track's trains share (the cross-bonded return,
    ``return / tracks``; 0 without cross-bonding); ``v_max``, ``v_cl``, ``v_min`` [V]: the
    train limits.
    """

    def __init__(self, cfg: NetworkConfig, *, tol_v: float = 1e-8, max_iter: int = 200,
                 max_outer: int = 40, backend: str = "auto"):
        self.cfg = cfg
        self.name = cfg.name
        self.tracks = int(cfg.tracks)
        self.line_start_m = float(cfg.line_start_m)
        self.line_end_m = float(cfg.line_end_m)
        self.tol_v = float(tol_v)
        self.tol_p = 1e-6           # [W] slack of the active-set tests on clamped powers
        self.max_iter = int(max_iter)
        self.max_outer = int(max_outer)
        if backend not in ("auto", "numba", "numpy"):
            raise ValueError(f"backend must be auto, numba or numpy, got {backend!r}")
        if backend == "numba" and solve_kernel is None:
            raise ValueError("backend 'numba' requested but numba is not available")
        self.backend = "numpy" if backend == "numpy" or solve_kernel is None else "numba"
        # conductor (third rail) + return (running rails) of one track, in series [Ohm/m]
        cond = cfg.conductors
        self.r_ohm_per_m = (cond.third_rail_ohm_per_km + cond.return_ohm_per_km) / 1000.0
        # busbar to busbar the loop is the same either way (tracks in parallel: third rails
        # r3/T, returns rr/T); inside a chain the cross-bonded return couples the tracks
        self.cross_bonded = bool(cond.return_cross_bonded) and self.tracks > 1
        if self.cross_bonded:
            self.r_own_per_m = cond.third_rail_ohm_per_km / 1000.0
            self.r_common_per_m = cond.return_ohm_per_km / 1000.0 / self.tracks
        else:
            self.r_own_per_m = self.r_ohm_per_m
            self.r_common_per_m = 0.0
        lim = cfg.train_limits
        self.v_max, self.v_cl, self.v_min = lim.max_voltage_v, lim.current_limit_start_v, \
            lim.min_voltage_v

        subs = cfg.substations
        self.sub_names = [s.name for s in subs]
        self.sub_x = np.array([s.chainage_m for s in subs], float)
        self.sub_e = np.array([s.no_load_voltage_v for s in subs], float)
        self.sub_r = np.array([s.source_resistance_ohm for s in subs], float)
        self.sub_r_loss = np.array([s.loss_ohm for s in subs], float)
        self.sub_r_feed = np.array([s.feeder_resistance_ohm for s in subs], float)
        self.sub_reversible = np.array([s.reversible for s in subs], bool)

        w = cfg.wess
        self.wess_names = [x.name for x in w]
        self.wess_x = np.array([x.chainage_m for x in w], float)
        self.wess_energy_j = np.array([x.energy_kwh * 3.6e6 for x in w], float)
        self.wess_pmax_w = np.array([x.power_kw * 1e3 for x in w], float)
        self.wess_eta_c = np.array([x.charge_efficiency for x in w], float)
        self.wess_eta_d = np.array([x.discharge_efficiency for x in w], float)
        self.wess_soc_min = np.array([x.soc_min for x in w], float)
        self.wess_soc_max = np.array([x.soc_max for x in w], float)
        self.wess_soc_initial = np.array([x.soc_initial for x in w], float)
        self.wess_v_charge = np.array([x.charge_threshold_v for x in w], float)
        self.wess_v_discharge = np.array([x.discharge_threshold_v for x in w], float)

        self.tph_names = [h.name for h in cfg.track_paralleling_huts]
        self.tph_x = np.array([h.chainage_m for h in cfg.track_paralleling_huts], float)

        # busbars: every substation, WESS site and track-paralleling hut (sites closer than
        # 1 mm are one busbar)
        xs = np.concatenate([self.sub_x, self.wess_x, self.tph_x])
        order = np.sort(xs)
        keep = np.concatenate([[True], np.diff(order) > 1e-3])
        self.bus_x = order[keep]
        mb = self.bus_x.size
        self.sub_bus = np.abs(self.bus_x[None, :] - self.sub_x[:, None]).argmin(axis=1)
        self.wess_bus = (np.abs(self.bus_x[None, :] - self.wess_x[:, None]).argmin(axis=1)
                         if w else _EMPTY_I)

        # conductor Laplacian between adjacent busbars: all tracks in parallel
        y = np.zeros((mb, mb))
        seg_len = np.diff(self.bus_x)
        gseg = self.tracks / (self.r_ohm_per_m * seg_len)
        for k, gk in enumerate(gseg):
            y[k, k] += gk
            y[k + 1, k + 1] += gk
            y[k, k + 1] -= gk
            y[k + 1, k] -= gk
        # the source conductance seen at the busbar: regulation slope + feeder in series
        self.bus = BusSystem(y, self.sub_bus, 1.0 / (self.sub_r + self.sub_r_feed), self.sub_e)
        self._all_on = np.ones(len(subs), bool)
        zb_all, v0b_all, _, _ = self.bus.get(self._all_on)
        self._zb_all = np.ascontiguousarray(zb_all)
        self._v0b_all = np.ascontiguousarray(v0b_all)

        # slots: 0 = west stub, 1..mb-1 = chains between busbars, mb = east stub
        self.slot_ia = np.concatenate([[0], np.arange(mb - 1), [mb - 1]]).astype(np.int64)
        self.slot_ib = np.concatenate([[0], np.arange(1, mb), [mb - 1]]).astype(np.int64)
        self.slot_x0 = np.concatenate([[self.bus_x[0]], self.bus_x[:-1], [self.bus_x[-1]]])
        self.slot_sign = np.concatenate([[-1.0], np.ones(mb - 1), [1.0]])
        self.slot_inv_len = np.concatenate([[0.0], 1.0 / seg_len, [0.0]])
        self.slot_len = np.concatenate([[self.bus_x[0] - self.line_start_m], seg_len,
                                        [self.line_end_m - self.bus_x[-1]]])

        nw = len(w)
        self.n_wess = nw
        self._w_wess = np.zeros((nw, mb))
        if nw:
            self._w_wess[np.arange(nw), self.wess_bus] = 1.0
        # island restart band of the Newton iteration [V] (see power.solver.newton):
        # just below the lowest no-load voltage, 10 % above the highest source voltage
        self.island_band = (float(self.sub_e.min()) - 1.0,
                            1.1 * max([self.v_max, *self.sub_e, *self.wess_v_discharge]))
        self._fills: dict = {}
        ns = len(subs)
        # the compiled kernel's warm-start arguments when there is none
        self._cold_args = (False, _EMPTY_F, _EMPTY_F, _EMPTY_I, np.ones(ns, bool))
        self._pack()
        self._noload = None
        self._noload = self._solve_noload()

    def _pack(self) -> None:
        """The constants of the compiled per-tick solve (``power._kernel.tick_solve``) in three
        arrays (layout: there), so that a tick's call passes a few arguments, not forty."""
        mb, ns, nw = self.bus_x.size, len(self.sub_names), self.n_wess
        self._pack_i = np.concatenate([
            [self.tracks, self.max_iter, self.max_outer, mb, ns, nw], self.slot_ia, self.slot_ib,
            self.sub_bus, self.sub_reversible.astype(np.int64), self.wess_bus]).astype(np.int64)
        self._pack_f = np.concatenate([
            [self.r_own_per_m, self.r_common_per_m, self.v_max, self.v_cl, self.v_min, self.tol_v,
             self.tol_p, self.line_start_m, self.line_end_m, *self.island_band],
            self.bus_x, self.slot_x0, self.slot_sign, self.slot_inv_len, self.bus.g, self.sub_e,
            self._v0b_all, self.wess_v_discharge, self.wess_v_charge, self.sub_r_loss,
            self.sub_r_feed, self.wess_soc_min, self.wess_soc_max, self.wess_energy_j,
            self.wess_pmax_w, self.wess_eta_c, self.wess_eta_d]).astype(float)
        self._pack_m = np.ascontiguousarray(np.stack([self.bus.y_cond, self._zb_all]), float)
        # the compiled solve's cache of rectifier patterns (power._kernel._bus_find)
        words, k = _kernel.bus_cache_layout(ns, mb, self.max_outer, BUS_CACHE_SLOTS) \
            if _kernel is not None else (1, 1)
        self._bus_cache = (np.full(k * words + 2, -1, np.int64), np.zeros((k, mb, mb)),
                           np.zeros((k, mb)))
        self._bus_cache[0][-2:] = 0

    # ------------------------------------------------------------------ geometry
    def locate(self, track: np.ndarray, chainage_m: np.ndarray):
        """Where points sit: ``(slot, u [m], w_a, w_b, seg)`` (see :mod:`power.solver`)."""
        s = np.searchsorted(self.bus_x, chainage_m, side="right")
        u = (chainage_m - self.slot_x0[s]) * self.slot_sign[s]
        wb = u * self.slot_inv_len[s]
        return s, u, 1.0 - wb, wb, s * self.tracks + track

    def _point_matrices(self, track, x):
        """``W`` (n x mb) and the local chain Green's function ``Z_loc`` (n x n) [Ohm]."""
        n = x.shape[0]
        s, u, wa, wb, seg = self.locate(track, x)
        w = np.zeros((n, self.bus_x.size))
        rows = np.arange(n)
        w[rows, self.slot_ia[s]] = wa
        w[rows, self.slot_ib[s]] += wb
        same = seg[:, None] == seg[None, :]
        umin = np.minimum(u[:, None], u[None, :])
        umax = np.maximum(u[:, None], u[None, :])
        g = umin * (1.0 - umax * self.slot_inv_len[s][:, None])
        # own conductor of the same track's chain, plus the common return of the slot
        zloc = (self.r_own_per_m * g) * same
        if self.r_common_per_m:
            zloc += (self.r_common_per_m * g) * (s[:, None] == s[None, :])
        return w, zloc

    # ------------------------------------------------------------------ state
    def initial_state(self) -> np.ndarray:
        """WESS state of charge at the start [fraction of capacity], one per WESS."""
        return self.wess_soc_initial.copy()

    def wess_available(self, soc: np.ndarray, dt_s: float):
        """``(charge_w, discharge_w)`` [W] at the WESS terminals over a tick of ``dt_s``.

        Limited by the power rating and by the energy the SoC window allows:
        charge <= (soc_max - soc) E / (eta_c dt), discharge <= (soc - soc_min) E eta_d / dt.
        """
        room = np.maximum(self.wess_soc_max - soc, 0.0) * self.wess_energy_j
        left = np.maximum(soc - self.wess_soc_min, 0.0) * self.wess_energy_j
        pc = np.minimum(self.wess_pmax_w, room / (self.wess_eta_c * dt_s))
        pd = np.minimum(self.wess_pmax_w, left * self.wess_eta_d / dt_s)
        return pc, pd

    # ------------------------------------------------------------------ solve
    def _solve_noload(self) -> Snapshot:
        nw = self.n_wess
        soc = self.wess_soc_initial
        return self._solve(_EMPTY_I, _EMPTY_F, _EMPTY_F, soc, 1.0, np.zeros(nw), np.zeros(nw))

    @property
    def has_tick_work(self) -> bool:
        """Whether :meth:`tick_work` serves: the compiled backend, with its own kernel (a
        ``solve_kernel`` substituted in this module, as tests do to inject failures, is
        honoured by the Snapshot path only)."""
        return self.backend == "numba" and solve_kernel is _kernel.solve_kernel

    def tick_work(self, capacity: int = 16) -> "TickWork":
        """A work area for :meth:`solve` ``(out=...)``: the per-tick solve of a coupled
        simulation without a :class:`~power.results.Snapshot` (compiled backend only)."""
        return TickWork(self, capacity)

    def solve(self, track, chainage_m, power_w, state: np.ndarray | None = None,
              dt_s: float = 1.0, rating_w=None, max_current_a=None,
              cutout_v=None, warm: Snapshot | None = None, out: "TickWork | None" = None):
        """Solve one snapshot.

        Parameters
        ----------
        track : int array (n,)        track index of each train, 0 .. tracks-1
        chainage_m : float array (n,) train position [m], line_start_m .. line_end_m
        power_w : float array (n,)    electrical power at the shoe [W], auxiliaries
                                      included: + traction drawn, - regeneration offered
        state : float array (n_wess,) WESS state of charge [fraction]; None = initial
        dt_s : float                  tick [s]: bounds the WESS energy over the tick
        rating_w : float array (n,)   traction power rating of each train [W] (its draw at
                                      full power, auxiliaries included); below the current-
                                      limit voltage a train gets min(request, rating x f(V)).
                                      None: the request itself (the cap scales the request)
        max_current_a : float array (n,) line-current limit of each train [A] (inf: none;
                                      None: no train has one): traction p <= I_max V
        cutout_v : float array (n,)   low-voltage cutout of each train [V], where its
                                      traction power reaches zero (None or nan: the
                                      network's ``min_voltage_v``); must be below
                                      ``current_limit_start_v``
        warm : Snapshot               a previous snapshot of this network with the same
                                      trains in the same order (the last tick's): Newton
                                      starts from its voltages, element states and
                                      rectifier pattern (None, another network, another
                                      train count or an island: the cold start at no load).
                                      The answer is the same operating point either way,
                                      to the solver's tolerance

        out : TickWork                the fast path of a tick loop (:meth:`tick_work`, the
                                      compiled backend): the solution, its ledger terms, the
                                      WESS state after the tick and the re-step decision are
                                      written into ``out`` (see :class:`TickWork`) and ``out``
                                      is returned instead of a Snapshot (``out.snapshot()``
                                      builds one). ``warm`` is then None or ``out`` itself: its
                                      stored solution starts Newton if it holds as many trains
                                      on the same tracks, none moved more than
                                      ``out.max_move_m``; the arrays are not copied

        Returns a :class:`~power.results.Snapshot`; raises
        :class:`~netsim.foundation.errors.ConvergenceError` (with a diagnosis) if it cannot converge.
        """
        if out is not None:
            return out.solve(track, chainage_m, power_w, state, dt_s, rating_w, max_current_a,
                             cutout_v, warm is not None)
        soc = self.wess_soc_initial if state is None else np.array(state, float)
        if soc.shape != (self.n_wess,):
            raise ValueError(f"state must hold {self.n_wess} WESS states of charge, "
                             f"got shape {soc.shape}")
        if not dt_s > 0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        # copies: the snapshot keeps them, and the caller may reuse its arrays next tick
        track = np.array(track, dtype=np.int64)
        x = np.array(chainage_m, dtype=float)
        p = np.array(power_w, dtype=float)
        n = x.shape[0]
        if not (track.shape == x.shape == p.shape and x.ndim == 1):
            raise ValueError("track, chainage_m and power_w must be 1-D arrays of one length")
        if rating_w is None:
            rate = p
        else:
            rate = np.asarray(rating_w, dtype=float)
            if rate.shape != p.shape:
                raise ValueError("rating_w must have the shape of power_w")
            rate = np.maximum(rate, p)
        # per-train limits (nan cutout: the network's min_voltage_v); the compiled kernel
        # checks their values itself, the numpy path below
        imax = self._fill(n, np.inf) if max_current_a is None else \
            np.asarray(max_current_a, dtype=float)
        vcut = self._fill(n, np.nan) if cutout_v is None else np.asarray(cutout_v, dtype=float)
        if imax.shape != p.shape or vcut.shape != p.shape:
            raise ValueError("max_current_a and cutout_v must have the shape of power_w")
        if n and self.backend == "numpy":
            vcut = np.where(np.isnan(vcut), self.v_min, vcut)
            if not ((imax > 0).all() and (vcut >= 0).all() and (vcut < self.v_cl).all()):
                raise ValueError(self._bad_input(track, x, p, imax, vcut))
        if self.n_wess:
            if self.backend == "numba":
                pc, pd = wess_limits(soc, float(dt_s), self.wess_soc_min, self.wess_soc_max,
                                     self.wess_energy_j, self.wess_pmax_w, self.wess_eta_c,
                                     self.wess_eta_d)
            else:
                pc, pd = self.wess_available(soc, dt_s)
        else:
            pc = pd = _EMPTY_F
        if n == 0:
            nl = self._noload
            vw = nl.wess_voltage_v
            idle = ((vw < self.wess_v_charge) | (pc <= 0)) & ((vw > self.wess_v_discharge)
                                                              | (pd <= 0))
            if idle.all():
                return nl.with_soc(soc.copy(), dt_s)
        elif self.backend == "numpy":      # (the compiled kernel checks them itself)
            if (track.min() < 0 or track.max() >= self.tracks or x.min() < self.line_start_m
                    or x.max() > self.line_end_m or not np.isfinite(p).all()):
                raise ValueError(self._bad_input(track, x, p))
        w = self._warm(warm, n)
        try:
            return self._solve(track, x, p, soc, dt_s, pc, pd, rate, imax, vcut, w)
        except ConvergenceError as e:
            if w is not None:
                raise                 # a warm start is only a start: the caller solves cold
            return self._solve_spilling(e, track, x, p, soc, dt_s, pc, pd, rate, imax, vcut)

    def _solve_spilling(self, err, track, x, p, soc, dt_s, pc, pd, rate, imax, vcut) -> Snapshot:
        """A cold solve that failed, tried again with every braking train offering a share
        ``SPILL_SCALES`` of its power. A solution in which every braking train is clamped at
        V_max (state 1: it injects less than even the smaller offer and burns the rest) is a
        solution of the original snapshot too: a clamped train's law holds for any offer at
        least what it injects, and no other element changed. It is returned with the original
        requests (so the spill is booked as burnt). Found on an island (every rectifier
        blocked) where a braking train feeds WESS near their limits: from the cold island start
        the solver leaves a WESS at its charge limit and cycles (tests/power/
        test_power_island_wess.py), while the same snapshot at 90 % braking power, whose
        answer is the same operating point, converges. Otherwise ``err`` is raised."""
        n = x.shape[0]
        regen = p < 0.0
        if not regen.any():
            raise err
        for scale in SPILL_SCALES:
            ps = np.where(regen, p * scale, p)
            try:
                snap = self._solve(track, x, ps, soc, dt_s, pc, pd, rate, imax, vcut, None)
            except ConvergenceError:
                continue
            if (snap.state[:n][regen] == 1).all():
                return Snapshot(self, track, x, p, snap.voltage_v, snap.current_a, snap.state,
                                snap.bus_voltage_v, snap.substation_current_a,
                                snap.substation_conducting, soc, dt_s, snap.iterations)
        raise err

    def fits(self, warm: Snapshot, track, chainage_m, max_move_m: float) -> bool:
        """Whether ``warm`` (a snapshot of this network) holds the same trains as ``track``,
        ``chainage_m`` in the same order, as far as one can tell: as many, on the same
        tracks, none moved more than ``max_move_m`` [m] (a cheap test for every tick)."""
        if warm.net is not self:
            return False
        if same_trains is not None:
            return bool(same_trains(warm.track, warm.chainage_m, np.asarray(track, np.int64),
                                    np.asarray(chainage_m, float), float(max_move_m)))
        return (warm.n_trains == len(chainage_m) and np.array_equal(warm.track, track)
                and bool((np.abs(warm.chainage_m - chainage_m) <= max_move_m).all()))

    def _warm(self, warm, n):
        """``(v, i, states, conducting)`` of a usable warm start, else None (an island's
        pattern is ignored where it is used)."""
        if warm is None or warm.net is not self or warm.chainage_m.shape[0] != n:
            return None
        return (warm.voltage_v, warm.current_a, warm.state, warm.substation_conducting)

    def _fill(self, n: int, value: float) -> np.ndarray:
        """A read-only array of n times ``value`` (cached: the tick loop asks every tick)."""
        key = (n, value if value == value else "nan")
        a = self._fills.get(key)
        if a is None:
            a = self._fills[key] = np.full(n, value)
            a.flags.writeable = False
        return a

    def _bad_input(self, track, x, p, imax=None, vcut=None) -> str:
        for k in range(x.shape[0]):
            if imax is not None and not imax[k] > 0:
                return f"train {k}: max_current_a {imax[k]} must be > 0"
            if vcut is not None and not (0 <= vcut[k] < self.v_cl or vcut[k] != vcut[k]):
                return (f"train {k}: cutout_v {vcut[k]} must be in [0, current_limit_start_v "
                        f"= {self.v_cl}) V")
            if not 0 <= track[k] < self.tracks:
                return f"train {k}: track {track[k]} is not in 0..{self.tracks - 1}"
            if not self.line_start_m <= x[k] <= self.line_end_m:
                return (f"train {k}: chainage_m {x[k]} is outside the line "
                        f"[{self.line_start_m}, {self.line_end_m}]")
            if not np.isfinite(p[k]):
                return f"train {k}: power_w {p[k]} is not finite"
        return "bad input"

    def _solve(self, track, x, p, soc, dt_s, pc, pd, rate=None, imax=None, vcut=None,
               warm=None) -> Snapshot:
        if rate is None:
            rate = p
        if imax is None:
            imax = np.full(x.shape[0], np.inf)
        if vcut is None:
            vcut = np.full(x.shape[0], np.nan)
        if self.backend == "numba":
            return self._solve_compiled(track, x, p, soc, dt_s, pc, pd, rate, imax, vcut, warm)
        return self._solve_numpy(track, x, p, soc, dt_s, pc, pd, rate, imax, vcut, warm)

    def _solve_compiled(self, track, x, p, soc, dt_s, pc, pd, rate, imax, vcut,
                        warm=None) -> Snapshot:
        w = self._cold_args if warm is None else (True, *warm)
        (status, v, i, st, vbus, isub, conducting, its, elem, resid) = solve_kernel(
            track, x, p, rate, imax, vcut, x.shape[0], self.bus_x, self.slot_ia, self.slot_ib,
            self.slot_x0, self.slot_sign, self.slot_inv_len, self.tracks, self.r_own_per_m,
            self.r_common_per_m,
            self.bus.y_cond, self.sub_bus, self.bus.g, self.sub_e, self.sub_reversible,
            self.wess_bus, self.wess_v_discharge, self.wess_v_charge, pc, pd, self.v_max,
            self.v_cl, self.v_min, self.tol_v, self.tol_p, self.max_iter, self.max_outer,
            self._zb_all, self._v0b_all, self.line_start_m, self.line_end_m,
            self.island_band[0], self.island_band[1], *w, *self._bus_cache)
        if status == 5:
            raise ValueError(self._bad_input(track, x, p, imax, vcut))
        if status == 7:               # (solve_kernel fills the cache up to its size: unreachable)
            raise RuntimeError("power flow: the cache of rectifier patterns does not settle")
        if status != 0:
            if status == 1:
                msg = (f"power flow did not converge in {its} iterations: worst element "
                       f"{elem} (state {int(st[elem])}, V = {v[elem]:.6g} V, I = "
                       f"{i[elem]:.6g} A) has residual {resid:.3e} V > tolerance "
                       f"{self.tol_v:.1e} V")
            elif status == 2:
                msg = (f"power flow: singular Jacobian at iteration {its} (element {elem}, "
                       f"state {int(st[elem])}): two clamped elements at the same point, or "
                       "an element with no path to a source")
            else:
                k = int(elem)
                msg = (f"power flow: rectifier states not settled in {self.max_outer} passes "
                       f"({its} iterations); substation {self.sub_names[k]!r} at busbar "
                       f"voltage {resid:.6g} V vs no-load {self.sub_e[k]:.6g} V")
                elem = None
            err = ConvergenceError(msg)
            err.element = None if elem is None or elem < 0 else int(elem)
            err.iteration = int(its)
            err.residual_v = float(resid) if status == 1 else float("nan")
            raise self._diagnosed(err, track, x, p)
        return Snapshot(self, track, x, p, v, i, st, vbus, isub, conducting, soc, dt_s, its)

    def _element_arrays(self, n, p, pc, pd, rate, imax, vcut):
        """The solver's per-element parameters, trains then WESS (see :func:`element_tables`):
        (regenerating mask, element tables, clamp voltages va, vb, traction mask)."""
        nw = self.n_wess
        regen = p < 0.0
        trac = np.concatenate([~regen, np.zeros(nw, bool)])
        p_req = np.concatenate([np.where(regen, 0.0, p), np.zeros(nw)])
        va = np.concatenate([np.full(n, self.v_max), self.wess_v_discharge])
        vb = np.concatenate([np.full(n, np.inf), self.wess_v_charge])
        p_lo = np.concatenate([np.where(regen, p, 0.0), -pd])
        p_hi = np.concatenate([np.zeros(n), pc])
        p_rate = np.concatenate([np.where(regen, 0.0, rate), np.zeros(nw)])
        vmin = np.concatenate([np.where(np.isnan(vcut), self.v_min, vcut), np.full(nw, self.v_min)])
        i_max = np.concatenate([np.where(regen, np.inf, imax), np.full(nw, np.inf)])
        el, va, vb = element_tables(trac, p_req, vmin, self.v_cl, va, vb, p_lo, p_hi,
                                    self.tol_v, self.tol_p, p_rate, i_max)
        return regen, el, va, vb, trac

    def _solve_numpy(self, track, x, p, soc, dt_s, pc, pd, rate, imax, vcut,
                     warm=None) -> Snapshot:
        n, nw = x.shape[0], self.n_wess
        if n:
            w_tr, zloc = self._point_matrices(track, x)
            wf = np.concatenate([w_tr, self._w_wess]) if nw else w_tr
        else:
            wf, zloc = self._w_wess, None
        regen, el, va, vb, trac = self._element_arrays(n, p, pc, pd, rate, imax, vcut)

        if warm is not None and not warm[3].any():
            warm = None                  # an island's pattern: the cold start
        conducting = self._all_on if warm is None else warm[3]
        seen = set()
        single = False
        was_island = False
        entries = 0
        by_wess = False
        x_un = None
        st = None
        total_it = 0
        vref = 0.0
        iscale = 1000.0   # [Ohm] weight of an island's KCL: |sum I| <= tol_v / 1000 A
        for outer in range(self.max_outer):
            zb, v0b, geff, island = self.bus.get(conducting)
            a = wf @ zb                       # (N x mb)
            z = a @ wf.T
            if n:
                z[:n, :n] += zloc
            v0 = wf @ v0b
            if st is None and warm is not None:
                x_un, st = warm_states(warm[0], warm[1], warm[2], va, vb, trac)
            elif st is None:
                st = initial_states(v0, va, vb, trac)
                x_un = v0.copy()
            wch = np.flatnonzero(pc > 0.0)
            first_wess = wch.size > 0 and -p.sum() <= pc.sum()
            if island and not was_island:
                # entering an island (every rectifier blocked): start from its physical
                # branch (see _island_start); each further entry tries the other start
                by_wess = first_wess != (entries % 2 == 1)
                x_un, st, vref = self._island_start(x_un, st, regen, p, pc, by_wess)
                entries += 1
            was_island = island
            # an island may have no solution (a deficit that only the blocked rectifiers
            # can supply): after ISLAND_GIVE_UP iterations the rectifier test is made on
            # the unconverged iterate; if it changes nothing, the island is restarted
            # once from its other start, and then the pass is finished
            give_up = ISLAND_GIVE_UP if island and outer + 1 < self.max_outer else None
            alt = island
            while True:
                try:
                    x_un, st, v, i, its, vref = newton(
                        z, v0, x_un, st, el, tol_v=self.tol_v, max_iter=self.max_iter,
                        it0=total_it, island=island, vref=vref, iscale=iscale,
                        give_up=give_up, island_band=self.island_band)
                    settled = True
                except _NoSolution as ns:
                    x_un, st, v, i, its, vref = ns.state
                    settled = False
                except ConvergenceError as e:
                    raise self._diagnosed(e, track, x, p) from None
                total_it += its
                vbus = (v0b + vref if island else v0b) - a.T @ i
                vsub = vbus[self.sub_bus]
                block = conducting & ~self.sub_reversible & (vsub > self.sub_e + self.tol_v)
                unblock = ~conducting & (vsub < self.sub_e - self.tol_v)
                if settled or block.any() or unblock.any():
                    break
                if alt:
                    alt = False
                    by_wess = not by_wess
                    x_un, st, vref = self._island_start(x_un, st, regen, p, pc, by_wess)
                else:
                    give_up = None
            if island:
                v0b = v0b + vref
                v0 = v0 + vref
            vref = float(vbus[0])
            if not (block.any() or unblock.any()):
                break
            conducting, single = _next_conducting(conducting, block, unblock, seen, single)
        else:
            k = int(np.flatnonzero(block | unblock)[0])
            raise ConvergenceError(
                f"power flow: rectifier states not settled in {self.max_outer} passes "
                f"({total_it} iterations); substation {self.sub_names[k]!r} at busbar voltage "
                f"{vsub[k]:.6g} V vs no-load {self.sub_e[k]:.6g} V")
        # results from the linear map (exact Kirchhoff for the final currents)
        v_lin = v0 - z @ i
        isub = geff * (self.sub_e - vsub)
        return Snapshot(self, track, x, p, v_lin, i, st % 5, vbus, isub, conducting, soc, dt_s,
                        total_it)

    def _island_start(self, x_un, st, regen, p, pc, by_wess):
        """Start of the Newton iteration in an island: ``(x, states, V_ref)``.

        Otherwise Newton may find the low-voltage solution where line losses eat the
        surplus, or run off to infinite voltage, where sum(p/V) vanishes too.  The surplus
        raises the voltage until the lowest clamp with room holds it: ``by_wess``, the WESS
        that can charge, clamped at their charge thresholds (first choice when they can
        take the surplus: offered regeneration less traction, line losses neglected), the
        braking trains free; else the braking trains clamped at V_max and those WESS at
        their charge limits.  Near the borderline, where the line losses decide, the first
        choice may be the wrong one; the caller then tries the other.
        """
        n = p.shape[0]
        x_un = x_un.copy()
        st = st.copy()
        brake = np.flatnonzero(regen)
        wch = np.flatnonzero(pc > 0.0)
        if by_wess and wch.size:
            vref = float(self.wess_v_charge[wch].min())
            x_un[brake] = vref
            st[brake] = brake * 5
            x_un[n + wch] = 0.5 * pc[wch] / self.wess_v_charge[wch]
            st[n + wch] = (n + wch) * 5 + 3
        else:
            vref = self.v_max
            x_un[brake] = 0.5 * p[brake] / self.v_max   # a current inside the band
            st[brake] = brake * 5 + 1
            x_un[n + wch] = self.v_max
            st[n + wch] = (n + wch) * 5 + 4
        return x_un, st, vref

    def _diagnosed(self, e: ConvergenceError, track, x, p) -> ConvergenceError:
        """The error with the element named: ``element`` (index: trains, then WESS),
        ``element_name``, ``iteration`` and ``residual_v`` attributes and in the message."""
        k = getattr(e, "element", None)
        n = x.shape[0]
        if k is None:
            who = None
        elif k < n:
            kind = "regenerating" if p[k] < 0 else "motoring"
            who = (f"train {k} ({kind}, {p[k] / 1e3:.1f} kW requested, track {int(track[k])}, "
                   f"chainage {x[k]:.1f} m)")
        else:
            who = f"WESS {self.wess_names[k - n]!r}"
        out = ConvergenceError(f"{who}: {e}" if who else str(e))
        out.element = k
        out.element_name = who
        out.iteration = getattr(e, "iteration", None)
        out.residual_v = getattr(e, "residual_v", None)
        return out


class TickWork:
    """Preallocated arrays of a network's per-tick solve (:meth:`Network.solve` with
    ``out=``): one compiled call (``power._kernel.tick_solve``) solves the tick, computes its
    ledger terms (:class:`power.ledger.LedgerTerms` order), the WESS state of charge after it
    and which trains must re-run their tick, and keeps the solution as the next solve's warm
    start; :meth:`book` adds the tick to a day's sums (``power._kernel.tick_finish``). No
    :class:`~power.results.Snapshot` is built unless :meth:`snapshot` asks for one (the
    numbers are the same: the same compiled solve and ledger).

    Before a solve set ``aux_w`` (per train [W]), ``restep_ok`` (bool per train, or None: no
    re-run possible), ``curtail_tol_w`` [W] and ``max_move_m`` [m] (the warm start's fit).
    After it: ``n`` trains, ``iterations``, ``warm_started``, ``terms()``, ``train_voltage_v``,
    ``n_restep`` with ``restep_mask`` and ``restep_cap_w`` (traction cap of a re-run [W]),
    ``soc_after``.
    """

    def __init__(self, net: Network, capacity: int = 16) -> None:
        if net.backend != "numba":
            raise ValueError("TickWork needs the compiled backend (numba)")
        self.net = net
        mb, ns, nw = net.bus_x.size, len(net.sub_names), net.n_wess
        self._mb, self._ns, self._nw = mb, ns, nw
        self.out = np.zeros(_kernel.O_VBUS + mb + ns + nw)
        self.out[_kernel.O_N] = -1.0
        self.code = 0
        self.volt = _EMPTY_F
        self._dt = 1.0
        self.aux_w = _EMPTY_F
        self.restep_ok = None
        self.curtail_tol_w = 0.0
        self.max_move_m = 0.0
        self._soc_before = net.wess_soc_initial
        self._alloc(max(int(capacity), 1))

    def _alloc(self, cap: int) -> None:
        nw, ns = self._nw, self._ns
        wf = np.zeros((5, cap + nw))
        wi = np.zeros((2, cap + nw), np.int64)
        wb = np.zeros((2, max(cap, ns)), bool)
        if getattr(self, "wf", None) is not None:          # keep the stored solution
            m = self.wf.shape[1]
            wf[:, :m], wi[:, :m] = self.wf, self.wi
            wb[:, :self.wb.shape[1]] = self.wb
        self.wf, self.wi, self.wb = wf, wi, wb
        # the solve's scratch (float, int, bool: power._kernel.tick_scratch_sizes)
        nf, ni, nb = _kernel.tick_scratch_sizes(self.net._pack_i, cap)
        self.sf, self.si, self.sb = np.empty(nf), np.empty(ni, np.int64), np.empty(nb, bool)
        self.capacity = cap
        self._no_restep = np.zeros(cap, bool)

    def solve(self, track, chainage_m, power_w, state, dt_s, rating_w, max_current_a, cutout_v,
              warm: bool) -> "TickWork":
        """See :meth:`Network.solve` (``out=``). Sets ``code`` (status + 8 warm-started + 16 x
        re-steps + 2**24 x iterations) and ``volt`` (the trains' voltages [V], a new array)."""
        net = self.net
        # (the checks cost more than the solve: `is` on the dtype singletons, no copies)
        nd = np.ndarray
        if not (track.__class__ is nd and track.dtype is _I64):
            track = np.asarray(track, np.int64)
        if not (chainage_m.__class__ is nd and chainage_m.dtype is _F64):
            chainage_m = np.asarray(chainage_m, float)
        if not (power_w.__class__ is nd and power_w.dtype is _F64):
            power_w = np.asarray(power_w, float)
        n = len(chainage_m)
        if n == 0 or chainage_m.ndim != 1:
            return self._load(net.solve(track, chainage_m, power_w, state, dt_s, rating_w,
                                        max_current_a, cutout_v), dt_s)
        soc = net.wess_soc_initial if state is None else state
        if not (soc.__class__ is nd and soc.dtype is _F64 and len(soc) == self._nw):
            soc = np.array(soc, float)
            if soc.shape != (self._nw,):
                raise ValueError(f"state must hold {self._nw} WESS states of charge, "
                                 f"got shape {soc.shape}")
        if not dt_s > 0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        if n > self.capacity:
            self._alloc(max(n, 2 * self.capacity))
        rate = power_w if rating_w is None else (
            rating_w if rating_w.__class__ is nd and rating_w.dtype is _F64
            else np.asarray(rating_w, float))
        imax = net._fill(n, np.inf) if max_current_a is None else (
            max_current_a if max_current_a.__class__ is nd and max_current_a.dtype is _F64
            else np.asarray(max_current_a, float))
        vcut = net._fill(n, np.nan) if cutout_v is None else (
            cutout_v if cutout_v.__class__ is nd and cutout_v.dtype is _F64
            else np.asarray(cutout_v, float))
        ok = self.restep_ok
        aux = self.aux_w
        if len(aux) < n:
            aux = net._fill(n, 0.0)
        self._soc_before = soc
        self._dt = dt_s
        self.volt = volt = np.empty(n)
        args = (net._pack_f, net._pack_i, net._pack_m, track, chainage_m, power_w, rate, imax,
                vcut, aux, self._no_restep if ok is None else ok, soc, float(dt_s),
                self.max_move_m, warm, ok is not None, self.curtail_tol_w, self.wf, self.wi,
                self.wb, self.out, volt, *net._bus_cache, self.sf, self.si, self.sb)
        self.code = code = _kernel.tick_solve(*args)
        status = code & 7
        fills = 0
        while status == 7:
            # a rectifier pattern the cache does not hold: computed and stored, then the same
            # solve again (at most max_outer patterns a solve: bus_cache_layout)
            fills += 1
            if fills > net._bus_cache[1].shape[0]:
                raise RuntimeError("power flow: the cache of rectifier patterns does not settle")
            self.fill_pattern()
            self.code = code = _kernel.tick_solve(*args)
            status = code & 7
        if status == 0:
            return self
        if status == 6:
            raise ValueError("track, chainage_m, power_w, rating_w, max_current_a and cutout_v "
                             "must be 1-D arrays of one length")
        if code & 8:
            # a warm start is only a start: the caller solves cold
            err = ConvergenceError(f"warm-started solve failed (status {status})")
            err.warm_started = True
            raise err
        # a cold failure: the Snapshot path diagnoses it, or finds the answer by spilling
        try:
            snap = net.solve(track, chainage_m, power_w, soc, dt_s, rating_w, max_current_a,
                             cutout_v)
        except ConvergenceError as e:
            e.warm_started = False
            raise
        return self._load(snap, dt_s)

    def fill_pattern(self) -> None:
        """Compute and cache (``power._kernel.bus_fill``) the rectifier pattern the last solve
        on this work area did not find in the network's cache (status 7: the pattern is in
        the scratch ``sb`` at ``out[O_ELEM]``); the same solve then finds it."""
        net = self.net
        _kernel.bus_fill(net._pack_f, net._pack_i, net._pack_m, self.sb,
                         int(self.out[_kernel.O_ELEM]), *net._bus_cache)

    def _load(self, snap: Snapshot, dt_s) -> "TickWork":
        """A snapshot solved by the Snapshot path into the work area."""
        n = snap.n_trains
        if n > self.capacity:
            self._alloc(max(n, 2 * self.capacity))
        ok = self.restep_ok
        aux = self.aux_w if self.aux_w.shape[0] >= n else np.zeros(n)
        self._soc_before = snap.soc_before
        self._dt = dt_s
        stored = 0.0
        for w in snap.wess_stored_w.tolist():
            stored += w
        _kernel.tick_store(self.net._pack_i, snap.chainage_m, snap.track, snap.requested_w,
                           snap.voltage_v, snap.current_a, np.asarray(snap.state, np.int64),
                           snap.bus_voltage_v, snap.substation_current_a,
                           np.asarray(snap.substation_conducting, bool), snap.iterations,
                           snap.ledger_array(), np.asarray(snap.soc, float), stored, aux,
                           self._no_restep if ok is None or n == 0 else ok, float(dt_s),
                           ok is not None and n > 0, self.curtail_tol_w, self.wf, self.wi,
                           self.wb, self.out)
        self.code = 16 * int(self.out[_kernel.O_NCUT]) + (snap.iterations << 24)
        self.volt = snap.train_voltage_v.copy()
        return self

    # ------------------------------------------------------------------ the stored solution
    @property
    def n(self) -> int:
        """Trains of the stored solution (-1: none yet)."""
        return int(self.out[_kernel.O_N])

    @property
    def iterations(self) -> int:
        return int(self.out[_kernel.O_ITS])

    @property
    def warm_started(self) -> bool:
        return bool(self.code & 8)

    @property
    def n_restep(self) -> int:
        return (self.code >> 4) & 0xFFFFF

    @property
    def train_voltage_v(self) -> np.ndarray:
        return self.wf[0, :self.n].copy()

    @property
    def restep_mask(self) -> np.ndarray:
        return self.wb[0, :self.n].copy()

    @property
    def restep_cap_w(self) -> np.ndarray:
        """Traction cap of each re-run train [W] (granted less auxiliaries; others undefined)."""
        return self.wf[4, :self.n].copy()

    @property
    def soc_after(self) -> np.ndarray:
        o = _kernel.O_VBUS + self._mb + self._ns
        return self.out[o:o + self._nw].copy()

    def terms(self) -> LedgerTerms:
        return LedgerTerms.from_array(self.out[:16])

    def snapshot(self) -> Snapshot:
        """The stored solution as a :class:`~power.results.Snapshot` (copies; needs the
        SoC before the tick: the one the solve was given)."""
        n, nw, mb, ns = self.n, self._nw, self._mb, self._ns
        if n < 0:
            raise ValueError("nothing solved yet")
        m, o = n + nw, _kernel.O_VBUS
        return Snapshot(self.net, self.wi[1, :n].copy(), self.wf[2, :n].copy(),
                        self.wf[3, :n].copy(), self.wf[0, :m].copy(), self.wf[1, :m].copy(),
                        self.wi[0, :m].copy(), self.out[o:o + mb].copy(),
                        self.out[o + mb:o + mb + ns].copy(), self.wb[1, :ns].copy(),
                        np.array(self._soc_before, float), float(self._dt), self.iterations)

    def book(self, ledger_sums, rows, soc_rows, k, burn, nburn, t, dt_s):
        """Add the stored solution, held for ``dt_s`` [s] from ``t`` [s], to a day's sums (see
        ``power._kernel.tick_finish``; ``soc_rows``: float32, a row of n_wess per tick)."""
        return _kernel.tick_finish(self.net._pack_i, self.wf, self.wi, self.out, ledger_sums,
                                   rows, soc_rows, k, burn, nburn, float(t), float(dt_s),
                                   float(self.net.v_cl))


def build_network(cfg: NetworkConfig, **kw) -> Network:
    """Arrays of ``cfg`` (once per network); see :class:`Network` for options."""
    return Network(cfg, **kw)


def _next_conducting(conducting, block, unblock, seen, single):
    """The rectifiers' next conducting set: every violator flips at once, until that cycles;
    from then on only the lowest-index violator (Murty's least-index rule, finite for the
    linear complementarity problem of a P-matrix such as this network's). Returns (set, single)."""
    seen.add(conducting.tobytes())
    newc = (conducting & ~block) | unblock
    if single or newc.tobytes() in seen:
        single = True
        k = int(np.flatnonzero(block | unblock)[0])
        newc = conducting.copy()
        newc[k] = not newc[k]
    return newc, single
