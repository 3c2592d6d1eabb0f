"""Coupling of the multi-train simulation with the DC power network (:mod:`power`).

Every tick, after the trains have stepped, the network is solved with each train's
tick-average electrical power (auxiliaries included; dwelling trains draw auxiliaries
only). Where the network cannot deliver a train's traction (current limiting at low
voltage), that train's tick is run again with its traction power capped at what the
network gives, and the network is solved again (up to three rounds), so the train's motion
and the network's energy agree. Regeneration the network cannot take is burnt on board; the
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

from pathlib import Path
from typing import Any

import numpy as np

from netsim.errors import ConvergenceError, InputError
from netsim.paths import DATA_DIR, resolve_data_file
from netsim.units import J_PER_KWH

CURTAIL_TOL_W = 1000.0        # re-step a train whose traction is cut by more than this [W]

LEDGER_KEYS = ("substation_j", "substation_loss_j", "line_loss_j", "delivered_j",
               "regen_offered_j", "regen_accepted_j", "regen_burnt_j", "regen_returned_j",
               "regen_to_wess_j", "wess_charge_j", "wess_discharge_j", "wess_loss_j",
               "train_side_j")


class NetworkSupply:
    name = "network"

    def __init__(self, net, cfg, source: str = "") -> None:
        self.net = net
        self.cfg = cfg
        self.source = source
        self.soc = net.initial_state()

    @classmethod
    def from_files(cls, network: str | None, wess: str | None, line) -> "NetworkSupply":
        import power
        path = resolve_data_file(network, "networks") if network else DATA_DIR / "networks" / "babylon.yaml"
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
        self._dt = None

    def cap_for(self, train) -> float | None:
        return None     # traction is capped only when the network says so (re-step)

    def solve_tick(self, sim, trains, t: float, dt: float) -> None:
        n = len(trains)
        track = np.fromiter((tr.track for tr in trains), np.int64, n)
        x = np.fromiter((tr.head_m for tr in trains), float, n)
        p = np.fromiter((tr.tick_power_w for tr in trains), float, n)
        try:
            snap = self.net.solve(track, x, p, self.soc, dt)
        except ConvergenceError as e:
            raise ConvergenceError(f"{sim.service_id} at {t:.0f} s: {e}") from None
        self.solves += 1
        self.iterations += snap.iterations
        self._last = (trains, snap, t, dt, p)
        v = snap.train_voltage_v
        for k, tr in enumerate(trains):
            tr.voltage_v = float(v[k])

    def restep_needed(self, trains) -> list:
        trains_, snap, t, dt, p = self._last
        cut = snap.curtailed_w
        redo = []
        for k in np.flatnonzero(cut > np.maximum(CURTAIL_TOL_W, 1e-3 * np.abs(p))):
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
        led = self.led
        subs = snap.substation_power_w
        sub_e = float(subs.sum())
        returned = float(-subs[subs < 0].sum())
        accepted = snap.regen_accepted_w
        charge = snap.wess_charge_w
        to_wess = min(charge, max(accepted - returned, 0.0))
        granted = snap.granted_power_w
        led["substation_j"] += sub_e * dt
        led["substation_loss_j"] += snap.substation_loss_total_w * dt
        led["line_loss_j"] += snap.line_loss_w * dt
        led["delivered_j"] += float(granted[granted > 0].sum()) * dt
        led["regen_offered_j"] += snap.regen_offered_w * dt
        led["regen_accepted_j"] += accepted * dt
        led["regen_burnt_j"] += snap.regen_burnt_w * dt
        led["regen_returned_j"] += returned * dt
        led["regen_to_wess_j"] += to_wess * dt
        led["wess_charge_j"] += charge * dt
        led["wess_discharge_j"] += snap.wess_discharge_w * dt
        led["wess_loss_j"] += snap.wess_loss_total_w * dt
        # what the trains' own kernels drew (traction + aux, positive requests)
        led["train_side_j"] += float(p[p > 0].sum()) * dt
        if snap.n_trains:
            v = snap.train_voltage_v
            self.vmin = min(self.vmin, float(v.min()))
            self.vmax = max(self.vmax, float(v.max()))
        self.soc = snap.soc
        self.ticks += 1
        self.t_series.append(t)
        self.sub_series.append(np.asarray(subs, dtype=np.float32))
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
        return {"time_s": np.asarray(self.t_series),
                "substation_power_w": np.vstack(self.sub_series) if self.sub_series
                else np.zeros((0, self._nsub)),
                "wess_soc": np.vstack(self.soc_series) if self.soc_series else np.zeros((0, 0))}
