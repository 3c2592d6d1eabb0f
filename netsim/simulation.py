"""The multi-train simulation of one service day (SimPy).

* One SimPy process per trip: it waits for its scheduled departure, runs each segment, dwells,
  and never departs before the scheduled time. A segment follows the plan for the time the
  timetable gives it (a cached plan for the scheduled running time; flat-out when late).
* Fixed-block signalling: each block section of each track is a ``simpy.Resource`` of
  capacity 1. A block process per trip requests the blocks of its route in order; the train's
  movement authority ends at the end of the last block it holds, so a follower brakes to and
  waits at a red signal and goes when the block ahead clears (the leader's tail leaves it).
* A clock process steps every train on the line each tick (after all other events of that
  instant: it is scheduled at a lower priority), then asks the supply for the tick through
  the array protocol :class:`netsim.supply.Supply` (tracks, chainages, powers, ratings in;
  voltages, re-step caps and mask out): with the ideal supply every train gets what it
  asks; with the network supply the power flow is solved with the trains' tick-average
  powers and the voltages limit the next tick's traction (see :mod:`netsim.coupling`).
  When nothing else is due before the next tick, the clock takes it at once instead of a
  round through SimPy's queue (``_Environment.skip``; the order of events is SimPy's).
* The batch step: each train on the line has a slot, a row of the day's arrays (its kernel
  state, energy counters, movement authority's curve and flat fields: netsim.tps F_*, E_*),
  and one compiled call (:func:`netsim._tps_kernel.step_trains`) steps every train of a tick
  and returns what the supply and the Python side need (chainages, powers, speeds, the
  re-step mask, arrivals, and flags for the few trains with an event: a signal stop, a
  departure, a curtailment, a re-plan due). Python per tick is then constant in the number
  of trains but for those events; the network's re-steps are one more call each round.
  :meth:`DaySimulation._step_train` (one train, any kernel) is the reference
  (``SimOptions.batch=False``, and always without numba); the two give the same day.

Deterministic: no randomness, and SimPy orders simultaneous events by (time, priority, id).
"""

from __future__ import annotations

import math
import sys
import time as _time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import simpy

from netsim.foundation.errors import ConvergenceError, InputError
from netsim.line import Line, Path
from netsim.driving import replan_rest, resume_run
from netsim.planning import CoastingPlanner, Planner
from netsim.supply import IdealSupply, Supply
from netsim import tps
from netsim.tps import (ENERGY_KEYS, F_ARR_T, F_AUX, F_CURT_AT, F_DIR, F_FSP, F_HAS_MA, F_HAS_RUN,
                        F_EXIT, F_INDEX, F_JUNCTION, F_LEN, F_MA_LEN, F_ON, F_ORIGIN, F_POWER, F_READY,
                        F_RUNNING, F_SIGNAL,
                        F_STALE, F_TRACK, FL_CURTAILED, FL_DEPART, FL_ERROR, FL_REPLAN,
                        FL_SIGNAL_STOP, NE, NF, NO, O_EVENT, O_POWER, O_VOLT, O_X,
                        DrivingPlan, SegmentRun, StallError)
from netsim.foundation.units import J_PER_KWH
from netsim.vehicle import TrainParams

CLOCK_PRIORITY = 2          # after NORMAL (1) and URGENT (0) events of the same instant
DEFAULT_TICK_S = 1.0
DEFAULT_MIN_DWELL_S = 20.0  # shortest dwell of a late train [s] (assumption)
DEFAULT_ASPECTS = 3         # three-aspect signals: a train sees two blocks ahead
LOW_COAST_M_PER_S = 3.0     # a coasting train this slow, far from its stop, re-plans [m/s]
CURTAIL_REPLAN_S = 10.0     # traction curtailed this long since the last plan: re-plan [s]
# re-plans predict the rest of the leg at this step (or the tick, if longer) [s]: measured on the
# Babylon legs, 2-4 times faster than 1 s steps and within 0.4 s of their running time (the
# kernel ends its steps on events, so a longer step loses little)
REPLAN_DT_S = 2.0


def fmt_hms(t: float | None) -> str:
    if t is None or (isinstance(t, float) and math.isnan(t)):
        return ""
    t = int(round(t))
    return f"{t // 3600:02d}:{t % 3600 // 60:02d}:{t % 60:02d}"


# --------------------------------------------------------------------------- signalling

class _LateTimeout(simpy.events.Event):
    """A timeout processed after every other event of its instant (the clock tick)."""

    def __init__(self, env: simpy.Environment, delay: float) -> None:
        super().__init__(env)
        self._ok = True
        self._value = None
        env.schedule(self, CLOCK_PRIORITY, delay)


class Block:
    __slots__ = ("track", "index", "start_m", "end_m", "res", "exit_m")

    def __init__(self, env, track: int, index: int, start_m: float, end_m: float) -> None:
        self.track, self.index, self.start_m, self.end_m = track, index, start_m, end_m
        self.res = simpy.Resource(env, capacity=1)
        # the far end a train clears, by the train's track: track 0 runs up the chainage
        # (TrainOnLine), every other track down it
        self.exit_m = (end_m, start_m)


def build_blocks(env, line: Line, tracks: int, default_block_length_m: float) -> list[list[Block]]:
    b = line.block_boundaries_m(default_block_length_m)
    return [[Block(env, tr, i, b[i], b[i + 1]) for i in range(len(b) - 1)] for tr in range(tracks)]


# --------------------------------------------------------------------------- per trip state

@dataclass
class StopRecord:
    station: str
    stop_sequence: int
    sched_arr: float | None
    sched_dep: float | None
    arr: float | None = None
    dep: float | None = None
    plan: str = ""
    # the leg that arrives here: waiting at signals, signal stops, re-plans, net energy
    signal_wait_s: float = 0.0
    signal_stops: int = 0
    replans: int = 0
    net_energy_kwh: float = 0.0


_E = {k: i for i, k in enumerate(ENERGY_KEYS)}


class _Energy:
    """A train's energy counters and driver state by name (tps.ENERGY_KEYS) over its row of
    the day's energy array (a row of its own off the line)."""

    __slots__ = ("row",)

    def __init__(self, row: np.ndarray) -> None:
        self.row = row

    def __getitem__(self, k: str) -> float:
        return self.row[_E[k]]

    def __setitem__(self, k: str, v: float) -> None:
        self.row[_E[k]] = v

    def copy(self) -> "_Energy":
        return _Energy(self.row.copy())

    def update(self, other: "_Energy") -> None:
        self.row[:] = other.row

    def as_dict(self) -> dict[str, float]:
        return dict(zip(ENERGY_KEYS, self.row.tolist()))


def _slot_field(k: int, doc: str) -> property:
    """A TrainOnLine attribute kept in its row of the day's field array (FS[slot, k])."""
    def get(self):
        return float(self._f[k])

    def put(self, value) -> None:
        self._f[k] = value
    return property(get, put, doc=doc)


