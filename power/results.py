"""Results layer: the arrays of one solved snapshot, its ledger terms and records.

Sign conventions (all powers in W, at the network side of each element):

* train ``granted_power_w``: signed like the request; + traction actually delivered
  (after current limiting), - regeneration actually accepted by the network.
* ``burnt_w`` >= 0: regeneration offered but not accepted (dissipated on board).
* ``curtailed_w`` >= 0: traction requested but not delivered (low voltage).
* substation ``power_w`` = V_bus I + (R_loss + R_feed) I^2: power taken from the supply
  (negative only for a reversible substation returning power); the busbar sits at
  V_bus = E - (R_s + R_feed) I (the regulation curve and the feeder), and only R_loss <= R_s
  of the regulation dissipates (with R_loss = R_s, power_w = E I);
  ``loss_w`` = R_loss I^2: the rectifier loss; ``feeder_loss_w`` = R_feed I^2;
  ``busbar_power_w`` = V_bus I.
* WESS ``power_w``: + charging (taken from the network), - discharging (given to it);
  ``loss_w`` >= 0: conversion loss inside the WESS.

Power balance of every snapshot (Tellegen's theorem on the linear network):

    sum(substation power) + WESS discharge + regen accepted
        = traction granted + line loss + substation loss + feeder loss + WESS charge
"""

from __future__ import annotations

from typing import Any

import numpy as np

from power.ledger import LedgerTerms

try:
    from power._kernel import ledger_terms as _ledger_kernel
    from power._kernel import wess_update as _wess_update
except ImportError:  # pragma: no cover - numba missing
    _ledger_kernel = _wess_update = None


def ledger_terms(req, v, i, n, sub_e, isub, vbus, sub_bus, eta_c, eta_d, r_loss,
                 r_feed) -> np.ndarray:
    """The scalar ledger terms (numpy reference of ``power._kernel.ledger_terms``).

    The index is the field order of :class:`power.ledger.LedgerTerms` (use
    ``Snapshot.terms()`` for the named terms). Powers in W, voltages in V.
    """
    vb = vbus[sub_bus]
    psub = (vb + (r_loss + r_feed) * isub) * isub
    p = v * i
    pt, rq = p[:n], req
    pw = p[n:]
    out = np.zeros(16)
    out[0] = psub.sum()
    out[1] = (r_loss * isub * isub).sum()
    out[15] = (r_feed * isub * isub).sum()
    out[2] = rq[rq > 0].sum()
    out[3] = pt[pt > 0].sum()
    out[4] = np.maximum(rq - pt, 0.0)[rq > 0].sum()
    out[5] = -rq[rq < 0].sum()
    out[6] = -pt[pt < 0].sum()
    out[7] = np.maximum(pt - rq, 0.0)[rq < 0].sum()
    out[8] = (vb * isub).sum() - p.sum()
    out[9] = pw[pw > 0].sum()
    out[10] = -pw[pw < 0].sum()
    out[11] = ((1 - eta_c) * np.maximum(pw, 0) + (1 / eta_d - 1) * np.maximum(-pw, 0)).sum()
    out[12] = -psub[psub < 0].sum()
    out[13] = pt.min() if n else np.nan
    out[14] = pt.max() if n else np.nan
    if n:
        out[13], out[14] = v[:n].min(), v[:n].max()
    return out


