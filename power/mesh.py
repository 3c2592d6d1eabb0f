"""The supply as a graph: a general sparse nodal DC solve for any radial or meshed topology.

Beside today's chain solver (:mod:`power.network`, one line of busbars), this module takes a
networkx graph: **nodes** are busbars (``paralleled``: every track of every section meeting
there is tied together, the site of a substation or a track-paralleling hut) or plain section
ends and junctions (``paralleled`` false: track ``t`` of each section meets track ``t`` of
the others, no tie between tracks); **edges** are track sections (length, tracks, conductor
and return resistance per km, cross-bonded returns). Substations sit at nodes with the
rectifier model of :mod:`power.config` (regulation ``V = E - R_s I``, of which ``R_loss``
dissipates, a feeder ``R_feed`` in series, a diode unless ``reversible``).

Electrical model (modified nodal analysis, two layers)
------------------------------------------------------
Every point has a conductor (third-rail) potential and a return (running-rail) potential;
a train and a substation connect the two. A section's conductor rail of track ``t`` is a chain
of ``r3`` [Ohm/m]; its return is one chain per track of ``rr`` [Ohm/m] or, cross-bonded, one
common chain of ``rr / T`` (as :class:`power.network.Network` models it). Each train splits
the chains it touches at its position. With train currents ``I`` [A] (drawn from the
conductor, returned to the return) the linear part is ``Y u = J - A I`` (``Y`` the sparse
nodal matrix with the conducting rectifiers' conductances ``g = 1/(R_s + R_feed)``,
``J`` their Norton currents ``g E``, ``A`` the trains' incidence). Reducing it to the train
terminals (``Z = A^T Y^-1 A``, ``V0 = A^T Y^-1 J``):

    V = V0 - Z I                                                    (1)

the same form the chain solver solves, so the element laws are the same:

* traction: ``p(V) = min(P, P_rate s(V), I_max V)``, ``s = clip((V - V_min)/(V_cl - V_min),
  0, 1)`` (``V_min``: the train's cutout or the network's ``min_voltage_v``), ``I = p/V``;
* regeneration (request ``P < 0``): injects ``P/V`` while ``V <= V_max``; clamped at
  ``V = V_max`` (the excess burnt on board) while that asks for less than offered; idle if
  the line is held above ``V_max`` by others.

Islands: the connected components of the graph are solved together but referenced
separately (one return node grounded per component); a component without a substation is
dead (its trains get nothing, their regeneration is burnt). A component whose rectifiers
all block (regeneration surplus) floats: its conductor layer gets an unknown potential
``V_ref`` and the island's KCL ``sum I = 0`` closes the system (as in the chain solver).
Rectifier diodes are an outer active set on the busbar voltages (block where
``V_bus > E``, unblock where ``V_bus < E``; one at a time once a pattern repeats): the
*outer-pass* algorithm, the numpy reference. The compiled path (numba, ``backend="auto"``)
solves a snapshot in one kernel call instead (``MeshNetwork.solve``,
``power._mesh_kernel.compiled_snapshot``): the diodes are elements of the kernel's active set
over an all-conducting base, the Newton steps solved by Woodbury over the static network's
sparse admittance matrix (``_woodbury_step``, its fill pattern fixed per network by
``elimination_plan``), optionally warm-started from the last tick's snapshot; it falls back
to the outer-pass algorithm where that does not settle or leaves an island floating.

Every snapshot carries its own checks (:meth:`MeshSnapshot.residuals`): KCL at every node
of the full (unreduced) network and the power balance (Tellegen), with the line loss summed
over every resistor independently of the balance.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property

import networkx as nx
import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from netsim.foundation.errors import ConvergenceError
from power.network import _next_conducting
from power.results import SnapshotPowers

NODE_SPREAD_M = 1e-3    # [m] see MeshNetwork.solve (two clamped trains at one node)

try:  # the compiled Newton (same algorithm); numpy is the fallback and the reference
    if os.environ.get("NETSIM_NO_NUMBA"):
        raise ImportError("disabled by NETSIM_NO_NUMBA")
    from power._mesh_kernel import (compiled_snapshot, first_bad_input, mesh_newton, pack,
                                    point_weights)
except ImportError:  # pragma: no cover - depends on the environment
    compiled_snapshot = first_bad_input = mesh_newton = pack = point_weights = None

# mesh_newton's Woodbury arguments when its steps are dense (the outer-pass algorithm)
_NO_BLOCKS = (np.zeros(0, np.int64), np.zeros(1, np.int64), np.zeros((0, 1), np.int64),
              np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 1)), np.zeros((0, 0)),
              np.zeros(1, np.int64), np.zeros(0, np.int64))
V_FLOOR = 1.0          # [V] voltages kept above this inside the iteration (p/V)
MERGE_M = 1e-3         # [m] points closer than this on one chain are one electrical node


@dataclass(frozen=True)
class Rectifier:
    """A substation at a node. ``e_v`` [V] no-load voltage, ``r_s_ohm`` [Ohm] regulation
    slope, ``r_loss_ohm`` [Ohm] its dissipating part, ``r_feed_ohm`` [Ohm] feeder cable."""

    name: str
    node: str
    e_v: float
    r_s_ohm: float
    r_loss_ohm: float
    r_feed_ohm: float = 0.0
    reversible: bool = False


@dataclass(frozen=True)
class Limits:
    """Train voltage limits at the shoe [V] (EN 50163 style, as ``TrainLimitsConfig``)."""

    max_voltage_v: float
    current_limit_start_v: float
    min_voltage_v: float


@dataclass
class _Lane:
    """One chain of a section: the conductor of one track, or a return (per track or common)."""

    section: int
    layer: int             # 0 conductor, 1 return
    tracks: tuple          # the tracks whose trains split it
    r_per_m: float         # [Ohm/m]
    dof_a: int             # static node DOF at the section's start / end
    dof_b: int


@dataclass
class _Pattern:
    """The reduced linear network (1) of one rectifier pattern (per solve)."""

    grounded: np.ndarray    # static DOFs held at 0
    u0: np.ndarray          # static no-load potentials [V] (floating conductors at 0)
    x: np.ndarray           # W Z_S (n x static DOFs) [Ohm]
    v0: np.ndarray          # (n,) no-load terminal voltages [V]
    z: np.ndarray           # (n, n) transfer resistances [Ohm]
    island_comp: np.ndarray  # component ids that float


def elimination_plan(pattern: np.ndarray):
    """A greedy minimum-degree elimination order of a symmetric sparsity pattern (bool,
    ``k x k``) and the fill pattern of its LU in that order: ``(order, fptr, fidx)``, column
    ``c``'s later rows (= row ``c``'s later columns) ``fidx[fptr[c]:fptr[c + 1]]``, positions
    in elimination order. Built once per network (the static network's nodes and every
    block's nodes, see ``power._mesh_kernel._woodbury_step``)."""
    k = pattern.shape[0]
    adj = [set(np.flatnonzero(pattern[r]).tolist()) - {r} for r in range(k)]
    alive = set(range(k))
    order, later = [], []
    while alive:
        v = min(alive, key=lambda r: (len(adj[r]), r))
        nb = adj[v]
        for a in nb:
            adj[a] |= nb
            adj[a].discard(a)
            adj[a].discard(v)
        order.append(v)
        later.append(nb)
        alive.remove(v)
    pos = np.empty(k, dtype=np.int64)
    pos[order] = np.arange(k)
    fptr, fidx = [0], []
    for nb in later:
        fidx += sorted(int(pos[a]) for a in nb)
        fptr.append(len(fidx))
    return (np.array(order, dtype=np.int64), np.array(fptr, dtype=np.int64),
            np.array(fidx, dtype=np.int64))


class MeshNetwork:
    """A DC supply graph ready to be solved.

    ``graph``: a :class:`networkx.Graph`; node attribute ``paralleled`` (bool, default
    True); edge attributes ``name``, ``length_m`` [m], ``tracks``, ``third_rail_ohm_per_km``,
    ``return_ohm_per_km`` [Ohm/km], ``return_cross_bonded`` (bool). Each edge's direction
    (its ``a`` end, offsets measured from there) is the order given in ``edge_order`` (a list
    of ``(a, b)``; default: the graph's own edge order). ``rectifiers``: the substations.
    """

    def __init__(self, graph: nx.Graph, rectifiers: list[Rectifier], limits: Limits, *,
                 edge_order: list[tuple[str, str]] | None = None, name: str = "mesh",
                 tol_v: float = 1e-9, max_iter: int = 100, max_outer: int = 60,
                 backend: str = "auto"):
        if backend not in ("auto", "numba", "numpy"):
            raise ValueError(f"backend must be auto, numba or numpy, got {backend!r}")
        if backend == "numba" and mesh_newton is None:
            raise ValueError("backend 'numba' requested but numba is not available")
        self.backend = "numpy" if backend == "numpy" or mesh_newton is None else "numba"
        self.name = name
        self.graph = graph
        self.limits = limits
        self.v_max, self.v_cl, self.v_min = (limits.max_voltage_v, limits.current_limit_start_v,
                                             limits.min_voltage_v)
        self.tol_v = float(tol_v)
        self.max_iter = int(max_iter)
        self.max_outer = int(max_outer)
        edges = edge_order if edge_order is not None else list(graph.edges())
        self.section_names: list[str] = []
        self.section_ends: list[tuple[str, str]] = []
        self.section_length_m = np.zeros(len(edges))
        self.section_tracks = np.zeros(len(edges), dtype=np.int64)
        self._sec_index: dict[str, int] = {}
        for k, (a, b) in enumerate(edges):
            d = graph.edges[a, b]
            nm = str(d.get("name", f"{a}-{b}"))
            if nm in self._sec_index:
                raise ValueError(f"section name {nm!r} is used twice")
            self._sec_index[nm] = k
            self.section_names.append(nm)
            self.section_ends.append((a, b))
            self.section_length_m[k] = float(d["length_m"])
            self.section_tracks[k] = int(d.get("tracks", 1))
            if not self.section_length_m[k] > 0:
                raise ValueError(f"section {nm!r}: length_m must be > 0")
        # static DOFs of the nodes
        self.node_names = list(graph.nodes())
        dof = 0
        self._node_p: dict[str, dict[int, int]] = {}
        self._node_r: dict[str, dict[int, int] | int] = {}
        dof_layer, dof_node = [], []
        for nd in self.node_names:
            par = bool(graph.nodes[nd].get("paralleled", True))
            inc = [self._sec_index[str(graph.edges[e].get("name", f"{e[0]}-{e[1]}"))]
                   for e in graph.edges(nd)]
            ntr = max([int(self.section_tracks[s]) for s in inc], default=1)
            bonded = any(graph.edges[self.section_ends[s]].get("return_cross_bonded", False)
                         for s in inc)
            if par:
                self._node_p[nd] = {t: dof for t in range(ntr)} | {-1: dof}
                self._node_r[nd] = {t: dof + 1 for t in range(ntr)} | {-1: dof + 1}
                dof_layer += [0, 1]
                dof_node += [nd, nd]
                dof += 2
            else:
                self._node_p[nd] = {t: dof + t for t in range(ntr)}
                dof_layer += [0] * ntr
                dof_node += [nd] * ntr
                dof += ntr
                if bonded:
                    self._node_r[nd] = {t: dof for t in range(ntr)} | {-1: dof}
                    dof_layer += [1]
                    dof_node += [nd]
                    dof += 1
                else:
                    self._node_r[nd] = {t: dof + t for t in range(ntr)}
                    dof_layer += [1] * ntr
                    dof_node += [nd] * ntr
                    dof += ntr
        self.n_static = dof
        self._dof_layer = np.array(dof_layer, dtype=np.int64)
        # components (islands of the graph)
        comp_of_node = {}
        for c, nodes in enumerate(nx.connected_components(graph)):
            for nd in nodes:
                comp_of_node[nd] = c
        self.n_components = max(comp_of_node.values(), default=-1) + 1
        self._dof_comp = np.array([comp_of_node[nd] for nd in dof_node], dtype=np.int64)
        self.section_component = np.array([comp_of_node[a] for a, _ in self.section_ends],
                                          dtype=np.int64)
        # lanes
        self.lanes: list[_Lane] = []
        for k, (a, b) in enumerate(self.section_ends):
            d = graph.edges[a, b]
            ntr = int(self.section_tracks[k])
            r3 = float(d["third_rail_ohm_per_km"]) / 1000.0
            rr = float(d["return_ohm_per_km"]) / 1000.0
            bonded = bool(d.get("return_cross_bonded", False)) and ntr > 1
            for t in range(ntr):
                self.lanes.append(_Lane(k, 0, (t,), r3, self._node_p[a][t], self._node_p[b][t]))
            if bonded:
                self.lanes.append(_Lane(k, 1, tuple(range(ntr)), rr / ntr,
                                        self._node_r[a][-1], self._node_r[b][-1]))
            else:
                for t in range(ntr):
                    ra, rb = self._node_r[a], self._node_r[b]
                    self.lanes.append(_Lane(k, 1, (t,), rr, ra[t] if t in ra else ra[-1],
                                            rb[t] if t in rb else rb[-1]))
        self._lanes_of: dict[tuple[int, int, int], int] = {}
        for li, ln in enumerate(self.lanes):
            for t in ln.tracks:
                self._lanes_of[(ln.section, ln.layer, t)] = li
        # rectifiers
        self.rectifiers = list(rectifiers)
        self.sub_names = [r.name for r in rectifiers]
        for r in rectifiers:
            if r.node not in self._node_p:
                raise ValueError(f"substation {r.name!r}: node {r.node!r} is not in the graph")
            if not graph.nodes[r.node].get("paralleled", True):
                raise ValueError(f"substation {r.name!r}: node {r.node!r} must be a paralleled "
                                 "busbar (its feeder ties every track there)")
            if not r.e_v < self.v_max:
                raise ValueError(f"substation {r.name!r}: no-load voltage {r.e_v} V must be "
                                 f"below max_voltage_v {self.v_max} V")
        self.sub_e = np.array([r.e_v for r in rectifiers], float)
        self.sub_r = np.array([r.r_s_ohm for r in rectifiers], float)
        self.sub_r_loss = np.array([r.r_loss_ohm for r in rectifiers], float)
        self.sub_r_feed = np.array([r.r_feed_ohm for r in rectifiers], float)
        self.sub_reversible = np.array([r.reversible for r in rectifiers], bool)
        self.sub_g = 1.0 / (self.sub_r + self.sub_r_feed)
        self.sub_p = np.array([self._node_p[r.node][-1] for r in rectifiers], dtype=np.int64)
        self.sub_rn = np.array([self._node_r[r.node][-1] for r in rectifiers], dtype=np.int64)
        self.sub_comp = self._dof_comp[self.sub_p] if rectifiers else np.zeros(0, np.int64)
        self.fed_component = np.zeros(self.n_components, bool)
        self.fed_component[self.sub_comp] = True
        # a ground (return DOF) and a conductor reference DOF per component
        self._ground = np.full(self.n_components, -1, dtype=np.int64)
        self._pref = np.full(self.n_components, -1, dtype=np.int64)
        for d in range(self.n_static):
            c = self._dof_comp[d]
            if self._dof_layer[d] == 1 and self._ground[c] < 0:
                self._ground[c] = d
            if self._dof_layer[d] == 0 and self._pref[c] < 0:
                self._pref[c] = d
        # the static network: each lane a conductance between its end DOFs
        self.lane_a = np.array([ln.dof_a for ln in self.lanes], dtype=np.int64)
        self.lane_b = np.array([ln.dof_b for ln in self.lanes], dtype=np.int64)
        self.lane_r = np.array([ln.r_per_m for ln in self.lanes], float)
        self.lane_len = self.section_length_m[[ln.section for ln in self.lanes]]
        ns, gl = self.n_static, 1.0 / (self.lane_r * self.lane_len)
        y = np.zeros((ns, ns))
        np.add.at(y, (self.lane_a, self.lane_a), gl)
        np.add.at(y, (self.lane_b, self.lane_b), gl)
        np.add.at(y, (self.lane_a, self.lane_b), -gl)
        np.add.at(y, (self.lane_b, self.lane_a), -gl)
        self._y_static = y
        mt = int(self.section_tracks.max()) if len(edges) else 1
        self._lane_of = np.full((len(edges), 2, mt), -1, dtype=np.int64)
        for (s, layer, t), li in self._lanes_of.items():
            self._lane_of[s, layer, t] = li
        self._static_cache: dict[bytes, tuple] = {}
        self._fills: dict = {}
        # the compiled path's base: every rectifier conducting, the diodes as elements at their
        # busbars (A: their busbars' conductor-minus-return rows); the Newton steps by
        # Woodbury over the static network's admittance matrix, in a fill-reducing order
        self._fast = None
        self._cold = (np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.bool_))
        if self.backend == "numba" and rectifiers:
            zs, u0s, _, grounded = self.static_pattern(np.ones(len(rectifiers), bool))
            dio = np.flatnonzero(~self.sub_reversible)
            a = np.zeros((dio.size, ns))
            a[np.arange(dio.size), self.sub_p[dio]] += 1.0
            a[np.arange(dio.size), self.sub_rn[dio]] -= 1.0
            zat = np.ascontiguousarray(zs @ a.T)
            yb = self._y_static.copy()
            np.add.at(yb, (self.sub_p, self.sub_p), self.sub_g)
            np.add.at(yb, (self.sub_rn, self.sub_rn), self.sub_g)
            np.add.at(yb, (self.sub_p, self.sub_rn), -self.sub_g)
            np.add.at(yb, (self.sub_rn, self.sub_p), -self.sub_g)
            pattern = yb != 0.0
            for li, ln in enumerate(self.lanes):     # a block's coupling of its static nodes
                if ln.layer != 1:
                    continue
                ds = [ln.dof_a, ln.dof_b]
                for t in ln.tracks:
                    lp = self._lane_of[ln.section, 0, t]
                    ds += [self.lane_a[lp], self.lane_b[lp]]
                pattern[np.ix_(ds, ds)] = True
            keep = np.ones(ns, bool)
            keep[grounded] = False
            kk = np.flatnonzero(keep)
            order, fptr, fidx = elimination_plan(pattern[np.ix_(kk, kk)])
            dofpos = np.full(ns, -1, dtype=np.int64)
            dofpos[kk[order]] = np.arange(kk.size)
            yp = np.ascontiguousarray(yb[np.ix_(kk[order], kk[order])])
            ipk = pack([self.section_tracks, self.section_component, self.fed_component,
                        self.lane_a, self.lane_b, dio, self.sub_p, self.sub_rn, self.sub_comp,
                        dofpos, fptr, fidx, 2 + 2 * mt, self.max_iter], np.int64)
            fpk = pack([self.section_length_m, self.lane_r, self.lane_len, u0s, a @ u0s,
                        self.sub_g, self.sub_e, self.v_max, self.v_cl, self.tol_v], float)
            self._fast = (ipk, fpk, self._lane_of, zs, zat, np.ascontiguousarray(a @ zat), yp)

    def static_pattern(self, conducting: np.ndarray):
        """``(Z_S [Ohm], u0_S [V], floating components, grounded DOFs)`` of the static
        network (nodes only) for a rectifier conduction pattern (cached). Grounded DOFs (one
        return per component, and the conductor of a component with no conducting rectifier)
        have zero rows and columns in ``Z_S``."""
        key = conducting.tobytes()
        hit = self._static_cache.get(key)
        if hit is not None:
            return hit
        ns = self.n_static
        g = np.where(conducting, self.sub_g, 0.0)
        y = self._y_static.copy()
        sp_, sr = self.sub_p, self.sub_rn
        np.add.at(y, (sp_, sp_), g)
        np.add.at(y, (sr, sr), g)
        np.add.at(y, (sp_, sr), -g)
        np.add.at(y, (sr, sp_), -g)
        jv = np.zeros(ns)
        np.add.at(jv, sp_, g * self.sub_e)
        np.add.at(jv, sr, -g * self.sub_e)
        comp_on = np.zeros(self.n_components, bool)
        comp_on[self.sub_comp[conducting]] = True
        floating = np.flatnonzero(self.fed_component & ~comp_on)
        grounded = [int(d) for d in self._ground if d >= 0]
        grounded += [int(self._pref[c]) for c in range(self.n_components)
                     if not comp_on[c] and self._pref[c] >= 0]
        keep = np.ones(ns, bool)
        keep[grounded] = False
        zs = np.zeros((ns, ns))
        kk = np.flatnonzero(keep)
        zs[np.ix_(kk, kk)] = np.linalg.inv(y[np.ix_(kk, kk)])
        zs = 0.5 * (zs + zs.T)
        out = (zs, zs @ jv, floating, np.array(grounded, dtype=np.int64))
        if len(self._static_cache) < 4096:
            self._static_cache[key] = out
        return out

    def _fill(self, n: int, value: float) -> np.ndarray:
        """A read-only array of n times ``value`` (cached: the tick loop asks every tick)."""
        key = (n, value)
        a = self._fills.get(key)
        if a is None:
            a = self._fills[key] = np.full(n, value)
            a.flags.writeable = False
        return a

    # ------------------------------------------------------------------ geometry
    def section_index(self, name: str) -> int:
        try:
            return self._sec_index[name]
        except KeyError:
            raise ValueError(f"no section {name!r} (sections: {', '.join(self.section_names)})") \
                from None

    def _assemble(self, section, track, offset):
        """Full-network arrays of one train placement: resistor list and train terminals."""
        n = section.shape[0]
        dof = self.n_static
        ra, rb, rg = [], [], []            # resistor ends (DOF) and conductance [S]
        term = np.zeros((2, n), dtype=np.int64)
        dof_layer = list(self._dof_layer)
        dof_comp = list(self._dof_comp)
        by_lane: dict[int, list[int]] = {}
        for k in range(n):
            for layer in (0, 1):
                li = self._lanes_of[(int(section[k]), layer, int(track[k]))]
                by_lane.setdefault(li, []).append(k)
        for li, ln in enumerate(self.lanes):
            length = self.section_length_m[ln.section]
            ks = sorted(by_lane.get(li, ()), key=lambda k: offset[k])
            chain = [(0.0, ln.dof_a)]           # (position [m], DOF) along the lane
            for k in ks:
                x = float(offset[k])
                if x < MERGE_M:
                    here = ln.dof_a
                elif length - x < MERGE_M:
                    here = ln.dof_b
                elif x - chain[-1][0] < MERGE_M:
                    here = chain[-1][1]
                else:
                    here = dof
                    dof += 1
                    dof_layer.append(ln.layer)
                    dof_comp.append(self.section_component[ln.section])
                    chain.append((x, here))
                term[ln.layer, k] = here
            chain.append((length, ln.dof_b))
            for (xa, da), (xb, db) in zip(chain, chain[1:]):
                ra.append(da)
                rb.append(db)
                rg.append(1.0 / (ln.r_per_m * max(xb - xa, MERGE_M)))
        return (dof, np.array(ra, np.int64), np.array(rb, np.int64), np.array(rg, float), term,
                np.array(dof_layer, np.int64), np.array(dof_comp, np.int64))

    # ------------------------------------------------------------------ solve
    def solve(self, section, track, offset_m, power_w, rating_w=None, max_current_a=None,
              cutout_v=None, warm: "MeshSnapshot | None" = None) -> "MeshSnapshot":
        """Solve one snapshot (:meth:`_solve_snapshot`). Two braking trains clamped at V_max at
        one electrical node (both tracks at a busbar, where a day's trains arrive in the same
        tick) share the clamp indeterminately: the Jacobian is singular. Such a snapshot is
        solved again with the trains within 1 mm of a node moved 1 mm (+ 0.1 mm per train)
        into their sections, a regularisation of ~1e-8 Ohm of rail (the chain solver's is a
        1 uOhm clamp droop)."""
        try:
            return self._solve_snapshot(section, track, offset_m, power_w, rating_w,
                                        max_current_a, cutout_v, warm)
        except ConvergenceError as e:
            if "singular" not in str(e):
                raise
            off = self._spread_from_nodes(section, offset_m)
            if off is None:
                raise
            return self._solve_snapshot(section, track, off, power_w, rating_w, max_current_a,
                                        cutout_v, None)

    def _spread_from_nodes(self, section, offset_m) -> np.ndarray | None:
        """Offsets with every train within NODE_SPREAD_M of a section end moved NODE_SPREAD_M
        (+ a tenth of it per such train, so no two meet) into its section; None if none is."""
        sec = np.asarray(section, np.int64)
        off = np.array(offset_m, dtype=float)
        if not off.size or sec.min() < 0 or sec.max() >= len(self.section_names):
            return None
        length = self.section_length_m[sec]
        at_start = off <= NODE_SPREAD_M
        at_end = ~at_start & (off >= length - NODE_SPREAD_M)
        near = np.flatnonzero(at_start | at_end)
        if not near.size:
            return None
        shift = NODE_SPREAD_M * (1.0 + 0.1 * np.arange(1, near.size + 1))
        shift = np.minimum(shift, 0.25 * length[near])
        off[near] = np.where(at_start[near], shift, length[near] - shift)
        return off

    def _solve_snapshot(self, section, track, offset_m, power_w, rating_w=None,
                        max_current_a=None, cutout_v=None,
                        warm: "MeshSnapshot | None" = None) -> "MeshSnapshot":
        """Solve one snapshot.

        ``section`` (n,) section index (see :meth:`section_index`), ``track`` (n,) track of the
        section, ``offset_m`` (n,) [m] from the section's first end, ``power_w`` (n,) [W] at
        the shoe (+ traction, - regeneration offered), ``rating_w`` (n,) [W] the traction
        rating (None: the request), ``max_current_a`` (n,) [A] line-current limits (None:
        none), ``cutout_v`` (n,) [V] low-voltage cutouts (None/nan: ``min_voltage_v``).
        Semantics as :meth:`power.network.Network.solve`.

        ``warm``: a previous snapshot of this network with the same trains in the same order
        (the last tick's): the compiled Newton starts from its voltages, clamps and
        rectifier states instead of the no-load voltages with every rectifier conducting
        (fewer iterations, the same solution to ``tol_v``; a warm start that does not settle
        is followed by the cold one). Ignored where it does not fit (another network, other
        trains, a snapshot of the outer-pass algorithm) and by the numpy backend.
        """
        # copies: the snapshot keeps them, and the caller may reuse its arrays
        section = np.array(section, dtype=np.int64)
        track = np.array(track, dtype=np.int64)
        off = np.array(offset_m, dtype=float)
        p = np.array(power_w, dtype=float)
        n = p.shape[0]
        if not (section.shape == track.shape == off.shape == p.shape and p.ndim == 1):
            raise ValueError("section, track, offset_m and power_w must be 1-D of one length")
        rate = p if rating_w is None else np.maximum(np.asarray(rating_w, float), p)
        if max_current_a is None:
            imax = self._fill(n, np.inf)
        else:
            imax = np.asarray(max_current_a, float)
            if n and not (imax > 0).all():
                raise ValueError("max_current_a must be > 0")
        if cutout_v is None:
            vcut = self._fill(n, self.v_min)
        else:
            vcut = np.asarray(cutout_v, float)
            vcut = np.where(np.isnan(vcut), self.v_min, vcut)
            if n and not ((vcut >= 0).all() and (vcut < self.v_cl).all()):
                raise ValueError("cutout_v must be in [0, current_limit_start_v)")
        if self._fast is not None:
            # the compiled path: one kernel call (positions checked there) filling views of
            # three buffers
            nst, nsub = self.n_static, len(self.rectifiers)
            out_f = np.empty(2 * n + nst + 2 * nsub)
            out_i = np.empty(n, np.int64)
            out_b = np.empty(nsub + n, np.bool_)
            wb = warm._buffers if (warm is not None and warm.solve.net is self
                                   and warm.solve.n == n) else None
            status, its = compiled_snapshot(section, track, off, p, rate, imax, vcut, out_f,
                                            out_i, out_b, *(wb or self._cold), *self._fast)
            if status == 5:
                self._bad_input(its, section, track, off, p)
            o = 2 * n + nst
            if status == 0:
                sol = _Solve(self, section, track, off, p, rate, imax, vcut,
                             live=out_b[nsub:])
                return MeshSnapshot(sol, out_f[:n], out_f[n:2 * n], out_i, out_f[2 * n:o],
                                    out_f[o:o + nsub], out_f[o + nsub:], out_b[:nsub], its, {},
                                    None, (out_f, out_i, out_b))
            # it did not settle, or left an island floating: the outer-pass algorithm (the
            # numpy reference's, with its island unknown and start)
            return _Solve(self, section, track, off, p, rate, imax, vcut)._run_outer()
        ns = len(self.section_names)
        if first_bad_input is not None:
            kb = first_bad_input(section, track, off, p, self.section_tracks, self.section_length_m)
            bad_k = [] if kb < 0 else [kb]
        else:
            sc = np.clip(section, 0, max(ns - 1, 0))
            bad = ((section < 0) | (section >= ns) | (track < 0)
                   | (track >= self.section_tracks[sc]) | ~(off >= 0.0)
                   | ~(off <= self.section_length_m[sc]) | ~np.isfinite(p))
            bad_k = np.flatnonzero(bad)[:1]
        for k in bad_k:
            self._bad_input(int(k), section, track, off, p)
        return _Solve(self, section, track, off, p, rate, imax, vcut).run()

    def _bad_input(self, k: int, section, track, off, p):
        """Raise the ValueError naming train ``k``'s impossible position or power."""
        ns = len(self.section_names)
        s = int(section[k])
        if not 0 <= s < ns:
            raise ValueError(f"train {k}: section {s} is not in 0..{ns - 1}")
        if not 0 <= track[k] < self.section_tracks[s]:
            raise ValueError(f"train {k}: track {track[k]} is not on section "
                             f"{self.section_names[s]!r} ({self.section_tracks[s]} tracks)")
        if not 0.0 <= off[k] <= self.section_length_m[s]:
            raise ValueError(f"train {k}: offset_m {off[k]} is outside section "
                             f"{self.section_names[s]!r} [0, {self.section_length_m[s]}]")
        raise ValueError(f"train {k}: power_w {p[k]} is not finite")


