"""The energy ledger: named power terms of one snapshot, and their energies over many ticks.

    led = EnergyLedger()
    for each tick: res = net.solve(...); led.add(res, dt_s)     # or led.add_terms(terms, dt_s)
    led.add_on_board(energy_j)      # regeneration the braking trains used themselves (kernel side)
    led.summary()                   # kWh keys, balance errors, receptivity, voltages

This is the one ledger of the project: the coupled simulation (:mod:`netsim.coupling`), the
ideal supply (:mod:`netsim.supply`), ``netsim powerflow`` and the tests all use it.

Regeneration, from the braking train to where it ends (the split, defined here once)::

    regenerated (kernel, per train and tick: regen_gross)
      = on board     min(regen_gross, traction + aux): the braking train's own auxiliaries,
                     and its own traction in a tick that mixes braking and traction
      + offered      max(0, -p), p = traction - regen_gross + aux: what the network is offered
    offered  = accepted + burnt         (burnt: the network could not take it; resistors)
    accepted = returned + to WESS + reused, credited per tick in this order:
      returned  min(accepted, power returned through reversible substations)
      to WESS   min(WESS charge, accepted - returned)
      reused    the rest: taken by other trains (with the line loss of carrying it)

(In a linear network the split of accepted regeneration is not unique: this order is a
ledger convention.) With the ideal supply every offered watt is taken by the supply
(``returned``), nothing is burnt, reused or stored. The identity

    regenerated = on board + reused + to WESS + returned + burnt

is checked for every simulated day (:func:`netsim.runner.check_day_balance`); on board is
computed from the kernel's per-tick regeneration and traction, not as a difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

J_PER_KWH = 3.6e6


class LedgerTerms(NamedTuple):
    """The scalar terms of one solved snapshot [W] (voltages [V]); the field order is the
    index of ``power.results.ledger_terms`` and of the compiled ``power._kernel.ledger_terms``."""

    substation_w: float            # from the supply: sum of V_bus I + (R_loss + R_feed) I^2
    substation_loss_w: float       # rectifier loss: sum of R_loss I^2
    traction_requested_w: float    # positive requests (traction + auxiliaries)
    traction_w: float              # traction (+ auxiliaries) delivered
    traction_curtailed_w: float    # requested but not delivered (low voltage)
    regen_offered_w: float         # offered to the network: -sum of negative requests
    regen_accepted_w: float        # taken by the network
    regen_burnt_w: float           # offered but not taken (burnt on board)
    line_loss_w: float             # conductor + return losses
    wess_charge_w: float
    wess_discharge_w: float
    wess_loss_w: float
    substation_returned_w: float   # power returned through reversible substations
    min_train_voltage_v: float     # nan without trains
    max_train_voltage_v: float
    feeder_loss_w: float = 0.0     # feeder cables: sum of R_feed I^2

    @classmethod
    def from_array(cls, a: np.ndarray) -> "LedgerTerms":
        return cls._make(a.tolist())

    # the split of accepted regeneration (module doc)
    @property
    def regen_returned_w(self) -> float:
        return min(self.regen_accepted_w, self.substation_returned_w)

    @property
    def regen_to_wess_w(self) -> float:
        return min(self.wess_charge_w, max(self.regen_accepted_w - self.substation_returned_w, 0.0))

    @property
    def regen_reused_w(self) -> float:
        return self.regen_accepted_w - self.regen_returned_w - self.regen_to_wess_w

    @property
    def balance_error_w(self) -> float:
        """Sources - sinks of the snapshot's power balance [W] (Tellegen; ~0)."""
        return ((self.substation_w + self.wess_discharge_w + self.regen_accepted_w)
                - (self.traction_w + self.line_loss_w + self.substation_loss_w
                   + self.feeder_loss_w + self.wess_charge_w))

    def as_dict(self) -> dict[str, float]:
        """The snapshot's ledger [W] (``Snapshot.ledger()``, ``netsim powerflow``)."""
        return {
            "substation_w": self.substation_w,
            "substation_loss_w": self.substation_loss_w,
            "traction_requested_w": self.traction_requested_w,
            "traction_w": self.traction_w,
            "traction_curtailed_w": self.traction_curtailed_w,
            "regen_offered_w": self.regen_offered_w,
            "regen_accepted_w": self.regen_accepted_w,
            "regen_reused_w": self.regen_reused_w,
            "regen_to_wess_w": self.regen_to_wess_w,
            "regen_returned_w": self.regen_returned_w,
            "regen_burnt_w": self.regen_burnt_w,
            "line_loss_w": self.line_loss_w,
            "feeder_loss_w": self.feeder_loss_w,
            "wess_charge_w": self.wess_charge_w,
            "wess_discharge_w": self.wess_discharge_w,
            "wess_loss_w": self.wess_loss_w,
            "balance_error_w": self.balance_error_w,
        }


