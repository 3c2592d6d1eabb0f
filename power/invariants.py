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
    # nodal rebuild (cross-bonded return): worst |V_rebuilt - V_snapshot| at trains and
    # busbars [V], relative to the nominal voltage
    v_mismatch_v: float = 0.0
    v_mismatch_rel: float = 0.0

    def ok(self, rtol: float = 1e-9) -> bool:
        return (self.kcl_rel <= rtol and self.line_loss_rel_error <= max(rtol, 1e-12)
                and self.balance_rel <= rtol and self.v_mismatch_rel <= max(rtol, 1e-12)
                and not self.violations)

    def assert_ok(self, rtol: float = 1e-9) -> None:
        if not self.ok(rtol):
            raise AssertionError(f"power-flow invariants violated (rtol {rtol}): {self}")


def check_invariants(res, *, v_tol: float = 1e-6, nodal: bool | None = None) -> InvariantReport:
    """Check Kirchhoff's current law at every node and the power balance of ``res``.

    ``nodal`` (default: when the return is cross-bonded, whose rail potentials the snapshot
    does not hold): rebuild the whole network -- every conductor rail and every return as
    its own chain of resistors between the points, busbars, trains and WESS as current
    injections -- solve its nodal equations independently, and compare the rebuilt train
    and busbar voltages with the snapshot's; the line loss is then sum(I^2 R) over the
    rebuilt branches.
    """
    net = res.net
    if nodal is None:
        nodal = net.cross_bonded
    if nodal:
        return _check_nodal(res, v_tol)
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
    line, src, bal, viol = _shared_checks(res, net, v_tol, scale)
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


def _shared_checks(res, net, v_tol, scale):
    """What both checks share: (line loss [W], sources [W], balance error [W], violations):
    no regenerating train above its voltage limit, no diode substation conducting backwards
    (beyond 1e-9 of the current ``scale`` [A])."""
    line = res.line_loss_w
    src = res.substation_total_w + res.wess_discharge_w + res.regen_accepted_w
    bal = res.balance_error_w
    viol = []
    over = _regenerating_above_limit(res, v_tol)
    if over is not None:
        viol.append(over)
    diode = ~net.sub_reversible & res.substation_conducting
    if (res.substation_current_a[diode] < -1e-9 * scale).any():
        viol.append("a diode substation conducts backwards")
    return line, src, bal, viol


def _regenerating_above_limit(res, v_tol: float) -> str | None:
    """A train injecting power above max_voltage_v (its chopper holds it there). With a
    cross-bonded return an idle or motoring train may see a little more: a braking train on
    the other track lowers the common return's potential under it, which no clamp of its
    own can undo (without bonding no train ever exceeds the highest clamp)."""
    n = res.n_trains
    if not n:
        return None
    net = res.net
    v = res.train_voltage_v
    bad = v > net.v_max + v_tol
    if net.cross_bonded:
        bad &= res.granted_power_w < 0.0
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        return f"train {k} voltage {v[k]:.9g} V above max_voltage_v {net.v_max}"
    return None