class SnapshotPowers:
    """Powers derived from a solved snapshot, chain (:class:`Snapshot`) or mesh
    (:class:`power.mesh.MeshSnapshot`): per train from ``requested_w`` and
    ``granted_power_w`` [W]; per substation from ``substation_current_a`` [A], the busbar
    voltage at each substation ``substation_voltage_v`` [V] and the network's
    ``sub_r_loss`` / ``sub_r_feed`` [Ohm]."""

    __slots__ = ()

    @property
    def burnt_w(self) -> np.ndarray:
        """Per train [W] >= 0: regeneration offered but not accepted."""
        req = self.requested_w
        return np.where(req < 0, np.maximum(self.granted_power_w - req, 0.0), 0.0)

    @property
    def curtailed_w(self) -> np.ndarray:
        """Per train [W] >= 0: traction requested but not delivered."""
        req = self.requested_w
        return np.where(req > 0, np.maximum(req - self.granted_power_w, 0.0), 0.0)

    @property
    def substation_power_w(self) -> np.ndarray:
        """Power from the supply per substation [W]: V_bus I + (R_loss + R_feed) I^2."""
        i = self.substation_current_a
        return (self.substation_voltage_v + (self.net.sub_r_loss + self.net.sub_r_feed) * i) * i

    @property
    def substation_loss_w(self) -> np.ndarray:
        """R_loss I^2 per substation [W] >= 0: the rectifier's dissipated loss."""
        i = self.substation_current_a
        return self.net.sub_r_loss * i * i

    @property
    def feeder_loss_w(self) -> np.ndarray:
        """R_feed I^2 per substation [W] >= 0: loss in its feeder cable."""
        i = self.substation_current_a
        return self.net.sub_r_feed * i * i


