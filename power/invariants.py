"""Independent checks of a solved snapshot (used by the tests and ``netsim powerflow``).

The solver never forms branch currents; here the full node-branch network is rebuilt
from the snapshot (busbars, every train on its track, conductor branches between
neighbours), branch currents are computed from Ohm's law and Kirchhoff's current law
is checked at every node.  The line loss sum(I^2 R) over the branches is compared
with the snapshot's, and the element limits are checked (rectifiers do not conduct
backwards, no train above its maximum voltage, SoC inside its window).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class InvariantReport:
    kcl_max_a: float                 # worst KCL residual over all nodes [A]
    kcl_rel: float                   # ... relative to the largest current in the network
    line_loss_branches_w: float      # sum of I^2 R over the rebuilt branches [W]
    line_loss_rel_error: float       # vs the snapshot's line_loss_w (relative; floor 1 kW)
    balance_error_w: float           # sources - sinks [W]
    balance_rel: float               # ... relative to the total source power
    violations: list[str] = field(default_factory=list)

    def ok(self, rtol: float = 1e-9) -> bool:
        return (self.kcl_rel <= rtol and self.line_loss_rel_error <= max(rtol, 1e-12)
                and self.balance_rel <= rtol and not self.violations)

    def assert_ok(self, rtol: float = 1e-9) -> None:
        if not self.ok(rtol):
            raise AssertionError(f"power-flow invariants violated (rtol {rtol}): {self}")


def check_invariants(res, *, v_tol: float = 1e-6) -> InvariantReport:
    """Check Kirchhoff's current law at every node and the power balance of ``res``."""
    net = res.net
    n = res.n_trains
    mb = net.bus_x.size
    r = net.r_ohm_per_m
    vbus = res.bus_voltage_v
    # net current injected into the conductor network at each busbar [A]
    inj_bus = np.zeros(mb)
    np.add.at(inj_bus, net.sub_bus, res.substation_current_a)
    if net.n_wess:
        np.add.at(inj_bus, net.wess_bus, -res.current_a[n:])
    flow_out_bus = np.zeros(mb)      # current leaving each busbar into the conductors
    kcl = []
    loss = 0.0
    imax = float(np.abs(res.substation_current_a).max(initial=0.0))
    imax = max(imax, float(np.abs(res.current_a).max(initial=0.0)))
    if n:
        slot, u, _, _, _ = net.locate(res.track, res.chainage_m)
    else:
        slot = u = np.zeros(0)
    for s in range(mb + 1):
        ia, ib = int(net.slot_ia[s]), int(net.slot_ib[s])
        interior = 0 < s < mb
        length = float(net.slot_len[s])
        for t in range(net.tracks):
            idx = np.flatnonzero((slot == s) & (res.track == t)) if n else np.zeros(0, int)
            idx = idx[np.argsort(u[idx], kind="stable")]
            # nodes along the chain: (u, voltage, drawn current); coincident points merged
            nodes: list[list[float]] = []
            for k in idx:
                if nodes and abs(u[k] - nodes[-1][0]) < 1e-9:
                    if abs(res.voltage_v[k] - nodes[-1][1]) > v_tol:
                        kcl.append(float("inf"))
                    nodes[-1][2] += res.current_a[k]
                else:
                    nodes.append([float(u[k]), float(res.voltage_v[k]), float(res.current_a[k])])
            if not interior and not nodes:
                continue
            # chain: busbar a (u = 0) -> nodes -> busbar b (u = L) or open end
            u_prev, v_prev = 0.0, float(vbus[ia])
            i_into = []          # current flowing into each node from the a side
            for (uk, vk, _) in nodes:
                rr = r * (uk - u_prev)
                ik = (v_prev - vk) / rr if rr > 0 else None
                if rr > 0:
                    loss += ik * ik * rr
                i_into.append(ik)
                u_prev, v_prev = uk, vk
            i_tail = None
            if interior:
                rr = r * (length - u_prev)
                if rr > 0:
                    i_tail = (v_prev - float(vbus[ib])) / rr
                    loss += i_tail * i_tail * rr
            else:
                i_tail = 0.0     # open end of a stub
            # zero-length first/last branches (a train exactly at a busbar): infer by KCL
            m = len(nodes)
            outs = i_into[1:] + [i_tail]
            for j in range(m):
                if i_into[j] is None and outs[j] is not None:
                    i_into[j] = outs[j] + nodes[j][2]
                    outs = i_into[1:] + [i_tail]
            if m and outs[-1] is None:
                outs[-1] = (i_into[-1] if i_into[-1] is not None else 0.0) - nodes[-1][2]
                i_tail = outs[-1]
            for j in range(m):
                if i_into[j] is not None and outs[j] is not None:
                    kcl.append(abs(i_into[j] - outs[j] - nodes[j][2]))
            first = i_into[0] if m else i_tail
            if first is None:
                first = 0.0
            flow_out_bus[ia] += first
            if interior:
                flow_out_bus[ib] -= i_tail if i_tail is not None else 0.0
    kcl.extend(np.abs(inj_bus - flow_out_bus).tolist())
    kcl_max = max(kcl) if kcl else 0.0
    # currents are judged against the largest current in the network, or the current the
    # largest request would draw at nominal voltage (an island of clamped braking trains
    # carries almost nothing), at least 1 A
    req = float(np.abs(res.requested_w).max(initial=0.0)) / net.cfg.nominal_voltage_v
    scale = max(imax, req, 1.0)
    line = res.line_loss_w
    src = res.substation_total_w + res.wess_discharge_w + res.regen_accepted_w
    bal = res.balance_error_w
    viol = []
    vmax_train = res.max_train_voltage_v
    if n and vmax_train > net.v_max + v_tol:
        viol.append(f"train voltage {vmax_train:.9g} V above max_voltage_v {net.v_max}")
    diode = ~net.sub_reversible & res.substation_conducting
    if (res.substation_current_a[diode] < -1e-9 * scale).any():
        viol.append("a diode substation conducts backwards")
    if net.n_wess:
        soc = res.soc
        if (soc < net.wess_soc_min - 1e-12).any() or (soc > net.wess_soc_max + 1e-12).any():
            viol.append(f"WESS SoC {soc.tolist()} outside its window")
    if n and (res.burnt_w < -1e-9).any():
        viol.append("negative burnt power")
    return InvariantReport(
        kcl_max_a=kcl_max, kcl_rel=kcl_max / scale, line_loss_branches_w=loss,
        line_loss_rel_error=abs(loss - line) / max(abs(line), 1e3),
        balance_error_w=bal, balance_rel=abs(bal) / max(src, 1.0), violations=viol)