def _check_nodal(res, v_tol: float) -> InvariantReport:
    net = res.net
    n = res.n_trains
    mb = net.bus_x.size
    cond = net.cfg.conductors
    r3 = cond.third_rail_ohm_per_km / 1000.0
    rr = cond.return_ohm_per_km / 1000.0
    nodes: dict[tuple, int] = {}
    alias: dict[tuple, int] = {}         # points at a busbar: the busbar's node

    def node(key) -> int:
        if key not in nodes:
            nodes[key] = len(nodes)
        return nodes[key]

    for b in range(mb):
        node(("+", b))
        node(("-", b))
    branches: list[tuple[int, int, float]] = []
    if n:
        slot, u, _, _, _ = net.locate(res.track, res.chainage_m)
    else:
        slot = u = np.zeros(0)
    upos = np.round(u, 9) if n else u
    train_nodes = []
    for s in range(mb + 1):
        ia, ib = int(net.slot_ia[s]), int(net.slot_ib[s])
        interior = 0 < s < mb
        length = float(net.slot_len[s])
        # conductors of this slot: (name, resistance per m, the trains on it)
        ins = np.flatnonzero(slot == s) if n else np.zeros(0, int)
        conds = [(("third", t), r3, ins[res.track[ins] == t], "+") for t in range(net.tracks)]
        if net.cross_bonded:
            conds.append((("ret",), rr / net.tracks, ins, "-"))
        else:
            conds += [(("ret", t), rr, ins[res.track[ins] == t], "-") for t in range(net.tracks)]
        for name, r, idx, pol in conds:
            pos = sorted(set(upos[idx].tolist()))
            if not interior and not pos:
                continue
            prev_u, prev = 0.0, nodes[(pol, ia)]
            for q in pos:
                if q <= 0.0:                     # a point at a busbar is that busbar's node
                    alias[(s, name, q)] = prev
                    continue
                if interior and q >= length:
                    alias[(s, name, q)] = nodes[(pol, ib)]
                    continue
                k = node((s, name, q))
                branches.append((prev, k, r * (q - prev_u)))
                prev_u, prev = q, k
            if interior:
                end = nodes[(pol, ib)]
                if length > prev_u:
                    branches.append((prev, end, r * (length - prev_u)))
    m = len(nodes)
    g = np.zeros((m, m))
    inj = np.zeros(m)
    for a, b, r in branches:
        y = 1.0 / r
        g[a, a] += y
        g[b, b] += y
        g[a, b] -= y
        g[b, a] -= y
    for k in range(n):
        s, t, q = int(slot[k]), int(res.track[k]), float(upos[k])
        kp, km = (s, ("third", t), q), (s, ("ret",) if net.cross_bonded else ("ret", t), q)
        plus = nodes[kp] if kp in nodes else alias[kp]
        minus = nodes[km] if km in nodes else alias[km]
        inj[plus] -= res.current_a[k]
        inj[minus] += res.current_a[k]
        train_nodes.append((plus, minus))
    # conducting substations: Norton sources (E, R_s + R_feed) between the busbar's poles
    # (their currents then follow from the rebuild and are compared too); blocked: open
    gsub = 1.0 / (net.sub_r + net.sub_r_feed)
    on = res.substation_conducting
    for k, b in enumerate(net.sub_bus):
        if on[k]:
            pp, mm = nodes[("+", int(b))], nodes[("-", int(b))]
            g_ = gsub[k]
            g[pp, pp] += g_
            g[mm, mm] += g_
            g[pp, mm] -= g_
            g[mm, pp] -= g_
            inj[pp] += g_ * net.sub_e[k]
            inj[mm] -= g_ * net.sub_e[k]
    for q, b in enumerate(net.wess_bus):
        inj[nodes[("+", int(b))]] -= res.current_a[n + q]
        inj[nodes[("-", int(b))]] += res.current_a[n + q]
    # references: the return at busbar 0; in an island (no rectifier conducting) also its
    # conductor, at the snapshot's busbar voltage
    fixed = {nodes[("-", 0)]: 0.0}
    if not on.any():
        fixed[nodes[("+", 0)]] = float(res.bus_voltage_v[0])
    keep = np.array([j for j in range(m) if j not in fixed])
    pot = np.zeros(m)
    for j, val in fixed.items():
        pot[j] = val
    fx = np.array(list(fixed))
    pot[keep] = np.linalg.solve(g[np.ix_(keep, keep)], inj[keep] - g[np.ix_(keep, fx)] @ pot[fx])
    isub = np.where(on, gsub * (net.sub_e - np.array(
        [pot[nodes[("+", int(b))]] - pot[nodes[("-", int(b))]] for b in net.sub_bus])), 0.0)
    kcl_total = float(np.abs(isub - res.substation_current_a).max(initial=0.0))
    loss = sum((pot[a] - pot[b]) ** 2 / r for a, b, r in branches)
    vt = np.array([pot[a] - pot[b] for a, b in train_nodes])
    vb = np.array([pot[nodes[("+", b)]] - pot[nodes[("-", b)]] for b in range(mb)])
    mis = float(np.abs(vb - res.bus_voltage_v).max(initial=0.0))
    if n:
        mis = max(mis, float(np.abs(vt - res.train_voltage_v).max()))
    imax = max(float(np.abs(res.substation_current_a).max(initial=0.0)),
               float(np.abs(res.current_a).max(initial=0.0)), 1.0)
    line, src, bal, viol = _shared_checks(res, net, v_tol, imax)
    return InvariantReport(
        kcl_max_a=kcl_total, kcl_rel=kcl_total / imax, line_loss_branches_w=loss,
        line_loss_rel_error=abs(loss - line) / max(abs(line), 1e3),
        balance_error_w=bal, balance_rel=abs(bal) / max(src, 1.0), violations=viol,
        v_mismatch_v=mis, v_mismatch_rel=mis / net.cfg.nominal_voltage_v)