@dataclass
class EnergyLedger:
    """Energies [J] accumulated over ticks (see the module doc for the regeneration split)."""

    substation_j: float = 0.0
    substation_loss_j: float = 0.0
    line_loss_j: float = 0.0
    feeder_loss_j: float = 0.0
    traction_requested_j: float = 0.0
    delivered_j: float = 0.0            # traction + auxiliaries delivered to the trains
    traction_curtailed_j: float = 0.0
    regen_offered_j: float = 0.0
    regen_accepted_j: float = 0.0
    regen_burnt_j: float = 0.0
    regen_returned_j: float = 0.0
    regen_to_wess_j: float = 0.0
    regen_on_board_j: float = 0.0       # kernel side (add_on_board)
    wess_charge_j: float = 0.0
    wess_discharge_j: float = 0.0
    wess_loss_j: float = 0.0
    wess_stored_j: float = 0.0          # sum of (power - loss) dt of all WESS
    train_drawn_j: float = 0.0          # what the trains' kernels asked (positive requests)
    min_train_voltage_v: float = math.inf
    max_train_voltage_v: float = -math.inf
    ticks: int = 0
    duration_s: float = 0.0

    def add(self, res, dt_s: float, drawn_w: float | None = None) -> LedgerTerms:
        """Add one solved snapshot held for ``dt_s`` [s]; returns its terms. ``drawn_w``: what
        the trains' own model drew [W] (default: the snapshot's positive requests)."""
        t = res.terms()
        self.add_terms(t, dt_s, drawn_w)
        if res.net.n_wess:
            self.wess_stored_j += float(res.wess_stored_w.sum()) * dt_s
        return t

    def add_terms(self, t: LedgerTerms, dt_s: float, drawn_w: float | None = None) -> None:
        self.substation_j += t.substation_w * dt_s
        self.substation_loss_j += t.substation_loss_w * dt_s
        self.line_loss_j += t.line_loss_w * dt_s
        self.feeder_loss_j += t.feeder_loss_w * dt_s
        self.traction_requested_j += t.traction_requested_w * dt_s
        self.delivered_j += t.traction_w * dt_s
        self.traction_curtailed_j += t.traction_curtailed_w * dt_s
        self.regen_offered_j += t.regen_offered_w * dt_s
        self.regen_accepted_j += t.regen_accepted_w * dt_s
        self.regen_burnt_j += t.regen_burnt_w * dt_s
        self.regen_returned_j += t.regen_returned_w * dt_s
        self.regen_to_wess_j += t.regen_to_wess_w * dt_s
        self.wess_charge_j += t.wess_charge_w * dt_s
        self.wess_discharge_j += t.wess_discharge_w * dt_s
        self.wess_loss_j += t.wess_loss_w * dt_s
        self.train_drawn_j += (t.traction_requested_w if drawn_w is None else drawn_w) * dt_s
        if t.min_train_voltage_v < self.min_train_voltage_v:     # nan (no trains) never is
            self.min_train_voltage_v = t.min_train_voltage_v
        if t.max_train_voltage_v > self.max_train_voltage_v:
            self.max_train_voltage_v = t.max_train_voltage_v
        self.ticks += 1
        self.duration_s += dt_s

    def set_sums(self, acc) -> None:
        """Take the sums of a fresh ledger's ticks accumulated elsewhere in the order of
        :meth:`add_terms` (``ACC_FIELDS``; ``power._kernel.tick_finish``, which adds each
        tick's terms as :meth:`add` does, so the sums are the same to the bit)."""
        for name, value in zip(ACC_FIELDS, acc.tolist()):
            setattr(self, name, value)
        self.ticks = int(self.ticks)

    def add_ideal(self, offered_j: float) -> None:
        """Regeneration offered to the ideal supply [J]: everything is taken (returned to it)."""
        self.regen_offered_j += offered_j
        self.regen_accepted_j += offered_j
        self.regen_returned_j += offered_j

    def add_on_board(self, energy_j: float) -> None:
        """Regeneration the braking trains consumed themselves [J] (kernel side)."""
        self.regen_on_board_j += energy_j

    @property
    def regen_reused_j(self) -> float:
        return self.regen_accepted_j - self.regen_returned_j - self.regen_to_wess_j

    def network_balance_error(self) -> float:
        """(sources - sinks) / sources of the network's energy balance (Tellegen)."""
        src = self.substation_j + self.wess_discharge_j + self.regen_accepted_j
        sink = (self.delivered_j + self.line_loss_j + self.substation_loss_j + self.feeder_loss_j
                + self.wess_charge_j)
        return (src - sink) / max(src, 1.0)

    def train_network_mismatch(self) -> float:
        """(kernel draw - delivered) / kernel draw: the trains got what they ran with."""
        return (self.train_drawn_j - self.delivered_j) / max(self.train_drawn_j, 1.0)

    def regen_summary(self) -> dict[str, float | None]:
        """The regeneration terms [kWh] and the receptivity (accepted / offered)."""
        k = 1.0 / J_PER_KWH
        offered = self.regen_offered_j
        return {
            "regen_offered_kwh": offered * k,
            "regen_used_on_board_kwh": self.regen_on_board_j * k,
            "regen_reused_by_trains_kwh": self.regen_reused_j * k,
            "regen_to_wess_kwh": self.regen_to_wess_j * k,
            "regen_returned_to_substations_kwh": self.regen_returned_j * k,
            "regen_burnt_kwh": self.regen_burnt_j * k,
            "receptivity": (self.regen_accepted_j / offered) if offered > 0 else None,
        }

    def summary(self) -> dict[str, object]:
        """Every term [kWh], the balance errors (relative) and the train voltages [V]."""
        k = 1.0 / J_PER_KWH
        net_err = self.network_balance_error()
        train_err = self.train_network_mismatch()
        regen = self.regen_summary()
        return {
            "substation_energy_kwh": self.substation_j * k,
            "substation_loss_kwh": self.substation_loss_j * k,
            "line_loss_kwh": self.line_loss_j * k,
            "feeder_loss_kwh": self.feeder_loss_j * k,
            "delivered_to_trains_kwh": self.delivered_j * k,
            "traction_requested_kwh": self.traction_requested_j * k,
            "traction_curtailed_kwh": self.traction_curtailed_j * k,
            "regen_accepted_kwh": self.regen_accepted_j * k,
            **{key: v for key, v in regen.items() if key != "receptivity"},
            "wess_charge_kwh": self.wess_charge_j * k,
            "wess_discharge_kwh": self.wess_discharge_j * k,
            "wess_loss_kwh": self.wess_loss_j * k,
            "wess_stored_change_kwh": self.wess_stored_j * k,
            "receptivity": regen["receptivity"],
            "energy_balance_error": max(abs(net_err), abs(train_err)),
            "network_balance_error": net_err,
            "train_network_mismatch": train_err,
            "min_train_voltage_v": (self.min_train_voltage_v
                                    if math.isfinite(self.min_train_voltage_v) else None),
            "max_train_voltage_v": (self.max_train_voltage_v
                                    if math.isfinite(self.max_train_voltage_v) else None),
            "ticks": self.ticks,
            "duration_s": self.duration_s,
        }


# the order of the sums power._kernel.tick_finish accumulates (EnergyLedger.set_sums)
ACC_FIELDS = ("substation_j", "substation_loss_j", "line_loss_j", "feeder_loss_j",
              "traction_requested_j", "delivered_j", "traction_curtailed_j", "regen_offered_j",
              "regen_accepted_j", "regen_burnt_j", "regen_returned_j", "regen_to_wess_j",
              "wess_charge_j", "wess_discharge_j", "wess_loss_j", "train_drawn_j",
              "min_train_voltage_v", "max_train_voltage_v", "ticks", "duration_s",
              "wess_stored_j")
