"""What feeds the trains: the ``Supply`` protocol the day simulation talks to, and the ideal
supply.

The simulation and its supply exchange arrays only (one entry per train on the line, in
the simulation's order); the supply never sees a train object. Per tick:

1. ``caps = supply.precap_w(voltage_v, rating_w, aux_w)``: the traction cap [W] of each
   train for this tick from the voltage it measured last tick (``nan``: no cap), or
   ``None`` when no train is capped.
2. the trains step; ``res = supply.solve_tick(track, chainage_m, power_w, rating_w, aux_w,
   restep_ok, t, dt)`` returns the voltages [V], the traction caps [W] of a re-run and the
   mask of trains whose tick must be re-run with that cap (only trains ``restep_ok`` allows;
   ``restep_ok=None``: no re-run is possible, e.g. in the last round); the simulation re-runs
   them and calls ``solve_tick`` again (three rounds at most);
3. ``supply.finish_tick()`` books the last solve.

A supply that gives every train what it asks may say so with ``feeds_every_train = True``
(optional; the ideal supply does): the simulation then skips steps 1-3 and hands it each
tick's powers with ``supply.book_tick(power_w, dt)`` (a list), the voltages being ``nan``.

At the end of the day ``supply.finish_day(on_board_j)`` hands over the regeneration the
braking trains used themselves [J] (computed by the simulation from the kernel, per train
and tick: see :mod:`power.ledger`), then ``summary()`` reports the day.

Powers are tick averages at the shoe, auxiliaries included (``+`` drawn, ``-`` offered);
``rating_w`` is each train's full traction power plus auxiliaries (its current limiter acts
on it); the optional per-train ``max_current_a`` [A] (line-current limit, inf: none) and
``cutout_v`` [V] (low-voltage cutout, nan: the supply's default) come from the vehicle file
and are passed to ``precap_w`` and ``solve_tick`` as keywords. On a railway network
(``DaySimulation(railway=...)``) chainages are route chainages, and a supply that says
``railway = True`` (:class:`netsim.coupling.RailwayNetworkSupply`) also gets each train's route
id as ``solve_tick(..., route=[...])``; a line's supply is refused there. The energy ledger behind
``summary()`` is :class:`power.ledger.EnergyLedger`.

Optional capability, the compiled coupled loop: a supply may offer ``tick_loop()``, returning
an object that hands the simulation's compiled loop (:mod:`netsim._coupled_kernel`) its
solve's and booking's arrays and takes the results back (:class:`netsim.coupling.TickLoop`:
``prepare`` / ``sync``), or None where it has none. The simulation then runs steps 1-3 of
many ticks in one compiled call, with the same numbers as calling the methods above tick by
tick, and calls them itself only where the loop stops inside a tick (a solve that failed,
a buffer to grow). The chain network's fast path offers it; the ideal supply, the railway's
mesh supply and the Snapshot path do not (a supply without the method is not asked).
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from power.ledger import EnergyLedger


@dataclass(slots=True)
class TickResult:
    """A supply's answer for one tick (arrays over the trains on the line)."""

    voltage_v: np.ndarray       # line voltage at each train [V] (nan: not modelled)
    power_cap_w: np.ndarray     # traction cap for a re-run [W] (nan where no re-run)
    restep: np.ndarray | None   # bool mask: re-run these trains' tick (None: none)


class Supply(Protocol):
    name: str
    can_restep: bool            # may ask for a tick to be re-run (the simulation snapshots)

    def begin_day(self) -> None: ...

    def precap_w(self, voltage_v: np.ndarray, rating_w: np.ndarray,
                 aux_w: np.ndarray, max_current_a: np.ndarray | None = None,
                 cutout_v: np.ndarray | None = None) -> np.ndarray | None: ...

    def solve_tick(self, track: np.ndarray, chainage_m: np.ndarray, power_w: np.ndarray,
                   rating_w: np.ndarray, aux_w: np.ndarray, restep_ok: np.ndarray | None,
                   t: float, dt: float, max_current_a: np.ndarray | None = None,
                   cutout_v: np.ndarray | None = None) -> TickResult: ...

    def finish_tick(self) -> None: ...

    def finish_day(self, on_board_j: float) -> None: ...

    def summary(self) -> dict[str, Any]: ...

    def series(self) -> dict[str, np.ndarray]: ...


class IdealSupply:
    """Every train gets the power it asks for, and all regeneration offered is taken."""

    name = "ideal"
    can_restep = False        # never asks a train to re-run its tick
    feeds_every_train = True  # no caps, no voltages: the simulation books powers (book_tick)

    def __init__(self) -> None:
        self._answers: dict[int, TickResult] = {}     # by number of trains (all nan)
        self.begin_day()

    def begin_day(self) -> None:
        self.led = EnergyLedger()
        self._tick = (None, 0.0)                             # this tick's (power [W], dt [s])
        self._powers: list[np.ndarray] = []                  # every tick's, booked by finish_day
        self._dts: list[float] = []
        self._booked_p = array("d")                          # book_tick's: powers, and each one's dt
        self._booked_dt = array("d")

    def precap_w(self, voltage_v, rating_w, aux_w, max_current_a=None, cutout_v=None) -> None:
        return None

    def solve_tick(self, track, chainage_m, power_w, rating_w, aux_w, restep_ok, t, dt,
                   max_current_a=None, cutout_v=None) -> TickResult:
        self._tick = (power_w, dt)
        n = len(power_w)
        res = self._answers.get(n)
        if res is None:
            nan = np.full(n, np.nan)
            nan.flags.writeable = False
            res = self._answers[n] = TickResult(nan, nan, None)
        return res

    def finish_tick(self) -> None:
        p, dt = self._tick
        self._powers.append(p)
        self._dts.append(dt)

    def book_tick(self, power_w: list[float], dt: float) -> None:
        """A tick's powers [W] (the fast path of a supply that feeds every train)."""
        self._booked_p.extend(power_w)
        self._booked_dt.extend([dt] * len(power_w))

    def finish_day(self, on_board_j: float) -> None:
        # the regeneration offered, max(0, -p) dt over every train and tick (summed once)
        if self._powers or self._booked_p:
            p = np.concatenate(self._powers + [np.frombuffer(self._booked_p, float)])
            dt = np.concatenate([np.repeat(self._dts, [len(q) for q in self._powers]),
                                 np.frombuffer(self._booked_dt, float)])
            self.led.add_ideal(float(np.dot(np.maximum(-p, 0.0), dt)))
        self._powers, self._dts = [], []
        self._booked_p, self._booked_dt = array("d"), array("d")
        self.led.add_on_board(on_board_j)

    def summary(self) -> dict[str, Any]:
        s = self.led.regen_summary()
        del s["receptivity"]
        return s

    def series(self) -> dict[str, np.ndarray]:
        return {}