class _Solve:
    """One snapshot's solve (the assembled network, the active sets, the Newton iteration)."""

    def __init__(self, net: MeshNetwork, section, track, off, p, rate, imax, vcut, live=None):
        self.net = net
        self.section, self.track, self.off, self.p = section, track, off, p
        self.rate, self.imax, self.vcut = rate, imax, vcut
        n = p.shape[0]
        self.n = n
        ns = net.n_static
        # W: a train's terminal voltage from the static potentials (linear interpolation along
        # its conductor lane, minus along its return lane); Z_loc: the lanes' own Green's
        # function r u_min (L - u_max) / L between trains on one lane (both lanes add)
        self._patterns: dict[bytes, _Pattern] = {}
        if live is not None:             # solved by compiled_snapshot
            self.live = live
            return
        if net.backend == "numba":
            # sparse W (four static DOFs per train); the dense one only if the outer-pass
            # algorithm runs (see the w property)
            self.wi, self.wv, self.zloc = point_weights(
                net._lane_of[section, 0, track], net._lane_of[section, 1, track], off,
                net.lane_a, net.lane_b, net.lane_r, net.lane_len)
            return
        w = np.zeros((n, ns))
        zloc = np.zeros((n, n))
        rows = np.arange(n)
        for layer, sign in ((0, 1.0), (1, -1.0)):
            li = net._lane_of[section, layer, track] if n else np.zeros(0, np.int64)
            length = net.lane_len[li]
            fb = off / length
            w[rows, net.lane_a[li]] += sign * (1.0 - fb)     # (a lane's two ends differ)
            w[rows, net.lane_b[li]] += sign * fb
            umin = np.minimum(off[:, None], off[None, :])
            umax = np.maximum(off[:, None], off[None, :])
            same = li[:, None] == li[None, :]
            zloc += np.where(same, net.lane_r[li][:, None] * umin * (1.0 - umax / length[:, None]),
                             0.0)
        self._w = w
        self.zloc = zloc
        self._patterns: dict[bytes, _Pattern] = {}

    @cached_property
    def comp_train(self) -> np.ndarray:
        """The component (island) of every train."""
        return self.net.section_component[self.section] if self.n else np.zeros(0, np.int64)

    @cached_property
    def live(self) -> np.ndarray:
        """Trains in a component with a substation."""
        return self.net.fed_component[self.comp_train] if self.n else np.zeros(0, bool)

    @property
    def w(self) -> np.ndarray:
        """Dense ``W`` (n x static DOFs)."""
        if getattr(self, "_w", None) is None:
            w = np.zeros((self.n, self.net.n_static))
            np.add.at(w, (np.repeat(np.arange(self.n), 4), self.wi.ravel()), self.wv.ravel())
            self._w = w
        return self._w

    def pattern(self, conducting: np.ndarray) -> _Pattern:
        key = conducting.tobytes()
        hit = self._patterns.get(key)
        if hit is not None:
            return hit
        zs, u0s, floating, grounded = self.net.static_pattern(conducting)
        wz = self.w @ zs
        z = wz @ self.w.T + self.zloc
        z = 0.5 * (z + z.T)
        pat = _Pattern(grounded, u0s, wz, self.w @ u0s, z, floating)
        self._patterns[key] = pat
        return pat

    # -------------------------------------------------------------- element laws
    def laws(self, v):
        """Traction currents and derivatives at terminal voltages ``v`` [V]."""
        vs = np.maximum(v, V_FLOOR)
        inv_dv = 1.0 / (self.net.v_cl - self.vcut)
        frac = (v - self.vcut) * inv_dv
        inband = (frac > 0) & (frac < 1)
        frac = np.clip(frac, 0.0, 1.0)
        cap = self.rate * frac
        pw = np.minimum(self.p, cap)
        dp = np.where(inband & (cap < self.p), self.rate * inv_dv, 0.0)
        pi = self.imax * vs
        ilim = pi < pw
        pw = np.where(ilim, pi, pw)
        dp = np.where(ilim, np.where(v > V_FLOOR, self.imax, 0.0), dp)
        return pw / vs, (dp - pw / vs) / vs

    def run(self) -> "MeshSnapshot":
        """The outer-pass algorithm (the compiled path is ``MeshNetwork.solve``'s one call)."""
        return self._run_outer()

    def _run_outer(self) -> "MeshSnapshot":
        net, n = self.net, self.n
        regen = self.p < 0
        # states of regenerating trains: 0 inject P/V, 1 clamped at V_max, 2 idle (p = 0)
        st = np.zeros(n, dtype=np.int64)
        conducting = np.ones(len(net.rectifiers), bool)
        seen: set[bytes] = set()
        single = False
        total_it = 0
        x_prev = i_prev = None
        floating: set[int] = set()
        for outer in range(net.max_outer):
            pat = self.pattern(conducting)
            now = {int(c) for c in pat.island_comp}
            v, i, vref, its, st = self.newton(pat, st, regen, x_prev, i_prev, now - floating)
            floating = now
            total_it += its
            x_prev, i_prev = v, i
            u = self.potentials(pat, i, vref)
            vbus = u[net.sub_p] - u[net.sub_rn]
            block = conducting & ~net.sub_reversible & (vbus > net.sub_e + net.tol_v)
            unblock = ~conducting & (vbus < net.sub_e - net.tol_v) & \
                net.fed_component[net.sub_comp]
            if not (block.any() or unblock.any()):
                break
            conducting, single = _next_conducting(conducting, block, unblock, seen, single)
        else:
            raise ConvergenceError(f"mesh power flow: rectifier states not settled in "
                                   f"{net.max_outer} passes ({total_it} iterations)")
        isub = np.where(conducting, net.sub_g * (net.sub_e - vbus), 0.0)
        return MeshSnapshot(self, v, i, st, u, vbus, isub, conducting, total_it, vref, pat)

    def potentials(self, pat: _Pattern, i, vref):
        """Static node potentials [V] for train currents ``i`` (floating conductors + V_ref)."""
        net = self.net
        u = pat.u0 - pat.x.T @ i if self.n else pat.u0.copy()
        for c, vr in vref.items():
            u = u + np.where((net._dof_comp == c) & (net._dof_layer == 0), vr, 0.0)
        return u

    def newton(self, pat: _Pattern, st, regen, x_start, i_start=None, fresh=()):
        """Solve (1) with the element laws; returns ``(V, I, {comp: V_ref}, iterations, st)``.

        ``fresh``: components that have just begun to float (every rectifier blocked). Their
        iteration starts on the branch the physics takes: the surplus that blocked the diodes
        raises the level until the braking trains clamp at V_max (as the chain solver's
        island start); started from the old level, Newton finds the unstable balance where
        line losses eat the surplus, below E, and the diodes flip for ever."""
        net, n = self.net, self.n
        if n == 0:
            return np.zeros(0), np.zeros(0), {}, 0, st
        live = self.live
        islands = [int(c) for c in pat.island_comp if (self.comp_train == c).any()]
        ni = len(islands)
        z, v0 = pat.z, pat.v0
        vmax = net.v_max
        # unknowns: V of free trains, I of clamped ones, then V_ref per island
        v = np.where(live, v0 if x_start is None else x_start, 0.0)
        if x_start is None:
            v = np.where(live, np.maximum(v0, V_FLOOR), 0.0)
            for c in islands:
                v[self.comp_train == c] = max(float(net.sub_e.max()), V_FLOOR)
        i_cl = np.zeros(n) if i_start is None else np.where(regen & (st == 1), i_start, 0.0)
        st = st.copy()
        for c in islands:
            if c in fresh:
                m = self.comp_train == c
                st = np.where(m & regen, 1, st)
                i_cl = np.where(m & regen, 0.5 * self.p / vmax, i_cl)
                v = np.where(m, vmax, v)
        vref = np.array([float(np.mean(v[self.comp_train == c])) for c in islands])
        if net.backend == "numba":
            icomp = np.full(n, -1, dtype=np.int64)
            for k, c in enumerate(islands):
                icomp[self.comp_train == c] = k
            status, vlin, ii, vref, it, st = mesh_newton(
                z, v0, self.p, self.rate, self.imax, self.vcut, regen, live, icomp, ni,
                st.astype(np.int64), v.astype(float), i_cl, vref, vmax, net.v_cl, net.tol_v,
                net.max_iter, np.zeros(n, np.bool_), np.zeros(n), np.zeros(n), n, self.zloc,
                *_NO_BLOCKS)
            if status:
                raise ConvergenceError({
                    1: f"mesh power flow did not converge in {it} iterations",
                    2: "mesh power flow: singular Jacobian (an element with no path to a source)",
                    3: "mesh power flow: the regenerating trains' clamps kept changing"}[status])
            return vlin, ii, {c: float(vref[k]) for k, c in enumerate(islands)}, it, st
        cmask = [self.comp_train == c for c in islands]
        it = 0
        changes = 0
        history: list[bytes] = []
        while True:
            for _ in range(net.max_iter):
                clamped = regen & (st == 1)
                vv = np.where(clamped, vmax, v)
                ii, di = self._currents(vv, st, regen, i_cl, clamped, live)
                off = np.zeros(n)
                for k, c in enumerate(islands):
                    off[cmask[k]] = vref[k]
                res = np.where(live, vv - v0 - off + z @ ii, 0.0)
                kcl = np.array([ii[m].sum() for m in cmask])
                rn = max(float(np.abs(res).max()), float(np.abs(kcl).max()) if ni else 0.0)
                if rn <= net.tol_v:
                    break
                it += 1
                # Jacobian: d res / d x (x = V free, I clamped), d res / d vref
                jac = np.zeros((n + ni, n + ni))
                jac[:n, :n] = z * np.where(clamped, 1.0, di)[None, :]
                jac[np.arange(n), np.arange(n)] += np.where(clamped, 0.0, 1.0)
                dead = np.flatnonzero(~live)
                jac[dead, :] = 0.0
                jac[dead, dead] = 1.0
                for k in range(ni):
                    jac[:n, n + k] = -cmask[k].astype(float)
                    jac[n + k, :n] = np.where(clamped, 1.0, di) * cmask[k]
                rhs = np.concatenate([res, kcl])
                try:
                    dx = np.linalg.solve(jac, rhs)
                except np.linalg.LinAlgError:
                    raise ConvergenceError("mesh power flow: singular Jacobian (an element with "
                                           "no path to a source)") from None
                m0 = rn
                step = 1.0
                for _ in range(30):
                    vt = np.where(clamped, v, np.maximum(v - step * dx[:n], V_FLOOR))
                    it_cl = np.where(clamped, i_cl - step * dx[:n], i_cl)
                    vrt = vref - step * dx[n:]
                    vvt = np.where(clamped, vmax, vt)
                    iit, _ = self._currents(vvt, st, regen, it_cl, clamped, live)
                    offt = np.zeros(n)
                    for k in range(ni):
                        offt[cmask[k]] = vrt[k]
                    rt = np.where(live, vvt - v0 - offt + z @ iit, 0.0)
                    kt = np.array([iit[m].sum() for m in cmask])
                    mt = max(float(np.abs(rt).max()), float(np.abs(kt).max()) if ni else 0.0)
                    if mt < m0:
                        break
                    step *= 0.5
                v, i_cl, vref = vt, it_cl, vrt
            else:
                raise ConvergenceError(f"mesh power flow did not converge in {it} iterations "
                                       f"(residual {rn:.3e} V > {net.tol_v:.1e} V)")
            # active set of the regenerating trains
            tol_i = 1e-9
            vv = np.where(clamped, vmax, v)
            up0 = regen & (st == 0) & (vv > vmax + net.tol_v)
            cl_over = regen & (st == 1) & (i_cl < self.p / vmax - tol_i)
            cl_draw = regen & (st == 1) & (i_cl > tol_i)
            idle_low = regen & (st == 2) & (vv < vmax - net.tol_v)
            if not (up0.any() or cl_over.any() or cl_draw.any() or idle_low.any()):
                break
            key = st.tobytes()
            history.append(key)
            changes += 1
            if changes > 4 * n + 20:
                raise ConvergenceError("mesh power flow: the regenerating trains' clamps kept "
                                       "changing")
            moves = [up0, cl_over, cl_draw, idle_low]
            if history.count(key) > 1:          # cycling: one element at a time
                k = int(np.flatnonzero(up0 | cl_over | cl_draw | idle_low)[0])
                moves = [m & (np.arange(n) == k) for m in moves]
            up0, cl_over, cl_draw, idle_low = moves
            i_now = ii
            st = np.where(up0, 1, st)
            i_cl = np.where(up0, i_now, i_cl)
            st = np.where(cl_over, 0, st)
            v = np.where(cl_over | cl_draw, vmax, v)
            st = np.where(cl_draw, 2, st)
            st = np.where(idle_low, 1, st)
            i_cl = np.where(idle_low, 0.0, i_cl)
        vv = np.where(regen & (st == 1), vmax, v)
        ii, _ = self._currents(vv, st, regen, i_cl, regen & (st == 1), live)
        # exact linear map for the final currents
        off = np.zeros(n)
        for k in range(ni):
            off[cmask[k]] = vref[k]
        vlin = np.where(live, v0 + off - z @ ii, 0.0)
        return vlin, ii, {c: float(vref[k]) for k, c in enumerate(islands)}, it, st

    def _currents(self, v, st, regen, i_cl, clamped, live):
        it, dt = self.laws(v)
        vs = np.maximum(v, V_FLOOR)
        ir = np.where(st == 0, self.p / vs, 0.0)
        dr = np.where(st == 0, -self.p / (vs * vs), 0.0)
        i = np.where(regen, np.where(clamped, i_cl, ir), it)
        d = np.where(regen, np.where(clamped, 1.0, dr), dt)
        return np.where(live, i, 0.0), np.where(live, d, 0.0)