class TrainOnLine:
    """A trip's train while it is on the line (from first departure to last arrival).

    The fields the batch step reads or writes live in the train's row of the day's arrays
    (``_f``: tps.F_*, ``energy``: tps.E_*), a row of its own while it is off the line."""

    tick_power_w = _slot_field(F_POWER, "tick-average electrical power [W] (+ draw, - regen)")
    curtail_traced_at = _slot_field(F_CURT_AT, "the tick a curtailment was last traced [s]")
    arrival_time = _slot_field(F_ARR_T, "arrival at the end of the current leg [s]")
    on_line_since = _slot_field(F_ON, "when it joined the line [s]")
    ready_at = _slot_field(F_READY, "when the current leg may start [s]")
    seg_origin_m = _slot_field(F_ORIGIN, "chainage of the current leg's origin [m]")

    @property
    def first_step_pending(self) -> bool:
        return self._f[F_FSP] != 0.0

    @first_step_pending.setter
    def first_step_pending(self, value: bool) -> None:
        self._f[F_FSP] = 1.0 if value else 0.0

    @property
    def run(self) -> SegmentRun | None:
        """The current leg's run (its attributes brought up to date after a batch step)."""
        r = self._run
        if r is not None and self._f[F_STALE] != 0.0:
            self._f[F_STALE] = 0.0
            r.pull()
        return r

    @run.setter
    def run(self, r: SegmentRun) -> None:
        self._run = r
        self._f[F_STALE] = 0.0
        self._f[F_HAS_RUN] = 1.0
        self.sim._bind_run(self, r)

    def __init__(self, sim: "DaySimulation", trip, tp: TrainParams) -> None:
        self.sim = sim
        self.trip = trip
        self.tp = tp
        self.direction = 1 if trip.direction == "eastbound" else -1
        self.track = 0 if self.direction > 0 else 1
        # on a network (sim.signalling) the trip's route is its line, its blocks are shared
        # with the other routes over the same track (netsim.interlocking)
        sig = sim.signalling
        self.line = line = sim.line if sig is None else sig.network.route(trip.route).line
        self.chain = [line.station(s.station).chainage_m for s in trip.stops]
        self.records = [StopRecord(s.station, s.stop_sequence, s.arrival_s, s.departure_s)
                        for s in trip.stops]
        lo, hi = min(self.chain[0], self.chain[-1]), max(self.chain[0], self.chain[-1])
        track_blocks = sim.blocks[self.track] if sig is None else sig.blocks[trip.route][self.track]
        blocks = [b for b in track_blocks if b.end_m > lo + 1e-6 and b.start_m < hi - 1e-6]
        self.junctions: list[tuple[Any, Any, float]] = []   # held: (junction, request, chainage)
        self.route = blocks if self.direction > 0 else blocks[::-1]
        # where the head passes each route block's signal (its entry) [m chainage]
        self._entry_m = [b.start_m if self.direction > 0 else b.end_m for b in self.route]
        self.length_m = tp.length_m
        self.slot = -1                   # its row of the day's arrays while on the line
        self._f = np.zeros(NF)
        self._f[F_DIR] = self.direction
        self._f[F_TRACK] = self.track
        self._f[F_ARR_T] = math.nan
        self._run: SegmentRun | None = None
        self._f[F_LEN] = self.length_m
        self.aux_w = tp.auxiliary_power_w
        self._f[F_AUX] = self.aux_w
        self.granted: list[tuple[Block, Any]] = []     # held blocks, in route order
        # signals passed along the route (-1: standing before the first one); with n-aspect
        # signals the driver reads n - 1 blocks beyond the last signal passed (docs/signalling.md)
        self.last_signal = -1
        self.lookahead = max(1, sim.aspects - 1)
        self.signal_event = None         # the block process waits on it for the next signal
        self.signal_needed = -1
        self.leg_sched_arr = 0.0         # scheduled arrival at the end of the current leg [s]
        self.replans = 0
        self.curtail_traced_at = -1.0
        self.seg = -1
        self.seg_origin_m = self.chain[0]
        self.arrived_event = None
        self.ma_key: float | None = None
        self.voltage_v = float("nan")
        # per-train accumulators a re-run tick rolls back (the tick restores them); the
        # driver's state is kept here too so a re-run tick re-decides the same way
        self.energy = _Energy(np.zeros(NE))
        self.done = False
        self.index = -1
        self.note_release_at()

    # position of the head [m chainage]
    @property
    def head_m(self) -> float:
        if self.run is None:
            return self.seg_origin_m
        return self.seg_origin_m + self.direction * self.run.s

    @property
    def speed(self) -> float:
        return self.run.v if self.run is not None and not self.run.arrived else 0.0

    def ma_end_m(self) -> float:
        """Chainage where the movement authority ends (end of the last contiguous block held)."""
        if not self.granted:
            return self.head_m
        last = self.granted[-1][0]
        return last.end_m if self.direction > 0 else last.start_m

    def update_ma(self) -> None:
        run = self.run
        if run is None or run.arrived:
            return
        ma = self.ma_end_m()
        s_ma = self.direction * (ma - self.seg_origin_m)
        extended = self.ma_key is not None and (s_ma >= run.path.length_m - 1e-6 or s_ma > self.ma_key)
        if extended and self.energy["restricted"]:
            # the signal cleared after it slowed or stopped the train: re-decide the rest
            self.energy["restricted"] = 0.0
            self.energy["replan_due"] = 1.0
        if s_ma >= run.path.length_m - 1e-6:
            if self.ma_key is not None:
                run.set_movement_authority(None)
                self.sim._set_ma(self, None)
                self.ma_key = None
            return
        if self.ma_key != s_ma:
            curve = run.curves.signal_curve(max(s_ma, 0.0))
            run.set_movement_authority(curve)
            self.sim._set_ma(self, curve)
            self.ma_key = s_ma

    def release_cleared_blocks(self, head: float | None = None) -> None:
        """After a tick: note the signals the head passed (the block process may then ask for
        the next block) and release the junctions and blocks the tail has cleared. ``head``:
        the head's chainage [m] if the caller has it (the tick does)."""
        if head is None:
            head = self.head_m
        d = self.direction
        entries = self._entry_m
        k = self.last_signal + 1
        if k < len(entries) and (head - entries[k]) * d > 1e-6:
            k += 1
            while k < len(entries) and (head - entries[k]) * d > 1e-6:
                k += 1
            self.last_signal = k - 1
            ev = self.signal_event
            if ev is not None and not ev.triggered and self.last_signal >= self.signal_needed:
                ev.succeed()
        if self.junctions:
            tail = head - d * self.length_m
            while self.junctions and (tail - self.junctions[0][2]) * d > 1e-6:
                jn, req, _ = self.junctions.pop(0)      # the tail has cleared the junction
                jn.res.release(req)
                self.sim.trace(self.trip.trip_id, "junction_clear", jn.label)
        granted = self.granted
        if granted:
            # the block is clear when the tail has passed its far end (and the head is beyond)
            tail = head - d * self.length_m
            while granted and (tail - granted[0][0].exit_m[self.track]) * d > 1e-6:
                blk, req = granted.pop(0)
                blk.res.release(req)
                self.sim.trace(self.trip.trip_id, "block_clear", f"{blk.track}:{blk.index}")
        self.note_release_at()

    def note_release_at(self) -> None:
        """Where (head x direction [m]) the next call of :meth:`release_cleared_blocks` can
        change anything: the next signal or the tail clearing the first block held, less a
        metre (a conservative filter for the one-by-one tick, whose exact tests are the
        method's); and for the batch step, which makes those exact tests, the chainages they
        test against (the next signal, the first junction and the far end of the first block
        held; nan: none)."""
        d = self.direction
        f = self._f
        k = self.last_signal + 1
        if k < len(self._entry_m):
            f[F_SIGNAL] = self._entry_m[k]
            at = self._entry_m[k] * d
        else:
            f[F_SIGNAL] = math.nan
            at = math.inf
        f[F_EXIT] = f[F_JUNCTION] = math.nan
        if self.granted:
            f[F_EXIT] = e = self.granted[0][0].exit_m[self.track]
            at = min(at, e * d + self.length_m)
        if self.junctions:                 # (the tail clearing the first junction held)
            f[F_JUNCTION] = jc = self.junctions[0][2]
            at = min(at, jc * d + self.length_m)
        self.release_at = at - 1.0

    def release_all(self) -> None:
        for blk, req in self.granted:
            blk.res.release(req)
        self.granted.clear()
        for jn, req, _ in self.junctions:
            jn.res.release(req)
        self.junctions.clear()
        self.note_release_at()


# --------------------------------------------------------------------------- the day's arrays

# the per-tick series (the first rows of the batch step's output, tps.O_*); train and track
# are int64 in the result
SERIES = ("time_s", "train", "chainage_m", "speed_m_per_s", "power_w", "voltage_v", "track")


def _new_output(n: int, old: np.ndarray | None = None) -> np.ndarray:
    """A buffer of the batch step's output rows (tps.O_*) for ``n`` train-ticks, ``old``'s
    columns first; voltages nan until a supply gives them."""
    out = np.empty((NO, n))
    out[O_VOLT] = math.nan
    if old is not None:
        out[:, :old.shape[1]] = old
    return out


class _Environment(simpy.Environment):
    """SimPy's environment, and :meth:`skip`: the clock moves on by one tick without a round
    through the event queue when nothing is scheduled before that tick (DaySimulation._clock)."""

    def skip(self, dt: float) -> bool:
        """Advance the time by ``dt`` if no event is due until then (the time then is what
        scheduling the tick would give: now + dt); whether it did."""
        t = self._now + dt
        if self.peek() > t:
            self._now = t
            return True
        return False

    def skip_to(self, t: float) -> None:
        """The clock is at ``t`` (the end of ticks the batch step ran at once, with no event due
        until then)."""
        assert self.peek() > t >= self._now
        self._now = t


