"""Coupling of the multi-train simulation with the DC power network (:mod:`power`).

Every tick, after the trains have stepped, the network is solved with each train's
tick-average electrical power (auxiliaries included; dwelling trains draw auxiliaries
only) and its rating. Where the network cannot deliver a train's traction (the train's
current limit at low voltage: min(request, rating x f(V))), that train's tick is run again
with its average traction power capped at what the network gives, and the network is solved
again (up to three rounds), so the train's motion and the network's energy agree. Regeneration the network cannot take is burnt on board; the
train brakes the same either way.

Ledger per tick [J]: substation energy (E I, source losses included), substation loss,
line loss, traction and auxiliaries delivered, regeneration offered / accepted / burnt,
WESS charge / discharge / loss. Regeneration accepted is split into: returned to reversible
substations, charged into WESS (at most the WESS charge), and reused by trains (the rest,
with the line losses of carrying it). The day's balance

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
from netsim.foundation.units import J_PER_KWH

PRECAP = True                 # the limiter acts on the voltage measured last tick (see cap_for)
CURTAIL_TOL_W = 100.0         # re-step a train whose traction is cut by more than this [W]

LEDGER_KEYS = ("substation_j", "substation_loss_j", "line_loss_j", "delivered_j",
               "regen_offered_j", "regen_accepted_j", "regen_burnt_j", "regen_returned_j",
               "regen_to_wess_j", "wess_charge_j", "wess_discharge_j", "wess_loss_j",
               "train_side_j")


class NetworkSupply:
    name = "network"
    can_restep = True         # a tick whose traction the network cuts is run again

    def __init__(self, net, cfg, source: str = "") -> None:
        self.net = net
        self.cfg = cfg
        self.source = source
        self.soc = net.initial_state()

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
    def begin_day(self, sim) -> None:
        self.soc = self.net.initial_state()
        self.led = dict.fromkeys(LEDGER_KEYS, 0.0)
        self.vmin = np.inf
        self.vmax = -np.inf
        self.ticks = 0
        self.solves = 0
        self.resteps = 0
        self.iterations = 0
        nsub = len(self.cfg.substations)
        self.sub_series: list[np.ndarray] = []
        self.soc_series: list[np.ndarray] = []
        self.t_series: list[float] = []
        self.sub_names = [s.name for s in self.cfg.substations]
        self.wess_names = [w.name for w in self.cfg.wess]
        self._nsub = nsub
        self._last = None
        self.burn_t: list[float] = []
        self.burn_x: list[float] = []
        self.burn_track: list[int] = []
        self.burn_w: list[float] = []

    def cap_for(self, train) -> float | None:
        """The train's current limiter acts on the line voltage it measured last tick:
        below the current-limit voltage its traction is capped at rating x f(V) (the
        network's own law); if the voltage falls further in this tick, the re-step cuts more."""
        if not PRECAP:
            return None
        v = train.voltage_v
        if not (v < self.net.v_cl):           # nan (not solved yet) or above the band
            return None
        f = max(0.0, (v - self.net.v_min) / (self.net.v_cl - self.net.v_min))
        return max(0.0, (train.tp.max_power_w + train.tp.auxiliary_power_w) * f
                   - train.tp.auxiliary_power_w)

    def solve_tick(self, sim, trains, t: float, dt: float) -> None:
        n = len(trains)
        track = np.fromiter((tr.track for tr in trains), np.int64, n)
        x = np.fromiter((tr.head_m for tr in trains), float, n)
        p = np.fromiter((tr.tick_power_w for tr in trains), float, n)
        # each train's current limit acts on its rating (full traction + auxiliaries), so a
        # train asking for part power in the low-voltage band is not cut
        rating = np.fromiter((tr.tp.max_power_w + tr.tp.auxiliary_power_w for tr in trains), float, n)
        try:
            snap = self.net.solve(track, x, p, self.soc, dt, rating_w=rating)
        except ConvergenceError as e:
            raise ConvergenceError(f"{sim.service_id} at {t:.0f} s: {e}") from None
        self.solves += 1
        self.iterations += snap.iterations
        self._last = (trains, snap, t, dt, p)
        v = snap.train_voltage_v
        for k, tr in enumerate(trains):
            tr.voltage_v = float(v[k])

    def restep_needed(self, trains) -> list:
        _, snap, t, dt, p = self._last
        terms = snap.ledger_array()
        if terms[4] <= CURTAIL_TOL_W:          # total traction curtailed this tick [W]
            return []
        cut = snap.curtailed_w
        redo = []
        for k in np.flatnonzero(cut > np.maximum(CURTAIL_TOL_W, 1e-5 * np.abs(p))):
            tr = trains[k]
            if tr.run is None or tr.run.arrived:
                continue        # a dwelling train's auxiliaries: nothing to re-run
            granted = float(snap.granted_power_w[k])
            tr.power_cap_w = max(0.0, granted - tr.tp.auxiliary_power_w)
            redo.append(tr)
        self.resteps += len(redo)
        return redo

    def finish_tick(self) -> None:
        """Book the tick's last solved snapshot in the ledger."""
        trains, snap, t, dt, p = self._last
        for tr in trains:
            tr.power_cap_w = None
        (sub_e, sub_loss, _req, granted, _cut, offered, accepted, burnt, line_loss, charge,
         discharge, wess_loss, returned, vmin, vmax) = snap.ledger_array().tolist()
        to_wess = min(charge, max(accepted - returned, 0.0))
        led = self.led
        led["substation_j"] += sub_e * dt
        led["substation_loss_j"] += sub_loss * dt
        led["line_loss_j"] += line_loss * dt
        led["delivered_j"] += granted * dt
        led["regen_offered_j"] += offered * dt
        led["regen_accepted_j"] += accepted * dt
        led["regen_burnt_j"] += burnt * dt
        led["regen_returned_j"] += returned * dt
        led["regen_to_wess_j"] += to_wess * dt
        led["wess_charge_j"] += charge * dt
        led["wess_discharge_j"] += discharge * dt
        led["wess_loss_j"] += wess_loss * dt
        # what the trains' own kernels drew (traction + aux: the positive requests)
        led["train_side_j"] += float(p[p > 0].sum()) * dt
        if snap.n_trains:
            if vmin < self.vmin:
                self.vmin = vmin
            if vmax > self.vmax:
                self.vmax = vmax
        self.soc = snap.soc
        self.ticks += 1
        self.t_series.append(t)
        self.sub_series.append(snap.substation_power_w.astype(np.float32))
        if burnt > 0.0:                      # where regeneration was burnt (WESS siting input)
            b = snap.burnt_w
            for k in np.flatnonzero(b > 0.0):
                self.burn_t.append(t)
                self.burn_x.append(float(snap.chainage_m[k]))
                self.burn_track.append(int(snap.track[k]))
                self.burn_w.append(float(b[k]))
        if len(self.soc):
            self.soc_series.append(np.asarray(self.soc, dtype=np.float32))

    # ------------------------------------------------------------------ results
    def summary(self) -> dict[str, Any]:
        led = self.led
        k = 1.0 / J_PER_KWH
        supply_side = led["substation_j"] + led["wess_discharge_j"] + led["regen_accepted_j"]
        demand_side = (led["delivered_j"] + led["line_loss_j"] + led["substation_loss_j"]
                       + led["wess_charge_j"])
        scale = max(supply_side, 1.0)
        net_err = (supply_side - demand_side) / scale
        train_err = (led["train_side_j"] - led["delivered_j"]) / max(led["train_side_j"], 1.0)
        offered = led["regen_offered_j"]
        return {
            "network": self.source,
            "substation_energy_kwh": led["substation_j"] * k,
            "substation_loss_kwh": led["substation_loss_j"] * k,
            "line_loss_kwh": led["line_loss_j"] * k,
            "delivered_to_trains_kwh": led["delivered_j"] * k,
            "regen_offered_kwh": offered * k,
            "regen_reused_by_trains_kwh": (led["regen_accepted_j"] - led["regen_returned_j"]
                                           - led["regen_to_wess_j"]) * k,
            "regen_to_wess_kwh": led["regen_to_wess_j"] * k,
            "regen_returned_to_substations_kwh": led["regen_returned_j"] * k,
            "regen_burnt_kwh": led["regen_burnt_j"] * k,
            "wess_charge_kwh": led["wess_charge_j"] * k,
            "wess_discharge_kwh": led["wess_discharge_j"] * k,
            "wess_loss_kwh": led["wess_loss_j"] * k,
            "receptivity": (led["regen_accepted_j"] / offered) if offered > 0 else None,
            "energy_balance_error": max(abs(net_err), abs(train_err)),
            "network_balance_error": net_err,
            "train_network_mismatch": train_err,
            "min_train_voltage_v": self.vmin if np.isfinite(self.vmin) else None,
            "max_train_voltage_v": self.vmax if np.isfinite(self.vmax) else None,
            "network_solves": self.solves,
            "network_resteps": self.resteps,
            "mean_solver_iterations": self.iterations / max(self.solves, 1),
            "wess_soc_end": [float(s) for s in self.soc],
        }

    def series(self) -> dict[str, np.ndarray]:
        """Per tick (``time_s`` = tick start [s]): ``substation_power_w`` (ticks x substations,
        E I [W]), ``wess_soc`` (ticks x WESS); and the regeneration burnt on board as sparse
        events ``burnt_time_s``, ``burnt_chainage_m``, ``burnt_track``, ``burnt_w``."""
        return {"time_s": np.asarray(self.t_series),
                "substation_power_w": np.vstack(self.sub_series) if self.sub_series
                else np.zeros((0, self._nsub)),
                "substation_chainage_m": np.array([sb.chainage_m for sb in self.cfg.substations]),
                "wess_soc": np.vstack(self.soc_series) if self.soc_series else np.zeros((0, 0)),
                "burnt_time_s": np.asarray(self.burn_t), "burnt_chainage_m": np.asarray(self.burn_x),
                "burnt_track": np.asarray(self.burn_track, dtype=np.int64),
                "burnt_w": np.asarray(self.burn_w)}