@dataclass
class MeshSnapshot(SnapshotPowers):
    """One solved snapshot of a :class:`MeshNetwork` (powers in W, signs as
    :mod:`power.results`: ``granted_power_w`` + traction delivered, - regeneration accepted)."""

    solve: _Solve
    train_voltage_v: np.ndarray
    train_current_a: np.ndarray
    state: np.ndarray
    node_potential_v: np.ndarray        # static nodes (busbars, section ends) [V]
    bus_voltage_v: np.ndarray           # per substation: conductor - return at its busbar
    substation_current_a: np.ndarray    # supplied into the network
    substation_conducting: np.ndarray
    iterations: int
    island_reference_v: dict            # floating component -> its conductor's V_ref [V]
    _pattern: object                    # the outer-pass reduction (None: compiled path)
    _buffers: tuple | None = None       # the compiled path's output buffers (a warm start)

    @property
    def net(self) -> MeshNetwork:
        return self.solve.net

    @property
    def requested_w(self) -> np.ndarray:
        return self.solve.p

    @property
    def granted_power_w(self) -> np.ndarray:
        return self.train_voltage_v * self.train_current_a

    @property
    def regen_clamped(self) -> np.ndarray:
        return (self.requested_w < 0) & (self.state == 1)

    @property
    def train_component(self) -> np.ndarray:
        """The island (connected component of the graph) of every train."""
        return self.solve.comp_train

    @property
    def substation_voltage_v(self) -> np.ndarray:
        """Busbar voltage at each substation [V] (substation_power_w and the losses:
        :class:`power.results.SnapshotPowers`)."""
        return self.bus_voltage_v

    @property
    def line_loss_w(self) -> float:
        """Loss in the conductor and return rails [W] (Tellegen: what the busbars deliver less
        what the trains take; :meth:`residuals` sums R I^2 over every resistor instead)."""
        return float((self.bus_voltage_v * self.substation_current_a).sum()
                     - (self.train_voltage_v * self.train_current_a).sum())

    def terms(self) -> dict[str, float]:
        """The scalar ledger terms [W]."""
        g = self.granted_power_w
        req = self.requested_w
        return {
            "substation_w": float(self.substation_power_w.sum()),
            "substation_loss_w": float(self.substation_loss_w.sum()),
            "feeder_loss_w": float(self.feeder_loss_w.sum()),
            "traction_requested_w": float(req[req > 0].sum()),
            "traction_granted_w": float(g[g > 0].sum()),
            "regen_offered_w": float(-req[req < 0].sum()),
            "regen_accepted_w": float(-g[g < 0].sum()),
            "burnt_w": float(self.burnt_w.sum()),
            "curtailed_w": float(self.curtailed_w.sum()),
            "line_loss_w": self.line_loss_w,
        }

    def residuals(self) -> dict[str, float]:
        """Own checks, on the full (unreduced) network assembled independently of the
        reduction (1): the trains' terminal voltages from a sparse nodal solve with the final
        currents [V], the max KCL residual over every node [A], the power balance [W] with the
        line loss summed as R I^2 over every resistor, and regeneration above V_max [V]."""
        s, net = self.solve, self.net
        (nd, ra, rb, rg, term, layer, comp) = net._assemble(s.section, s.track, s.off)
        g = np.where(self.substation_conducting, net.sub_g, 0.0)
        sp_, sr = net.sub_p, net.sub_rn
        rows = np.concatenate([ra, rb, ra, rb, sp_, sr, sp_, sr])
        cols = np.concatenate([ra, rb, rb, ra, sp_, sr, sr, sp_])
        vals = np.concatenate([rg, rg, -rg, -rg, g, g, -g, -g])
        y = sp.csc_matrix((vals, (rows, cols)), shape=(nd, nd))
        rhs = np.zeros(nd)
        np.add.at(rhs, sp_, g * net.sub_e)
        np.add.at(rhs, sr, -g * net.sub_e)
        if s.n:
            np.add.at(rhs, term[0], -self.train_current_a)
            np.add.at(rhs, term[1], self.train_current_a)
        keep = np.ones(nd, bool)
        keep[net.static_pattern(self.substation_conducting)[3]] = False
        u = np.zeros(nd)
        u[keep] = splu(y[keep][:, keep].tocsc()).solve(rhs[keep])
        for c, vr in self.island_reference_v.items():
            u += np.where((comp == c) & (layer == 0), vr, 0.0)
        du = u[ra] - u[rb]
        inj = np.zeros(nd)
        np.add.at(inj, ra, -rg * du)
        np.add.at(inj, rb, rg * du)
        isub = np.where(self.substation_conducting, net.sub_g * (net.sub_e - (u[sp_] - u[sr])),
                        0.0)
        np.add.at(inj, sp_, isub)
        np.add.at(inj, sr, -isub)
        if s.n:
            np.add.at(inj, term[0], -self.train_current_a)
            np.add.at(inj, term[1], self.train_current_a)
        t = self.terms()
        supply = t["substation_w"] + t["regen_accepted_w"]
        demand = (t["traction_granted_w"] + float((rg * du * du).sum()) + t["substation_loss_w"]
                  + t["feeder_loss_w"])
        vterm = u[term[0]] - u[term[1]] if s.n else np.zeros(0)
        # a train injecting above V_max breaks its law; an idle one may sit a little above it
        # where a cross-bonded return is pulled down by braking trains on the other track
        over = np.where(self.granted_power_w < -1e-9, self.train_voltage_v - net.v_max, -np.inf)
        return {"kcl_a": float(np.abs(inj).max()) if inj.size else 0.0,
                # the currents meeting at a node: the scale of its rounding
                "kcl_scale_a": float(np.abs(self.substation_current_a).sum()
                                     + np.abs(self.train_current_a).sum()),
                "balance_w": abs(supply - demand),
                "balance_scale_w": max(supply, 1.0),
                "terminal_v": float(np.abs(np.where(s.live, vterm - self.train_voltage_v,
                                                    0.0)).max()) if s.n else 0.0,
                "substation_a": float(np.abs(isub - self.substation_current_a).max())
                if isub.size else 0.0,
                "over_vmax_v": float(max(over.max(), 0.0)) if s.n else 0.0}

    def assert_ok(self, rtol: float = 1e-9) -> None:
        r = self.residuals()
        bad = []
        if r["kcl_a"] > 1e-6 + 1e-10 * r["kcl_scale_a"]:
            bad.append(f"KCL residual {r['kcl_a']:.3e} A")
        if r["balance_w"] > rtol * r["balance_scale_w"] + 1e-6:
            bad.append(f"power balance off by {r['balance_w']:.3e} W")
        if r["terminal_v"] > 1e-6:
            bad.append(f"train terminal voltage off by {r['terminal_v']:.3e} V")
        if r["substation_a"] > 1e-6:
            bad.append(f"substation current off by {r['substation_a']:.3e} A")
        if r["over_vmax_v"] > 1e-6:
            bad.append(f"regeneration {r['over_vmax_v']:.3e} V above max_voltage_v")
        if bad:
            raise AssertionError("mesh snapshot checks failed: " + "; ".join(bad))