def _widened(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` with at least ``n`` columns (at least twice as many), its values kept."""
    b = np.zeros((a.shape[0], max(n, 2 * a.shape[1])))
    b[:, :a.shape[1]] = a
    return b


class _Slots:
    """The rows of the trains on the line, as the batch step reads and writes them
    (netsim._tps_kernel.step_trains): kernel data (DP), movement authority's curve (MP),
    kernel state (ST), energy counters (EN), fields (FS), and the state before the tick's
    step (SNAP_*: the network's re-steps rewind to it). A train keeps its slot while it is on
    the line; the arrays grow by doubling (the rows of the trains are then bound anew)."""

    def __init__(self, n: int = 16) -> None:
        self.n = 0
        self.free: list[int] = []
        self.DP = np.zeros((0, 1024))
        self.MP = np.zeros((0, 256))
        self.ST = np.zeros((0, tps.NS_STATE))
        self.EN = np.zeros((0, NE))
        self.FS = np.zeros((0, NF))
        self.SNAP_ST = np.zeros((0, tps.NS_STATE))
        self.SNAP_EN = np.zeros((0, NE))
        self.grow([], n)

    def grow(self, trains: list[TrainOnLine], n: int | None = None) -> None:
        old = self.n
        n = n or 2 * old
        for name in ("DP", "MP", "ST", "EN", "FS", "SNAP_ST", "SNAP_EN"):
            a = getattr(self, name)
            b = np.zeros((n, a.shape[1]))
            b[:old] = a
            setattr(self, name, b)
        self.n = n
        self.free.extend(range(n - 1, old - 1, -1))     # (the lowest first)
        for tr in trains:                               # their rows are in the new arrays
            k = tr.slot
            tr._f, tr.energy.row = self.FS[k], self.EN[k]
            run = tr._run
            if run is not None and run._kd is not None:
                run._st = self.ST[k]


_kernels: list = []


def _batch_kernel():
    """(netsim._tps_kernel.step_trains, step_ticks), compiled for the one signature the day
    calls them with (their entry points, as tps does), or None where the compiled kernel is
    not used."""
    if tps.KERNEL != "compiled" or tps._compiled_kernel() is None:
        return None
    if not _kernels:
        k = tps._kernel_module
        f1, f2, i1 = "float64[::1]", "float64[:, ::1]", "int64[::1]"
        # DP MP ST EN FS SNAP_ST SNAP_EN, idx sel caps OUT col FL XS PS RK
        arrays = ", ".join((f2,) * 7 + (i1, i1, f1, f2, "int64", i1, f1, f1, "boolean[::1]"))
        _kernels.append(tps._entry_point(k.step_trains, f"UniTuple(int64, 2)({arrays}, float64, float64, "
                                                         "boolean, boolean, boolean, float64, float64)"))
        _kernels.append(tps._entry_point(k.step_ticks, f"Tuple((int64, int64, int64, float64))({arrays}, "
                                                        "float64, float64, float64, int64, float64, float64)"))
    return _kernels


# the compiled coupled loop (netsim._coupled_kernel) with a supply that offers it
# (Supply.tick_loop: the chain network's fast path); False: a compiled call per tick and per
# re-step round from Python (DaySimulation._tick_network, the loop's reference)
COUPLED_LOOP = True
_loop: list = []
_ck = None                    # netsim._coupled_kernel, once loaded


def _loop_kernel():
    """netsim._coupled_kernel.coupled_ticks (numba's dispatcher: it checks the arguments'
    types; its compiled entry point was slower in the day, 1.00 against 0.88 s a weekday),
    or None where it cannot load."""
    if not _loop:
        global _ck
        try:
            from netsim import _coupled_kernel as _ck
        except ImportError:
            return None
        _loop.append(_ck.coupled_ticks)
    return _loop[0]


# --------------------------------------------------------------------------- perturbations

@dataclass(frozen=True)
class Perturbation:
    """Seeded disturbances for delay studies.

    * initial delay: each trip's first departure is late, with probability ``initial_p``, by
      an exponentially distributed time of mean ``initial_mean_s`` [s];
    * dwell extension: at each intermediate stop, with probability ``dwell_p``, the dwell is
      longer by an exponentially distributed time of mean ``dwell_mean_s`` [s].

    The draws come from ``numpy.random.default_rng(seed)`` in the day's trip order (first
    departure, then trip id), two numbers per trip and per intermediate stop whether used or
    not, so the same seed gives the same disturbances whatever the supply or planner."""

    initial_p: float = 0.0
    initial_mean_s: float = 0.0
    dwell_p: float = 0.0
    dwell_mean_s: float = 0.0
    seed: int = 0
    initial_dist: str = "exp"          # "exp" (exponential) | "fixed" (exactly the mean)
    dwell_dist: str = "exp"

    SPEC = "initial=P:MEAN_S[:exp|fixed],dwell=P:MEAN_S[:exp|fixed] (e.g. initial=0.3:120,dwell=0.1:30)"

    @classmethod
    def parse(cls, text: str, seed: int = 0) -> "Perturbation":
        vals: dict[str, tuple[float, float, str]] = {}
        for part in filter(None, (p.strip() for p in text.split(","))):
            key, _, rest = part.partition("=")
            fields = rest.split(":")
            dist = fields[2] if len(fields) == 3 else "exp"
            try:
                p, m = (float(fields[0]), float(fields[1])) if len(fields) in (2, 3) else (math.nan,) * 2
            except ValueError:
                p = m = math.nan
            if key not in ("initial", "dwell") or key in vals or not (0.0 <= p <= 1.0) \
                    or not (0.0 <= m < math.inf) or dist not in ("exp", "fixed"):
                raise InputError(f"'{part}': expected {cls.SPEC}, P in [0, 1], MEAN_S >= 0",
                                 where="--perturb")
            vals[key] = (p, m, dist)
        if not vals:
            raise InputError(f"expected {cls.SPEC}", where="--perturb")
        ip, im, idist = vals.get("initial", (0.0, 0.0, "exp"))
        dp, dm, ddist = vals.get("dwell", (0.0, 0.0, "exp"))
        return cls(ip, im, dp, dm, int(seed), idist, ddist)

    def draw(self, trips: list) -> dict[str, tuple[float, list[float]]]:
        """trip_id -> (initial delay [s], dwell extension per stop index [s])."""
        rng = np.random.default_rng(self.seed)
        out = {}
        for trip in trips:
            u, x = rng.random(), rng.exponential(1.0)
            init = (x if self.initial_dist == "exp" else 1.0) * self.initial_mean_s if u < self.initial_p else 0.0
            ext = [0.0] * len(trip.stops)
            for i in range(1, len(trip.stops) - 1):
                u, x = rng.random(), rng.exponential(1.0)
                ext[i] = (x if self.dwell_dist == "exp" else 1.0) * self.dwell_mean_s if u < self.dwell_p else 0.0
            out[trip.trip_id] = (init, ext)
        return out

    def describe(self) -> dict[str, Any]:
        return {"initial_p": self.initial_p, "initial_mean_s": self.initial_mean_s,
                "initial_distribution": self.initial_dist, "dwell_p": self.dwell_p,
                "dwell_mean_s": self.dwell_mean_s, "dwell_distribution": self.dwell_dist,
                "seed": self.seed}


# --------------------------------------------------------------------------- the day

@dataclass
class SimOptions:
    tick_s: float = DEFAULT_TICK_S
    min_dwell_s: float = DEFAULT_MIN_DWELL_S
    default_block_length_m: float = 1500.0
    record_series: bool = True
    perturbation: "Any" = None        # netsim.simulation.Perturbation (None: none)
    failure_dir: str = "."            # where a network failure's snapshot CSV is written
    progress: bool = False
    trace: bool = False
    # step every train of a tick in one compiled call (netsim._tps_kernel.step_trains);
    # False, or without numba: one train at a time (DaySimulation._step_train, the reference)
    batch: bool = True


@dataclass
class DayResult:
    service_id: str
    trips: int
    stop_rows: list[dict[str, Any]]
    trip_rows: list[dict[str, Any]]
    series: dict[str, np.ndarray]
    summary: dict[str, Any]
    events: list[tuple[float, str, str, str]] = field(default_factory=list)
    wall_s: float = 0.0
    trip_ids: list[str] = field(default_factory=list)     # series "train" index -> trip_id
    supply_series: dict[str, np.ndarray] = field(default_factory=dict)
    shared_from: str | None = None    # the service day simulated for this one (same trips)

    def relabelled(self, service_id: str, trip_ids: dict[str, str]) -> "DayResult":
        """This day's result for another service day with the same trips under other ids
        (``trip_ids``: this day's trip id -> the other's; the trips must be the same in the
        simulation's order, :func:`same_service`): what simulating that day gives, without
        simulating it. The series arrays are shared (read-only use)."""
        t0 = _time.perf_counter()
        stop_rows = [{**r, "service_id": service_id, "trip_id": trip_ids[r["trip_id"]]}
                     for r in self.stop_rows]
        trip_rows = [{**r, "trip_id": trip_ids[r["trip_id"]]} for r in self.trip_rows]
        summary = {**self.summary, "service_id": service_id,
                   "largest_delays": largest_delays(trip_rows)}
        events = [(t, trip_ids.get(tid, tid), what, where) for t, tid, what, where in self.events]
        return DayResult(service_id, self.trips, stop_rows, trip_rows, dict(self.series), summary,
                         events, _time.perf_counter() - t0, [trip_ids[t] for t in self.trip_ids],
                         dict(self.supply_series), shared_from=self.service_id)


def simulation_order(trips) -> list:
    """The order a day's trips are simulated in: first departure, then trip id."""
    return sorted(trips, key=lambda tp_: (DaySimulation._first_dep(tp_), tp_.trip_id))


def same_service(a: list, b: list) -> dict[str, str] | None:
    """Whether two days run the same trips (same direction, stops, times, vehicle and load,
    taken in the simulation's order; only the ids and the service day differ), so that one
    simulation serves both: then a's trip id -> b's, else None."""
    if len(a) != len(b):
        return None
    a, b = simulation_order(a), simulation_order(b)
    for x, y in zip(a, b):
        if (x.direction, x.stops, x.vehicle, x.load) != (y.direction, y.stops, y.vehicle, y.load):
            return None
    ids = {x.trip_id: y.trip_id for x, y in zip(a, b)}
    return ids if len(set(ids.values())) == len(ids) else None


def largest_delays(trip_rows: list[dict[str, Any]], n: int = 5) -> list[dict[str, Any]]:
    """The ``n`` trips with the largest delay at a stop (ties by trip id), delayed trips only."""
    return [{"trip_id": r["trip_id"], "max_delay_s": r["max_delay_s"]}
            for r in sorted(trip_rows, key=lambda r: (-r["max_delay_s"], r["trip_id"]))[:n]
            if r["max_delay_s"] > 0.0]


class DaySimulation:
    def __init__(self, line: Line, trips: list, trains_for: Callable[[Any], TrainParams],
                 options: SimOptions | None = None, supply: Supply | None = None,
                 planner: Planner | None = None,
                 service_id: str = "", railway: Any = None) -> None:
        # railway: a netsim.infrastructure.Network; each trip then runs on its route
        # (trip.route), ``line`` (default: the first route's) only gives the signal aspects
        if line is None and railway is not None:
            line = next(iter(railway.routes.values())).line
        self.line = line
        self.signalling = None
        if railway is not None:
            from netsim.interlocking import NetworkSignalling
            if supply is not None and not isinstance(supply, IdealSupply) \
                    and not getattr(supply, "railway", False):
                raise ValueError("a railway network runs with the ideal supply or a railway's "
                                 "supply (netsim.coupling.RailwayNetworkSupply), not a line's")
        self.trips = list(trips)
        self.trains_for = trains_for
        self.opt = options or SimOptions()
        self.supply = supply or IdealSupply()
        self._feeds_every_train = bool(getattr(self.supply, "feeds_every_train", False))
        self.planner = planner or CoastingPlanner(self.opt.tick_s)
        self.service_id = service_id
        self.env = _Environment()
        self.blocks = build_blocks(self.env, line, max(2, line.spec.tracks), self.opt.default_block_length_m)
        if railway is not None:
            self.signalling = NetworkSignalling(self.env, railway, self.opt.default_block_length_m)
        self.aspects = line.aspects
        self.replan_wall_s = 0.0
        self.replan_runs = 0
        self.on_line: list[TrainOnLine] = []
        self.events: list[tuple[float, str, str, str]] = []
        self._wake = self.env.event()
        # the per-tick series, one column per train and tick: the batch step's output (its
        # first rows are SERIES) is written in place, the columns after the last tick's;
        # grown by doubling (without series, every tick's output is the first columns)
        self._series = _new_output(4096)
        self._n_series = 0
        self._booked = 0                 # the series columns whose powers are booked (_book_powers)
        self.trip_index: dict[str, int] = {}
        self._roster = None              # (track, rating, aux arrays, voltages ...) of on_line
        self._roster_dirty = True        # a train joined or left since it was built
        self.ticks = 0
        self._perturb: dict[str, tuple[float, list[float]]] = {}
        self.mech_residual_j = 0.0
        self.mech_scale_j = 0.0
        self._defer: list | None = None  # trace events held back (a re-plan in a batch step)
        self._batching = self.opt.batch and _batch_kernel() is not None
        # the legs' paths by (line, stations) and the planner's answers by (train, leg, running
        # time): a day asks for each once (the planner's answer is a function of them)
        self._paths: dict[tuple, Path] = {}
        self._plans: dict[tuple, tuple] = {}
        self._slots = _Slots()
        self._loop = None                # the supply's part of the compiled coupled loop

    # ------------------------------------------------------------------ slots
    def _join(self, tr: TrainOnLine) -> None:
        """The train joins the line: it gets a slot (its rows of the day's arrays)."""
        sl = self._slots
        if not sl.free:
            sl.grow(self.on_line)
        k = tr.slot = sl.free.pop()
        sl.FS[k] = tr._f
        sl.EN[k] = tr.energy.row
        tr._f, tr.energy.row = sl.FS[k], sl.EN[k]
        tr._f[F_INDEX] = tr.index
        self.on_line.append(tr)
        self._roster_dirty = True

    def _leave(self, tr: TrainOnLine) -> None:
        """The train has left the line: its rows become its own and its slot is free."""
        run = tr.run                       # (its attributes up to date)
        if run is not None and run._kd is not None:
            run._st = run._st.copy()
        tr._f, tr.energy.row = tr._f.copy(), tr.energy.row.copy()
        self._slots.free.append(tr.slot)
        tr.slot = -1
        self.on_line.remove(tr)
        self._roster_dirty = True

    def _bind_run(self, tr: TrainOnLine, run: SegmentRun) -> None:
        """A new run of a train on the line: a compiled one keeps its state in the train's
        row of the state array and its data in the train's row of DP."""
        if run._kd is None or tr.slot < 0:
            return
        sl = self._slots
        n = run._kd.shape[0]
        if n > sl.DP.shape[1]:
            sl.DP = _widened(sl.DP, n)
        sl.DP[tr.slot, :n] = run._kd
        run.bind_state(sl.ST[tr.slot])
        self._set_ma(tr, run.ma_curve)

    def _set_ma(self, tr: TrainOnLine, curve) -> None:
        """The train's movement authority's braking curve (None: none) into its row of MP."""
        if tr.slot < 0:
            return
        if curve is None:
            tr._f[F_HAS_MA] = 0.0
            return
        sl = self._slots
        a = curve.kernel_array()
        n = a.shape[0]
        if n > sl.MP.shape[1]:
            sl.MP = _widened(sl.MP, n)
        sl.MP[tr.slot, :n] = a
        tr._f[F_MA_LEN] = n
        tr._f[F_HAS_MA] = 1.0

    # ------------------------------------------------------------------ tracing
    def trace(self, trip_id: str, what: str, where: str = "", at: float | None = None) -> None:
        if self.opt.trace:
            ev = (round(self.env.now if at is None else at, 6), trip_id, what, where)
            (self.events if self._defer is None else self._defer).append(ev)

    # ------------------------------------------------------------------ processes
    def _trip_process(self, trip, tp: TrainParams):
        env = self.env
        tr = TrainOnLine(self, trip, tp)
        tr.index = self.trip_index[trip.trip_id]
        first_dep = trip.stops[0].departure_s
        if first_dep is None:
            first_dep = trip.stops[0].arrival_s
        pert = self._perturb.get(trip.trip_id)
        if pert is not None and pert[0] > 0:
            first_dep += pert[0]
            self.trace(trip.trip_id, "perturb_initial_delay", f"+{pert[0]:.1f} s", at=first_dep - pert[0])
        if first_dep > env.now:
            yield env.timeout(first_dep - env.now)
        env.process(self._block_process(tr))
        tr.on_line_since = env.now
        self._join(tr)
        self._kick()
        for i in range(len(trip.stops) - 1):
            rec = tr.records[i]
            sched_dep = trip.stops[i].departure_s if trip.stops[i].departure_s is not None else trip.stops[i].arrival_s
            if i > 0:
                ready = rec.arr + self.opt.min_dwell_s
                extra = pert[1][i] if pert is not None else 0.0
                if extra > 0:
                    self.trace(trip.trip_id, "perturb_dwell", f"{trip.stops[i].station} +{extra:.1f} s")
                wait = max(sched_dep, ready) + extra - env.now
                if wait > 0:
                    yield env.timeout(wait)
            sched_arr = trip.stops[i + 1].arrival_s
            if sched_arr is None:
                sched_arr = trip.stops[i + 1].departure_s
            pkey = (id(tr.line), trip.stops[i].station, trip.stops[i + 1].station)
            path = self._paths.get(pkey)
            if path is None:
                path = self._paths[pkey] = tr.line.path(pkey[1], pkey[2])
            available = sched_arr - max(env.now, sched_dep)
            tr.leg_sched_arr = sched_arr
            late = env.now - sched_dep
            if late > 0.5:
                # a late departure is a disturbance: the driver re-decides the leg for the time
                # left (the kernel's rule, never a new optimisation during the run)
                w0 = _time.perf_counter()
                curves = self.planner.curves_for(tp, path, tp.max_speed_m_per_s)
                rp = replan_rest(SegmentRun(tp, path, DrivingPlan(regen=True), curves=curves),
                                 available, max(self.opt.tick_s, REPLAN_DT_S))
                plan, kind = rp.plan, rp.kind
                tr.replans += 1
                self.replan_runs += rp.runs
                self.replan_wall_s += _time.perf_counter() - w0
                self.trace(trip.trip_id, "late_departure",
                           f"{trip.stops[i].station} +{late:.1f} s: {rp.kind} for {available:.1f} s"
                           f" (arrives in {rp.predicted_s:.1f} s)")
                curves = self.planner.curves_for(tp, path, min(plan.target_speed_m_per_s, tp.max_speed_m_per_s),
                                                 plan)
            else:
                # the planner's answer for this train, leg and running time (asked once a day)
                key = (id(tp), pkey, available)
                hit = self._plans.get(key)
                if hit is None:
                    plan, kind = self.planner.plan(tp, path, available)
                    curves = self.planner.curves_for(tp, path, min(plan.target_speed_m_per_s,
                                                                   tp.max_speed_m_per_s), plan)
                    hit = self._plans[key] = (plan, kind, curves, tp)
                plan, kind, curves, _ = hit
            tr.seg = i
            tr.seg_origin_m = tr.chain[i]
            tr.ready_at = env.now
            tr.run = SegmentRun(tp, path, plan, curves=curves)
            tr.ma_key = None
            tr.update_ma()
            tr.first_step_pending = True
            tr.arrived_event = env.event()
            tr._f[F_RUNNING] = 1.0
            self.trace(trip.trip_id, "ready", f"{trip.stops[i].station} {kind}")
            rec.plan = kind
            tr.energy["curtailed_s"] = 0.0
            e0, n0 = tr.energy.as_dict(), tr.replans
            yield tr.arrived_event
            nxt = tr.records[i + 1]
            nxt.arr = tr.arrival_time
            e1 = tr.energy.as_dict()
            nxt.signal_wait_s = e1["signal_wait_s"] - e0["signal_wait_s"]
            nxt.signal_stops = int(round(e1["signal_stops"] - e0["signal_stops"]))
            nxt.replans = tr.replans - n0
            nxt.net_energy_kwh = sum((e1[k] - e0[k]) * sg for k, sg in
                                     (("traction_j", 1), ("aux_j", 1), ("regen_j", -1))) / J_PER_KWH
            if tr.records[i + 1].sched_arr is not None:
                self.trace(trip.trip_id, "arrival_delay",
                           f"{trip.stops[i + 1].station} {tr.arrival_time - tr.records[i + 1].sched_arr:+.1f} s")
            tt = tr.run.totals
            # the segment's mechanical ledger: traction = resistance + grade + braking (+ KE = 0)
            resid = tt.traction_work_j - tt.resistance_work_j - tt.grade_work_j - tt.braking_work_j
            self.mech_residual_j += abs(resid)
            self.mech_scale_j += abs(tt.traction_work_j) + abs(tt.braking_work_j)
            self.trace(trip.trip_id, "arrive", trip.stops[i + 1].station)
        tr.done = True
        tr.release_all()
        self._leave(tr)
        self._finished.append(tr)

    def _block_process(self, tr: TrainOnLine):
        for k, blk in enumerate(tr.route):
            # block k is asked for once the driver can read its signal's aspect: when the head
            # has passed the signal lookahead blocks before it (three aspects: two blocks ahead)
            need = k - tr.lookahead
            if tr.last_signal < need:
                tr.signal_needed = need
                tr.signal_event = self.env.event()
                yield tr.signal_event
                tr.signal_event = None
                if tr.done:
                    return
            jn = None if self.signalling is None else self.signalling.junction_entered_by(
                tr.trip.route, tr.track, tr.direction, blk)
            if jn is not None:
                # the interlocking sets the route over the junction before the signal clears
                jreq = jn[0].res.request()
                if not jreq.triggered:
                    self.trace(tr.trip.trip_id, "junction_wait", jn[0].label)
                yield jreq
                tr.junctions.append((jn[0], jreq, jn[1]))
                tr.note_release_at()
                self.trace(tr.trip.trip_id, "junction_set", jn[0].label)
                if tr.done:
                    tr.release_all()
                    return
            req = blk.res.request()
            if not req.triggered:
                self.trace(tr.trip.trip_id, "signal_red", f"{blk.track}:{blk.index}")
            yield req
            if tr.done:
                blk.res.release(req)
                return
            tr.granted.append((blk, req))
            tr.note_release_at()
            self.trace(tr.trip.trip_id, "block_granted", f"{blk.track}:{blk.index}")
            tr.update_ma()

    def _kick(self) -> None:
        if not self._wake.triggered:
            self._wake.succeed()

    def _clock(self):
        env = self.env
        dt = self.opt.tick_s
        while True:
            if not self.on_line:
                self._wake = env.event()
                yield self._wake
            # the tick at t steps every train over (t - dt, t], after all other events at t
            yield _LateTimeout(env, dt)
            self._tick(env.now - dt, dt)
            # the next ticks, as long as nothing else is due before them (nothing else would
            # happen in between: SimPy would take the tick next)
            while self.on_line and env.skip(dt):
                self._tick(env.now - dt, dt)

    # ------------------------------------------------------------------ the tick
    def _roster_arrays(self, trains: list[TrainOnLine]):
        """(track, rating [W], auxiliaries [W], voltages [V] measured last tick, the track and
        train-index lists of the series, the vehicles' limits, the routes, and for the batch
        step the slots, the flags, all positions, no caps, the trains, and the ideal supply's
        chainage, power and re-step arrays) of the trains on the line: rebuilt only when a
        train joins or leaves."""
        old = self._roster
        if old is not None:               # the voltages the trains measured last tick
            for tr, v in zip(old[12], old[3].tolist()):
                tr.voltage_v = v
        n = len(trains)
        track = np.fromiter((tr.track for tr in trains), np.int64, n)
        aux = np.fromiter((tr.tp.auxiliary_power_w for tr in trains), float, n)
        # the current limit acts on the rating: full traction + auxiliaries
        rating = np.fromiter((tr.tp.max_power_w + tr.tp.auxiliary_power_w for tr in trains), float, n)
        volt = np.fromiter((tr.voltage_v for tr in trains), float, n)
        # the vehicles' electrical limits: line-current limit [A], low-voltage cutout [V]
        limits = {"max_current_a": np.fromiter((tr.tp.max_line_current_a for tr in trains), float, n),
                  "cutout_v": np.fromiter((tr.tp.low_voltage_cutout_v for tr in trains), float, n)}
        # on a railway the supply places the trains by route (route chainage, track of the route)
        routes = [tr.trip.route for tr in trains] if self.signalling is not None else None
        slots = np.fromiter((tr.slot for tr in trains), np.int64, n)
        self._roster_dirty = False
        return [track, rating, aux, volt, track.tolist(), [tr.index for tr in trains], limits, routes,
                slots, np.zeros(n, np.int64), np.arange(n), np.full(n, math.nan), list(trains),
                (np.empty(n), np.empty(n), np.empty(n, bool)), None]

    def _tick(self, t: float, dt: float) -> None:
        trains = self.on_line
        if not trains:
            return
        if self._roster_dirty or self._roster is None:
            self._roster = self._roster_arrays(trains)
        if self._batching:
            self._tick_batch(trains, self._roster, t, dt)
        else:
            self.ticks += 1
            self._tick_trains(trains, self._roster, t, dt)

    # -- the batch step (compiled: every train of the tick in one call) ----------------------
    def _tick_batch(self, trains, roster, t: float, dt: float) -> None:
        env = self.env
        slots, flags, every, no_caps = roster[8:12]
        sl = self._slots
        m = len(trains)
        col = self._reserve(m)
        buf = self._series
        if self._feeds_every_train:
            # a supply that gives every train what it asks (the ideal one): no caps, no
            # voltages, no re-steps; the ticks up to the next event that needs Python (a
            # train's or another process's) in one call; the powers are booked from the
            # series (IdealSupply.book_tick, _book_powers)
            xs, ps, rk = roster[13]
            n, nev, k, now = _kernels[1](sl.DP, sl.MP, sl.ST, sl.EN, sl.FS, sl.SNAP_ST, sl.SNAP_EN, slots,
                                         every, no_caps, buf, col, flags, xs, ps, rk, env.now, dt, env.peek(),
                                         (buf.shape[1] - col) // m, LOW_COAST_M_PER_S, CURTAIL_REPLAN_S)
            self.ticks += k
            if k > 1:
                env.skip_to(now)
                col += (k - 1) * m
                t = now - dt
            self._n_series = col + m
            if n:
                nev = self._step_batch(trains, slots, every, no_caps, col, flags, xs, ps, rk, t, dt, False, nev)
        elif self._loop is not None:
            # the compiled coupled loop: the ticks up to the next event that needs Python
            nev, col = self._tick_coupled(trains, roster, dt, col)
        else:
            self.ticks += 1
            nev = self._tick_network(trains, roster, t, dt, col)
        if not nev:
            return
        # arrivals (2) and trains whose head passed a signal or whose tail cleared a junction
        # or block (1)
        arrived = None
        ev = buf[O_EVENT, col:col + m]
        for j in np.flatnonzero(ev).tolist():
            code = ev[j]
            tr = trains[j]
            if code >= 2.0:
                if arrived is None:
                    arrived = []
                arrived.append(tr)
            if code != 2.0:
                tr.release_cleared_blocks(float(buf[O_X, col + j]))
        if arrived is not None:
            for tr in arrived:
                tr._f[F_RUNNING] = 0.0
                tr.arrived_event.succeed()

    def _tick_network(self, trains, roster, t: float, dt: float, col: int, stage: str = "step",
                      ri: int = 0, nev: int = 0, sel=None, caps=None, xs=None, ps=None, rk=None,
                      volt=None) -> int:
        """A tick with a supply that may cap and re-step (the network): the caps from last
        tick's voltages, the step, the solve and up to three re-step rounds, the booking;
        returns how many trains have an event (O_EVENT). From ``stage`` of round ``ri`` on
        (where the compiled loop stopped, :meth:`_tick_coupled`): "step" the tick's start,
        "solve" round ``ri``'s solve (its flagged trains done), "finish" solved (``volt``),
        the booking."""
        supply = self.supply
        sl = self._slots
        slots, flags, every = roster[8:11]
        track, rating, aux, _, _, _, limits, routes = roster[:8]
        m = len(trains)
        step = _kernels[0]
        restep = supply.can_restep
        buf = self._series
        if stage == "step":
            caps = supply.precap_w(roster[3], rating, aux, **limits)
            if caps is None:
                caps = roster[11]
            # the chainages, powers and re-step mask the supply is given (new arrays each time)
            xs, ps, rk = np.empty(m), np.empty(m), np.empty(m, bool)
            n, nev = step(sl.DP, sl.MP, sl.ST, sl.EN, sl.FS, sl.SNAP_ST, sl.SNAP_EN, slots, every, caps, buf,
                          col, flags, xs, ps, rk, t, dt, True, restep, False, LOW_COAST_M_PER_S, CURTAIL_REPLAN_S)
            sel, stage = every, "flagged"
        while stage != "finish":
            if stage == "flagged":
                if n:
                    nev = self._step_batch(trains, slots, sel, caps, col, flags, xs, ps, rk, t, dt,
                                           restep if ri == 0 else False, nev)
            # the solve of round ri (0: the first; 1-3 the re-step rounds, the last without re-step)
            may = restep if ri == 0 else ri < 3
            res = self._solve(trains, track, rating, aux, may, t, dt, limits, routes, xs, ps,
                              rk if may else None)[0]
            volt = res.voltage_v
            if res.restep is None or ri == 3:
                break
            # network coupling: trains the supply could not feed re-run the tick with less power
            # (the kernel re-runs only the trains it stepped this tick)
            ri += 1
            xs, ps, rk = np.empty(m), np.empty(m), np.empty(m, bool)
            sel, caps = np.flatnonzero(res.restep), res.power_cap_w
            n, nev = step(sl.DP, sl.MP, sl.ST, sl.EN, sl.FS, sl.SNAP_ST, sl.SNAP_EN, slots, sel, caps,
                          buf, col, flags, xs, ps, rk, t, dt, True, False, True, LOW_COAST_M_PER_S,
                          CURTAIL_REPLAN_S)
            stage = "flagged"
        supply.finish_tick()
        buf[O_VOLT, col:col + m] = roster[3] = volt
        if self.opt.record_series:
            self._n_series = col + m
        return nev

    def _tick_coupled(self, trains, roster, dt: float, col: int) -> tuple[int, int]:
        """Ticks from now on in one compiled call (netsim._coupled_kernel.coupled_ticks: the
        same calls as :meth:`_tick_network` tick by tick) until the next event that needs
        Python: trains flagged in a step get their Python part (:meth:`_step_batch`) and the
        call goes on with the tick's solve; where it stopped otherwise inside a tick,
        :meth:`_tick_network` goes on from there. Returns (trains with an event in the last
        tick, its series column)."""
        ck = _ck
        env = self.env
        sl = self._slots
        m = len(trains)
        loop = self._loop
        IS, X = loop.IS, loop.X
        w = roster[14]
        if w is None:                  # the loop's work arrays for this roster
            w = roster[14] = [np.empty(m), np.empty(m), np.empty(m, bool), np.empty(m),
                              np.empty(m, np.int64), None, None]
        xs, ps, rk, caps, sel = w[:5]
        record = self.opt.record_series
        X[ck.X_NOW] = env.now
        IS[ck.I_COL] = col
        IS[ck.I_ENTRY] = 0
        slots, flags, every = roster[8:11]
        while True:
            volt = roster[3]
            X[ck.X_T_STOP] = env.peek()
            net_args = loop.prepare(m, volt, dt)
            buf = self._series
            args = w[6]
            if (args is None or w[5] is not net_args or args[0] is not sl.DP or args[1] is not sl.MP
                    or args[9] is not buf or args[21] is not volt):
                # (built again when an array was replaced: grown, or the voltages of a tick
                # Python finished)
                limits = roster[6]
                args = w[6] = (sl.DP, sl.MP, sl.ST, sl.EN, sl.FS, sl.SNAP_ST, sl.SNAP_EN, slots, every, buf,
                               flags, xs, ps, rk, caps, sel, roster[0], roster[1], roster[2],
                               limits["max_current_a"], limits["cutout_v"], volt, loop.work._no_restep,
                               *net_args, loop.dep, IS, X)
                w[5] = net_args
            _loop_kernel()(*args)
            s = IS.tolist()
            stop = s[ck.I_STOP]
            # (a rectifier pattern the network's cache lacks: filled, and the solve again)
            refill = stop == ck.STOP_SOLVE and s[ck.I_FAIL] & 7 == 7
            if ((stop == ck.STOP_SOLVE and not refill) or stop == ck.STOP_FINISH
                    or s[ck.I_ROWS] >= loop.rows_cap):
                loop.flush()       # (Python takes the tick over, or grows the rows)
            nd = s[ck.I_NDEP]
            if nd:                 # the departures the call saw (their stop records)
                IS[ck.I_NDEP] = 0
                dep = loop.dep
                for j, t_dep in zip(dep[0, :nd].tolist(), dep[1, :nd].tolist()):
                    tr = trains[int(j)]
                    tr.records[tr.seg].dep = t_dep
            self.ticks += s[ck.I_TICKS]
            now = float(X[ck.X_NOW])
            if now != env.now:
                env.skip_to(now)
            col = s[ck.I_COL]
            nev = s[ck.I_NEV]
            if refill:
                loop.fill_pattern()
                IS[ck.I_ENTRY] = 1
                continue
            if stop == ck.STOP_DONE or stop == ck.STOP_EVENTS:
                if record:
                    self._n_series = col + m
                return nev, col
            # stopped inside the tick ending at now
            t = now - dt
            ri = s[ck.I_ROUND]
            if stop != ck.STOP_FLAGGED:
                break
            # the flagged trains' Python part; then the call goes on with the tick's solve
            js = every if ri == 0 else sel[:s[ck.I_NSEL]]
            IS[ck.I_NEV] = self._step_batch(trains, slots, js, caps, col, flags, xs, ps, rk, t, dt,
                                            ri == 0, nev)
            IS[ck.I_ENTRY] = 1
        # the per-tick code goes on from there
        if stop == ck.STOP_FINISH:
            return self._tick_network(trains, roster, t, dt, col, "finish", nev=nev,
                                      volt=loop.unbooked_volt), col
        js = every if ri == 0 else sel[:s[ck.I_NSEL]].copy()
        return self._tick_network(trains, roster, t, dt, col, "solve", ri, nev, js, caps.copy(),
                                  xs.copy(), ps.copy(), rk.copy()), col

    def _step_batch(self, trains, slots, sel, caps, col: int, flags, xs, ps, rk, t: float, dt: float,
                    snapshot: bool, nev: int) -> int:
        """After the compiled call that stepped the trains ``sel`` (positions in ``trains``)
        and flagged some of them (``nev``: its count of trains with an event): re-plan the ones whose re-plan is due and step
        them, and do the Python part of the flagged ones' tick (records, traces) in the
        trains' order, as :meth:`_step_train` would. Returns how many trains have an arrival
        or a signal or block to look at (O_EVENT)."""
        sl = self._slots
        buf = self._series
        step = _kernels[0]
        js = sel[flags[sel] != 0].tolist()
        self._raise_if_stalled(trains, flags, js)
        deferred = None
        again = [j for j in js if flags[j] & FL_REPLAN]
        if again:
            deferred = {}
            for j in again:
                self._defer = deferred[j] = []
                try:
                    self._replan(trains[j], t)
                finally:
                    self._defer = None
            _, nev = step(sl.DP, sl.MP, sl.ST, sl.EN, sl.FS, sl.SNAP_ST, sl.SNAP_EN, slots,
                          np.array(again, np.int64), caps, buf, col, flags, xs, ps, rk, t, dt, False, snapshot,
                          False, LOW_COAST_M_PER_S, CURTAIL_REPLAN_S)
            self._raise_if_stalled(trains, flags, again)
        trace = self.opt.trace
        for j in js:
            f = int(flags[j])
            tr = trains[j]
            if deferred is not None and j in deferred:
                self.events.extend(deferred[j])
            if f & FL_SIGNAL_STOP and trace:
                self.trace(tr.trip.trip_id, "signal_stop", f"{tr.head_m:.0f} m", at=t)
            if f & FL_DEPART:
                tr.records[tr.seg].dep = t        # it starts moving in this tick
                self.trace(tr.trip.trip_id, "depart", tr.records[tr.seg].station, at=t)
            if f & FL_CURTAILED and trace:
                self.trace(tr.trip.trip_id, "curtailed", f"{tr.head_m:.0f} m cap {caps[j] / 1e3:.0f} kW", at=t)
        return nev

    @staticmethod
    def _raise_if_stalled(trains, flags, js) -> None:
        for j in js:
            if flags[j] & FL_ERROR:
                run = trains[j].run
                if run._st[tps._kernel_module.S_STATUS] == 1.0:
                    stall = run._stall(tps._PHASES[int(run._st[tps._kernel_module.S_MODE])])
                    raise InputError(f"trip {trains[j].trip.trip_id}: {stall}")
                raise RuntimeError(f"TPS made no progress at s={run.s} v={run.v}")

    def _reserve(self, m: int) -> int:
        """The first of ``m`` free columns of the series buffer for this tick's output (tps.O_*
        rows), grown if need be; without series the columns are used again (after the ideal
        supply's powers are booked)."""
        n0 = self._n_series
        if n0 + m > self._series.shape[1]:
            if self.opt.record_series:
                self._series = _new_output(2 * (n0 + m), self._series[:, :n0])
            else:
                self._book_powers()
                n0 = self._n_series = self._booked = 0
                if m > self._series.shape[1]:
                    self._series = _new_output(2 * m)
        if not self.opt.record_series and not (self._batching and self._feeds_every_train):
            self._n_series = 0             # (the columns are not kept)
        return n0

    def _book_powers(self) -> None:
        """The powers of the ticks the batch step ran since the last booking, to a supply that
        feeds every train (IdealSupply.book_tick: the same values in the same order as a
        booking per tick, and the same tick)."""
        if self._batching and self._feeds_every_train and self._n_series > self._booked:
            self.supply.book_tick(self._series[O_POWER, self._booked:self._n_series].tolist(),
                                  self.opt.tick_s)
            self._booked = self._n_series

    # -- one train at a time (the reference) --------------------------------------------------
    def _tick_trains(self, trains, roster, t: float, dt: float) -> None:
        supply = self.supply
        if self._feeds_every_train:
            step = self._step_train
            for tr in trains:
                step(tr, t, dt, None)
            xs = [tr.seg_origin_m if tr.run is None else tr.seg_origin_m + tr.direction * tr.run.s
                  for tr in trains]
            ps = [tr.tick_power_w for tr in trains]
            supply.book_tick(ps, dt)
            vs = [math.nan] * len(trains)
        else:
            vs, xs, ps = self._tick_supply(trains, roster, t, dt)
        arrived = None
        speeds = []
        for tr, v, x in zip(trains, vs, xs):
            tr.voltage_v = v
            run = tr.run
            if run is not None and run.arrived:
                speeds.append(0.0)
                ev = tr.arrived_event
                if ev is not None and not ev.triggered:
                    if arrived is None:
                        arrived = []
                    arrived.append(tr)
            else:
                speeds.append(run.v if run is not None else 0.0)
            if x * tr.direction > tr.release_at:
                tr.release_cleared_blocks(x)
        m = len(trains)
        col = self._reserve(m)
        self._series[:len(SERIES), col:col + m] = [[t + dt] * m, roster[5], xs, speeds, ps, vs, roster[4]]
        if self.opt.record_series:
            self._n_series = col + m
        if arrived is not None:
            for tr in arrived:
                tr._f[F_RUNNING] = 0.0
                tr.arrived_event.succeed()

    def _tick_supply(self, trains, roster, t: float, dt: float):
        """Step the trains and settle the tick with the supply through the array protocol
        (caps from last tick's voltages, solve, re-steps). Returns the voltages [V] and the
        chainages [m] and powers [W] the supply was last given."""
        supply = self.supply
        track, rating, aux, volt = roster[:4]
        caps = supply.precap_w(volt, rating, aux, **roster[6])
        step = self._step_train
        if caps is None:
            snaps = [step(tr, t, dt, None) for tr in trains]
        else:
            snaps = [step(tr, t, dt, None if c != c else c) for tr, c in zip(trains, caps.tolist())]
        res, xs, ps = self._solve(trains, track, rating, aux, supply.can_restep, t, dt, roster[6],
                                  roster[7])
        if res.restep is not None:
            # network coupling: trains the supply could not feed re-run the tick with less power
            for rounds_left in (2, 1, 0):
                cap = res.power_cap_w.tolist()
                for k in np.flatnonzero(res.restep).tolist():
                    snap = snaps[k]
                    if snap is None:
                        continue
                    tr = trains[k]
                    tr.run.rewind(snap[0])
                    tr.energy.update(snap[1])
                    tr.first_step_pending = snap[2]
                    step(tr, t, dt, cap[k])
                res, xs, ps = self._solve(trains, track, rating, aux, rounds_left > 0, t, dt, roster[6],
                                          roster[7])
                if res.restep is None:
                    break
        supply.finish_tick()
        volt = roster[3] = res.voltage_v
        return volt.tolist(), xs, ps

    def _solve(self, trains, track, rating, aux, may_restep: bool, t, dt, limits, routes=None,
               xs=None, ps=None, restep_ok=None):
        """Ask the supply for the tick; ``may_restep``: another round of re-steps is possible
        (then the trains still running their segment may be asked to re-run the tick).
        Returns the supply's answer and the chainages [m] and powers [W] it was given (given
        or taken from the trains)."""
        if xs is None:
            # the head's chainage (TrainOnLine.head_m), inlined: this runs for every train and tick
            xs = [tr.seg_origin_m if tr.run is None else tr.seg_origin_m + tr.direction * tr.run.s
                  for tr in trains]
            ps = [tr.tick_power_w for tr in trains]
            restep_ok = (np.array([tr.run is not None and not tr.run.arrived for tr in trains])
                         if may_restep else None)
        try:
            if routes is None:
                res = self.supply.solve_tick(track, np.asarray(xs, float), np.asarray(ps, float), rating,
                                             aux, restep_ok, t, dt, **limits)
            else:
                res = self.supply.solve_tick(track, np.asarray(xs, float), np.asarray(ps, float), rating,
                                             aux, restep_ok, t, dt, route=routes, **limits)
        except ConvergenceError as e:
            snap = getattr(e, "snapshot", None)
            if snap is None:
                raise ConvergenceError(f"{self.service_id} {e}") from None
            raise self._failure(trains, snap) from None
        return res, xs, ps

    def _failure(self, trains, snap) -> ConvergenceError:
        """The network could not be solved at a tick: name the time, the trains, their
        positions and powers, and write the snapshot as a ``netsim powerflow`` trains CSV."""
        import csv
        import io
        import os
        import tempfile
        from pathlib import Path
        t = snap["time_s"]
        ids = [tr.trip.trip_id for tr in trains]
        name = f"powerflow_failure_{self.service_id or 'day'}_{fmt_hms(t).replace(':', '')}.csv"
        path = Path(self.opt.failure_dir) / name
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["train_id", "track", "chainage_m", "power_w", "rating_w"])
        for k, tid in enumerate(ids):
            w.writerow([tid, int(snap["track"][k]), repr(float(snap["chainage_m"][k])),
                        repr(float(snap["power_w"][k])), repr(float(snap["rating_w"][k]))])
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".csv")
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
        os.replace(tmp, path)
        who = ", ".join(f"{tid} (track {int(snap['track'][k])}, {snap['chainage_m'][k]:.0f} m, "
                        f"{snap['power_w'][k] / 1e3:.0f} kW)" for k, tid in enumerate(ids[:8]))
        more = f" and {len(ids) - 8} more" if len(ids) > 8 else ""
        soc = (f"; WESS state of charge {snap['wess_soc']} (powerflow starts from the initial one)"
               if snap["wess_soc"] else "")
        return ConvergenceError(
            f"{self.service_id} {fmt_hms(t)} ({t:.0f} s): the network solver did not converge with "
            f"{len(ids)} trains on the line: {who}{more}. {snap['diagnosis']}. The run stops (no result "
            f"is written). Snapshot: {path} (reproduce: netsim powerflow {snap['network']} --trains {path} "
            f"--dt-s {snap['dt_s']:g}){soc}")

    def _step_train(self, tr: TrainOnLine, t: float, dt: float, cap: float | None):
        run = tr.run
        aux = tr.aux_w
        if t < tr.on_line_since - 1e-9:          # joined the line during this interval
            tr.tick_power_w = 0.0
            return None
        en = tr.energy
        if run is None or run.arrived or tr.arrived_event is None or tr.arrived_event.triggered \
                or tr.ready_at > t + 1e-9:
            # dwelling (or waiting to depart): auxiliaries only
            en["aux_j"] += aux * dt
            tr.tick_power_w = aux
            return None
        if en["replan_due"] or (run.phase in ("coast", "coast1") and run.v < LOW_COAST_M_PER_S
                                and run.path.length_m - run.s > 20.0
                                and run.v * run.v < run.env_v2(run.s) - 1.0):
            run = self._replan(tr, t)
        snap = ((run.mark(), en.copy(), tr.first_step_pending)
                if self.supply.can_restep else None)
        tt = run.totals
        e_tr0, e_rg0, s0 = tt.traction_elec_j, tt.regen_elec_j, run.s
        try:
            used = run.advance(dt, cap)
        except StallError as e:
            raise InputError(f"trip {tr.trip.trip_id}: {e}") from None
        # the driver's view of this tick: waiting at a signal, slowed by one, curtailed
        if run.v <= 1e-9 and run.s == s0 and not run.arrived:
            en["signal_wait_s"] += dt
            if not en["waiting"]:
                en["signal_stops"] += 1.0
                en["waiting"] = 1.0
                self.trace(tr.trip.trip_id, "signal_stop", f"{tr.head_m:.0f} m", at=t)
            en["restricted"] = 1.0
        else:
            en["waiting"] = 0.0
            ma = run.ma_curve
            if ma is not None and run.v * run.v >= ma.v2_at(run.s) - 0.05:
                en["restricted"] = 1.0
        if tr.first_step_pending and run.s > s0:
            tr.records[tr.seg].dep = t        # it starts moving in this tick
            tr.first_step_pending = False
            self.trace(tr.trip.trip_id, "depart", tr.records[tr.seg].station, at=t)
        if run.arrived:
            tr.arrival_time = t + used
        d_tr = tt.traction_elec_j - e_tr0
        d_rg = tt.regen_elec_j - e_rg0
        en["traction_j"] += d_tr
        en["regen_j"] += d_rg
        en["aux_j"] += aux * dt
        en["distance_m"] += run.s - s0
        tr.tick_power_w = (d_tr - d_rg) / dt + aux
        if cap is not None and d_tr > 0.0 and d_tr >= 0.999 * cap * used:
            if not en["curtailed"] and tr.curtail_traced_at != t:
                tr.curtail_traced_at = t           # (once, also when the tick is re-run)
                self.trace(tr.trip.trip_id, "curtailed", f"{tr.head_m:.0f} m cap {cap / 1e3:.0f} kW", at=t)
            en["curtailed"] = 1.0
            en["curtailed_s"] += used
        elif en["curtailed"] and not run.arrived:
            # the network gives full power again: re-decide once the curtailment since the
            # last plan adds up to CURTAIL_REPLAN_S (a tick or two at the current-limit band
            # costs well under a second; re-planning after each would be most of a run's time)
            en["curtailed"] = 0.0
            if en["curtailed_s"] >= CURTAIL_REPLAN_S:
                en["replan_due"] = 1.0
        # regeneration the train uses itself: its auxiliaries and, in a tick that mixes braking
        # and traction, its own traction; the supply is offered the rest, max(0, -p) dt
        if d_rg > 0.0:
            en["regen_on_board_j"] += min(d_rg, d_tr + aux * dt)
        return snap

    def _replan(self, tr: TrainOnLine, t: float) -> SegmentRun:
        """Re-decide the rest of the leg from the train's position, speed and time at ``t``
        (:func:`netsim.driving.replan_rest`) and continue under the new plan."""
        w0 = _time.perf_counter()
        old = tr.run
        left = tr.leg_sched_arr - t
        rp = replan_rest(old, left, max(self.opt.tick_s, REPLAN_DT_S), keep=True)
        if rp.plan is old.plan:
            old.restart_plan()            # kept: the state a new run of the plan would start in
            run = old
        else:
            run = resume_run(old, rp.plan)
        tr.run = run
        tr.ma_key = None
        tr.update_ma()
        tr.energy["replan_due"] = 0.0
        tr.energy["curtailed_s"] = 0.0
        tr.replans += 1
        self.replan_runs += rp.runs
        self.replan_wall_s += _time.perf_counter() - w0
        if self.opt.trace:
            self.trace(tr.trip.trip_id, "replan",
                       f"{tr.head_m:.0f} m {run.v * 3.6:.0f} km/h, {left:.1f} s left: {rp.kind}"
                       f" (arrives in {rp.predicted_s:.1f} s)", at=t)
        return run

    # ------------------------------------------------------------------ results
    def run(self) -> DayResult:
        wall0 = _time.perf_counter()
        env = self.env
        self._finished: list[TrainOnLine] = []
        self.supply.begin_day()
        # the compiled coupled loop where the supply offers it (NetworkSupply.tick_loop)
        tick_loop = getattr(self.supply, "tick_loop", None)
        self._loop = (tick_loop() if COUPLED_LOOP and self._batching and tick_loop is not None
                      and not self._feeds_every_train and _loop_kernel() is not None else None)
        if self._loop is not None:        # the loop's settings for the day
            ck, IS, X = _ck, self._loop.IS, self._loop.X
            X[ck.X_DT] = self.opt.tick_s
            X[ck.X_LOW_COAST] = LOW_COAST_M_PER_S
            X[ck.X_CURTAIL_REPLAN] = CURTAIL_REPLAN_S
            IS[ck.I_RECORD] = self.opt.record_series
            IS[ck.I_TRACE] = self.opt.trace
        order = simulation_order(self.trips)
        for i, trip in enumerate(order):
            self.trip_index[trip.trip_id] = i
        pert = self.opt.perturbation
        self._perturb = pert.draw(order) if pert is not None else {}
        for trip in order:
            env.process(self._trip_process(trip, self.trains_for(trip)))
        env.process(self._clock())
        if not order:
            return self._result(order, wall0)
        horizon = max(self._last_arr(t) for t in order)
        step = 1800.0
        t_end = horizon + 4 * 3600.0       # a trip still running 4 h after the last is stuck
        last_print = -1
        while len(self._finished) < len(order) and env.peek() != math.inf and env.now < t_end:
            env.run(until=min(env.now + step, t_end))
            if self.opt.progress:
                pct = int(100 * len(self._finished) / len(order))
                tty = sys.stderr.isatty()
                if pct != last_print and (tty or pct // 25 != last_print // 25):
                    last_print = pct
                    print(f"{chr(13) if tty else ''}  {self.service_id or 'day'}: {fmt_hms(env.now)}  "
                          f"{len(self._finished)}/{len(order)} trips  ({pct} %)",
                          end="" if tty else "\n", file=sys.stderr, flush=True)
        if self.opt.progress and sys.stderr.isatty():
            print(file=sys.stderr)
        if len(self._finished) < len(order):
            stuck = [tr.trip.trip_id for tr in self.on_line][:5]
            raise InputError(f"{len(order) - len(self._finished)} trips did not finish (e.g. {stuck}): "
                             "deadlock at signals or a trip that cannot run")
        return self._result(order, wall0)

    @staticmethod
    def _first_dep(trip) -> float:
        s = trip.stops[0]
        return s.departure_s if s.departure_s is not None else s.arrival_s

    @staticmethod
    def _last_arr(trip) -> float:
        s = trip.stops[-1]
        return s.arrival_s if s.arrival_s is not None else s.departure_s

    def _result(self, order, wall0) -> DayResult:
        if self._loop is not None:        # the coupled loop's state into the supply
            self._loop.flush()
        stop_rows, trip_rows = [], []
        delays = []
        by_id = {tr.trip.trip_id: tr for tr in self._finished}
        for trip in order:
            tr = by_id.get(trip.trip_id)
            if tr is None:
                continue
            for k, r in enumerate(tr.records):
                arr_delay = (r.arr - r.sched_arr) if (r.arr is not None and r.sched_arr is not None) else None
                dep_delay = (r.dep - r.sched_dep) if (r.dep is not None and r.sched_dep is not None) else None
                if arr_delay is not None and k > 0:
                    delays.append(arr_delay)
                stop_rows.append({
                    "service_id": trip.service_id, "trip_id": trip.trip_id, "direction": trip.direction,
                    "stop_sequence": r.stop_sequence, "station": r.station,
                    "scheduled_arrival": fmt_hms(r.sched_arr), "scheduled_departure": fmt_hms(r.sched_dep),
                    "simulated_arrival": fmt_hms(r.arr), "simulated_departure": fmt_hms(r.dep),
                    "scheduled_arrival_s": r.sched_arr, "scheduled_departure_s": r.sched_dep,
                    "simulated_arrival_s": r.arr, "simulated_departure_s": r.dep,
                    "arrival_delay_s": arr_delay, "departure_delay_s": dep_delay,
                    "plan": r.plan,
                    "signal_wait_s": r.signal_wait_s if k > 0 else None,
                    "signal_stops": r.signal_stops if k > 0 else None,
                    "replans": r.replans if k > 0 else None,
                    "leg_net_energy_kwh": r.net_energy_kwh if k > 0 else None,
                })
            e = tr.energy.as_dict()
            trip_rows.append({
                "trip_id": trip.trip_id, **({"route": trip.route} if self.signalling is not None else {}),
                "direction": trip.direction, "vehicle": tr.tp.name,
                "load": tr.tp.load, "distance_m": e["distance_m"],
                "traction_energy_kwh": e["traction_j"] / J_PER_KWH,
                "regenerated_energy_kwh": e["regen_j"] / J_PER_KWH,
                "auxiliary_energy_kwh": e["aux_j"] / J_PER_KWH,
                "net_energy_kwh": (e["traction_j"] + e["aux_j"] - e["regen_j"]) / J_PER_KWH,
                "final_delay_s": (tr.records[-1].arr - tr.records[-1].sched_arr)
                if tr.records[-1].sched_arr is not None else None,
                "max_delay_s": max([max(0.0, r.arr - r.sched_arr) for r in tr.records[1:]
                                    if r.arr is not None and r.sched_arr is not None], default=0.0),
                "signal_wait_s": e["signal_wait_s"],
                "signal_stops": int(round(e["signal_stops"])),
                "replans": tr.replans,
                "stop_delays_s": ";".join(f"{r.station}:{r.arr - r.sched_arr:+.1f}" for r in tr.records[1:]
                                          if r.arr is not None and r.sched_arr is not None),
            })
        tot = {k: sum(r[k] for r in trip_rows) for k in
               ("distance_m", "traction_energy_kwh", "regenerated_energy_kwh", "auxiliary_energy_kwh")}
        summary = {
            "service_id": self.service_id,
            "trips": len(trip_rows),
            "train_km": tot["distance_m"] / 1000.0,
            "traction_energy_kwh": tot["traction_energy_kwh"],
            "regenerated_energy_kwh": tot["regenerated_energy_kwh"],
            "auxiliary_energy_kwh": tot["auxiliary_energy_kwh"],
            "net_energy_kwh": tot["traction_energy_kwh"] + tot["auxiliary_energy_kwh"]
            - tot["regenerated_energy_kwh"],
            # delay = lateness at the stops (early arrival counts as 0); deviation keeps the sign
            "mean_delay_s": float(np.mean(np.maximum(delays, 0.0))) if delays else 0.0,
            "max_delay_s": float(max(0.0, np.max(delays))) if delays else 0.0,
            "mean_arrival_deviation_s": float(np.mean(delays)) if delays else 0.0,
            # punctuality: share of the arrivals no more than 1, 3, 5 minutes late
            **{f"punctuality_{m}min": (float(np.mean(np.asarray(delays) <= 60.0 * m)) if delays else 1.0)
               for m in (1, 3, 5)},
            "signal_wait_s": sum(r["signal_wait_s"] for r in trip_rows),
            "signal_stops": sum(r["signal_stops"] for r in trip_rows),
            "largest_delays": largest_delays(trip_rows),
            "replans": sum(r["replans"] for r in trip_rows),
            "replan_wall_s": self.replan_wall_s,
            "perturbation": self.opt.perturbation.describe() if self.opt.perturbation is not None else None,
            "ticks": self.ticks,
            "supply": self.supply.name,
            "mechanical_balance_error": self.mech_residual_j / max(self.mech_scale_j, 1.0),
        }
        # the kernel's regeneration used on board (per train and tick), for the supply's ledger
        self._book_powers()
        self.supply.finish_day(sum(tr.energy.as_dict()["regen_on_board_j"] for tr in by_id.values()))
        summary.update(self.supply.summary())
        ser = self._series[:len(SERIES), :self._n_series if self.opt.record_series else 0]
        series = {k: ser[i].astype(np.int64) if k in ("train", "track") else ser[i].copy()
                  for i, k in enumerate(SERIES)}
        self._series, self._n_series = _new_output(0), 0
        return DayResult(self.service_id, len(trip_rows), stop_rows, trip_rows, series, summary,
                         self.events, _time.perf_counter() - wall0, [t.trip_id for t in order],
                         self.supply.series())
