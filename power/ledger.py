"""Energy ledger over many ticks: sums a snapshot's power terms times the tick.

    led = EnergyLedger()
    for each tick: res = net.solve(...); led.add(res, dt_s)
    led.summary()      # kWh keys of issue 5 (the network's part), balance error, receptivity

Per tick it costs one compiled pass over the snapshot (``Snapshot.ledger_array``) and an
array addition.
"""

from __future__ import annotations

import numpy as np

J_PER_KWH = 3.6e6


class EnergyLedger:
    """Accumulated energies [J] of solved snapshots (see :mod:`power.results` for signs)."""

    def __init__(self) -> None:
        self._e = np.zeros(13)            # ledger_terms 0..12, times dt [J]
        self.wess_stored_j = 0.0          # sum of (power - loss) dt of all WESS [J]
        self.min_train_voltage_v = float("inf")
        self.max_train_voltage_v = float("-inf")
        self.ticks = 0
        self.duration_s = 0.0

    def add(self, res, dt_s: float) -> None:
        """Add one solved snapshot held for ``dt_s`` [s]."""
        t = res.ledger_array()
        self._e += t[:13] * dt_s
        if res.net.n_wess:
            self.wess_stored_j += float(res.wess_stored_w.sum()) * dt_s
        if res.n_trains:
            if t[13] < self.min_train_voltage_v:
                self.min_train_voltage_v = float(t[13])
            if t[14] > self.max_train_voltage_v:
                self.max_train_voltage_v = float(t[14])
        self.ticks += 1
        self.duration_s += dt_s

    def energies_kwh(self) -> dict[str, float]:
        e = self._e / J_PER_KWH
        accepted = e[6]
        to_wess = min(accepted, e[9])
        to_supply = min(accepted - to_wess, e[12])
        return {
            "substation_energy_kwh": e[0],
            "substation_loss_kwh": e[1],
            "traction_requested_energy_kwh": e[2],
            "traction_energy_kwh": e[3],
            "traction_curtailed_kwh": e[4],
            "regenerated_energy_kwh": e[5],
            "regen_accepted_kwh": accepted,
            "regen_reused_by_trains_kwh": accepted - to_wess - to_supply,
            "regen_to_wess_kwh": to_wess,
            "regen_to_supply_kwh": to_supply,
            "regen_burnt_kwh": e[7],
            "line_loss_kwh": e[8],
            "wess_charge_kwh": e[9],
            "wess_discharge_kwh": e[10],
            "wess_loss_kwh": e[11],
            "wess_stored_change_kwh": self.wess_stored_j / J_PER_KWH,
        }

    def summary(self) -> dict[str, float]:
        """Energies [kWh], ``energy_balance_error`` (relative), voltages, ``receptivity``."""
        out = self.energies_kwh()
        src = out["substation_energy_kwh"] + out["wess_discharge_kwh"] + out["regen_accepted_kwh"]
        sink = (out["traction_energy_kwh"] + out["line_loss_kwh"] + out["substation_loss_kwh"]
                + out["wess_charge_kwh"])
        out["energy_balance_error"] = (src - sink) / src if src > 0 else 0.0
        off = out["regenerated_energy_kwh"]
        out["receptivity"] = out["regen_accepted_kwh"] / off if off > 0 else float("nan")
        out["min_train_voltage_v"] = (self.min_train_voltage_v
                                      if np.isfinite(self.min_train_voltage_v) else float("nan"))
        out["max_train_voltage_v"] = (self.max_train_voltage_v
                                      if np.isfinite(self.max_train_voltage_v) else float("nan"))
        out["ticks"] = self.ticks
        out["duration_s"] = self.duration_s
        return out