# ---------------------------------------------------------------------- from a chain network
def mesh_from_chain(cfg, **kw) -> tuple[MeshNetwork, "ChainLocator"]:
    """The chain network of a :class:`power.config.NetworkConfig` as a graph (busbars at the
    substations and track-paralleling huts, stubs to the line's ends), and a locator from
    (track, chainage) to (section, track, offset). WESS are not part of the mesh solve."""
    if cfg.wess:
        raise ValueError("mesh_from_chain: WESS are not modelled by the mesh solve")
    xs = sorted({round(s.chainage_m, 6) for s in cfg.substations}
                | {round(h.chainage_m, 6) for h in cfg.track_paralleling_huts})
    cond = cfg.conductors
    g = nx.Graph()
    nodes = []
    names = {x: f"bus@{x:g}" for x in xs}
    if cfg.line_start_m < xs[0] - MERGE_M:
        nodes.append(("end-start", cfg.line_start_m, False))
    nodes += [(names[x], x, True) for x in xs]
    if cfg.line_end_m > xs[-1] + MERGE_M:
        nodes.append(("end-end", cfg.line_end_m, False))
    for nm, _, par in nodes:
        g.add_node(nm, paralleled=par)
    order = []
    for (na, xa, _), (nb, xb, _) in zip(nodes, nodes[1:]):
        g.add_edge(na, nb, name=f"{na}..{nb}", length_m=xb - xa, tracks=cfg.tracks,
                   third_rail_ohm_per_km=cond.third_rail_ohm_per_km,
                   return_ohm_per_km=cond.return_ohm_per_km,
                   return_cross_bonded=cond.return_cross_bonded)
        order.append((na, nb))
    rect = [Rectifier(s.name, names[round(s.chainage_m, 6)], s.no_load_voltage_v,
                      s.source_resistance_ohm, s.loss_ohm, s.feeder_resistance_ohm, s.reversible)
            for s in cfg.substations]
    lim = cfg.train_limits
    net = MeshNetwork(g, rect, Limits(lim.max_voltage_v, lim.current_limit_start_v,
                                      lim.min_voltage_v), edge_order=order, name=cfg.name, **kw)
    return net, ChainLocator(np.array([x for _, x, _ in nodes]))


@dataclass
class ChainLocator:
    """(track, chainage) on a chain -> (section, track, offset [m]); ``node_x`` [m] the
    node chainages in order."""

    node_x: np.ndarray

    def __call__(self, chainage_m):
        x = np.asarray(chainage_m, float)
        s = np.clip(np.searchsorted(self.node_x, x, side="right") - 1, 0, self.node_x.size - 2)
        return s, x - self.node_x[s]