class Snapshot(SnapshotPowers):
    """One solved snapshot (arrays in input order; see the module doc for signs)."""

    __slots__ = ("net", "track", "chainage_m", "requested_w", "voltage_v", "current_a",
                 "state", "bus_voltage_v", "substation_current_a", "substation_conducting",
                 "soc_before", "dt_s", "iterations", "converged", "_cache")

    def __init__(self, net, track, chainage_m, requested_w, v_points, i_points, state, vbus,
                 isub, conducting, soc_before, dt_s, iterations):
        self.net = net
        n = chainage_m.shape[0]
        self.track = track
        self.chainage_m = chainage_m
        self.requested_w = requested_w
        self.voltage_v = v_points           # all points: trains then WESS
        self.current_a = i_points           # drawn from the network [A]
        self.state = state                  # element state 0..4 (see power.solver)
        self.bus_voltage_v = vbus
        self.substation_current_a = isub    # supplied into the network [A]
        self.substation_conducting = conducting
        self.soc_before = soc_before
        self.dt_s = dt_s
        self.iterations = int(iterations)
        self.converged = True
        self._cache: dict[str, Any] = {"n": n}

    def with_soc(self, soc, dt_s) -> "Snapshot":
        """This snapshot (zero trains, idle WESS) for another SoC and tick."""
        s = Snapshot(self.net, self.track, self.chainage_m, self.requested_w, self.voltage_v,
                     self.current_a, self.state, self.bus_voltage_v, self.substation_current_a,
                     self.substation_conducting, soc, dt_s, 0)
        return s

    # ---------------------------------------------------------------- per train
    @property
    def n_trains(self) -> int:
        return self._cache["n"]

    @property
    def power_w(self) -> np.ndarray:
        """Power drawn by every point (trains then WESS) [W]: V I."""
        c = self._cache
        if "p" not in c:
            c["p"] = self.voltage_v * self.current_a
        return c["p"]

    @property
    def train_voltage_v(self) -> np.ndarray:
        return self.voltage_v[: self.n_trains]

    @property
    def train_current_a(self) -> np.ndarray:
        return self.current_a[: self.n_trains]

    @property
    def granted_power_w(self) -> np.ndarray:
        """Per train [W], signed like the request (see module doc)."""
        return self.power_w[: self.n_trains]

    @property
    def burnt_w(self) -> np.ndarray:
        """Per train [W] >= 0: regeneration offered but not accepted (computed once)."""
        c = self._cache
        if "burnt" not in c:
            c["burnt"] = SnapshotPowers.burnt_w.fget(self)
        return c["burnt"]

    @property
    def regen_clamped(self) -> np.ndarray:
        """Per train: True where regeneration is held at the train's maximum voltage."""
        return (self.requested_w < 0) & (self.state[: self.n_trains] == 1)

    # ---------------------------------------------------------------- substations
    @property
    def substation_voltage_v(self) -> np.ndarray:
        return self.bus_voltage_v[self.net.sub_bus]

    @property
    def substation_busbar_power_w(self) -> np.ndarray:
        return self.substation_voltage_v * self.substation_current_a

    @property
    def rectifier_voltage_v(self) -> np.ndarray:
        """Rectifier output per substation [V]: E - R_s I (its regulation curve)."""
        return self.net.sub_e - self.net.sub_r * self.substation_current_a

    # ---------------------------------------------------------------- WESS
    @property
    def wess_voltage_v(self) -> np.ndarray:
        return self.voltage_v[self.n_trains:]

    @property
    def wess_power_w(self) -> np.ndarray:
        """Per WESS [W]: + charging, - discharging (network side)."""
        return self.power_w[self.n_trains:]

    def _wess(self):
        """(loss_w, soc_after) of the WESS, computed once."""
        c = self._cache
        w = c.get("wess")
        if w is None:
            net = self.net
            pw = self.wess_power_w
            if net.n_wess == 0:
                w = (pw, self.soc_before)
            elif _wess_update is not None and net.backend == "numba":
                w = _wess_update(pw, self.soc_before, float(self.dt_s), net.wess_soc_min,
                                 net.wess_soc_max, net.wess_energy_j, net.wess_eta_c,
                                 net.wess_eta_d)
            else:
                loss = np.where(pw > 0, (1.0 - net.wess_eta_c) * pw,
                                (1.0 / net.wess_eta_d - 1.0) * np.maximum(-pw, 0.0))
                s = self.soc_before + (pw - loss) * self.dt_s / net.wess_energy_j
                # the power limits keep it inside the window; clip only rounding
                s = np.clip(s, np.minimum(net.wess_soc_min, self.soc_before),
                            np.maximum(net.wess_soc_max, self.soc_before))
                w = (loss, s)
            c["wess"] = w
        return w

    @property
    def wess_loss_w(self) -> np.ndarray:
        """Per WESS [W]: (1 - eta_c) P charging, (1/eta_d - 1) |P| discharging."""
        return self._wess()[0]

    @property
    def wess_stored_w(self) -> np.ndarray:
        """Per WESS [W]: rate of change of stored energy (= power_w - loss_w)."""
        return self.wess_power_w - self.wess_loss_w

    @property
    def soc(self) -> np.ndarray:
        """WESS state of charge after this tick [fraction]: pass it to the next solve."""
        return self._wess()[1]

    # ---------------------------------------------------------------- ledger (scalars, W)
    def _terms(self) -> np.ndarray:
        c = self._cache
        t = c.get("terms")
        if t is None:
            net = self.net
            args = (self.requested_w, self.voltage_v, self.current_a, self.n_trains, net.sub_e,
                    self.substation_current_a, self.bus_voltage_v, net.sub_bus, net.wess_eta_c,
                    net.wess_eta_d, net.sub_r_loss, net.sub_r_feed)
            t = _ledger_kernel(*args) if (_ledger_kernel is not None
                                          and net.backend == "numba") else ledger_terms(*args)
            c["terms"] = t
        return t

    def terms(self) -> LedgerTerms:
        """The snapshot's ledger terms, named (:class:`power.ledger.LedgerTerms`)."""
        c = self._cache
        t = c.get("named")
        if t is None:
            t = c["named"] = LedgerTerms.from_array(self._terms())
        return t

    @property
    def line_loss_w(self) -> float:
        """Conductor + return losses [W]: sum(V_bus I_sub) - sum(V_i I_i) (Tellegen)."""
        return self.terms().line_loss_w

    @property
    def feeder_loss_total_w(self) -> float:
        return self.terms().feeder_loss_w

    @property
    def traction_w(self) -> float:
        return self.terms().traction_w

    @property
    def traction_requested_w(self) -> float:
        return self.terms().traction_requested_w

    @property
    def regen_offered_w(self) -> float:
        return self.terms().regen_offered_w

    @property
    def regen_accepted_w(self) -> float:
        return self.terms().regen_accepted_w

    @property
    def regen_burnt_w(self) -> float:
        return self.terms().regen_burnt_w

    @property
    def substation_total_w(self) -> float:
        return self.terms().substation_w

    @property
    def substation_loss_total_w(self) -> float:
        return self.terms().substation_loss_w

    @property
    def wess_charge_w(self) -> float:
        return self.terms().wess_charge_w

    @property
    def wess_discharge_w(self) -> float:
        return self.terms().wess_discharge_w

    @property
    def wess_loss_total_w(self) -> float:
        return self.terms().wess_loss_w

    # the split of accepted regeneration: see power.ledger (returned, then WESS, then reused)
    @property
    def regen_returned_w(self) -> float:
        """Accepted regeneration returned through reversible substations [W]."""
        return self.terms().regen_returned_w

    @property
    def regen_to_wess_w(self) -> float:
        return self.terms().regen_to_wess_w

    @property
    def regen_reused_w(self) -> float:
        """Accepted regeneration taken by other trains (with the line loss of carrying it)."""
        return self.terms().regen_reused_w

    @property
    def balance_error_w(self) -> float:
        """Sources - sinks of the snapshot's power balance [W] (should be ~0)."""
        return self.terms().balance_error_w

    @property
    def min_train_voltage_v(self) -> float:
        return self.terms().min_train_voltage_v

    @property
    def max_train_voltage_v(self) -> float:
        return self.terms().max_train_voltage_v

    def ledger_array(self) -> np.ndarray:
        """The raw ledger terms [W, V] (index in :func:`ledger_terms`)."""
        return self._terms()

    def ledger(self) -> dict[str, float]:
        """The scalar ledger terms of this snapshot [W] (multiply by dt for J)."""
        return self.terms().as_dict()

    # ---------------------------------------------------------------- records
    def node_records(self, train_ids: list[str] | None = None) -> list[dict[str, Any]]:
        """One record per node: substation busbars, trains, WESS (for ``nodes.csv``)."""
        net = self.net
        out: list[dict[str, Any]] = []
        vs, isub, ps = self.substation_voltage_v, self.substation_current_a, \
            self.substation_power_w
        for k, name in enumerate(net.sub_names):
            out.append({"node": name, "kind": "substation", "track": "",
                        "chainage_m": float(net.sub_x[k]), "voltage_v": float(vs[k]),
                        "current_a": float(isub[k]), "power_w": float(ps[k])})
        n = self.n_trains
        p = self.power_w
        for k in range(n):
            tid = train_ids[k] if train_ids is not None else f"train_{k}"
            out.append({"node": tid, "kind": "train", "track": int(self.track[k]),
                        "chainage_m": float(self.chainage_m[k]),
                        "voltage_v": float(self.voltage_v[k]),
                        "current_a": float(self.current_a[k]), "power_w": float(p[k])})
        for k, name in enumerate(net.wess_names):
            out.append({"node": name, "kind": "wess", "track": "",
                        "chainage_m": float(net.wess_x[k]),
                        "voltage_v": float(self.voltage_v[n + k]),
                        "current_a": float(self.current_a[n + k]), "power_w": float(p[n + k])})
        return out

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary of the snapshot (``summary.json``)."""
        net = self.net
        return {
            "network": net.name,
            "converged": self.converged,
            "iterations": self.iterations,
            "trains": self.n_trains,
            "substations": {
                name: {"power_w": float(self.substation_power_w[k]),
                       "loss_w": float(self.substation_loss_w[k]),
                       "feeder_loss_w": float(self.feeder_loss_w[k]),
                       "current_a": float(self.substation_current_a[k]),
                       "busbar_voltage_v": float(self.substation_voltage_v[k]),
                       "conducting": bool(self.substation_conducting[k])}
                for k, name in enumerate(net.sub_names)},
            "wess": {
                name: {"power_w": float(self.wess_power_w[k]),
                       "loss_w": float(self.wess_loss_w[k]),
                       "soc_before": float(self.soc_before[k]), "soc_after": float(self.soc[k])}
                for k, name in enumerate(net.wess_names)},
            **self.ledger(),
            "min_train_voltage_v": self.min_train_voltage_v,
            "max_train_voltage_v": self.max_train_voltage_v,
        }
