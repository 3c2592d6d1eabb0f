"""The supply of a railway network: the infrastructure graph (:mod:`netsim.infrastructure`)
electrified, solved by the general nodal solve (:mod:`power.mesh`).

A **supply file** (YAML, ``schema_version: 1``, unknown keys are errors) places substations
and track-paralleling huts on the network, each at a ``node`` or at ``section`` +
``offset_m`` (metres from the section's ``from`` node), with the rectifier fields of
:mod:`power.config` (no-load voltage, regulation, loss and feeder resistance, diode or
reversible), one set of ``conductors`` and the ``train_limits``. The electrical graph is the
infrastructure graph with every section cut at the sites inside it: a node with a substation
or a hut is a busbar (all tracks of all sections meeting there paralleled, so a substation at a
junction or a terminus feeds every line that meets there); other nodes join track ``t`` of
each section to track ``t`` of the others.

Trains are placed by route: ``(route, track, route chainage)``; track 0 runs in increasing
route chainage. Where a route runs over a section backwards its track ``t`` is the section's
track ``tracks - 1 - t``, so two routes over one section load the same rails.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import networkx as nx
import numpy as np
from pydantic import Field, model_validator

from netsim.foundation.errors import InputError
from netsim.foundation.schema import Strict, load_model
from netsim.infrastructure import Network
from power.config import ConductorConfig, TrainLimitsConfig
from power.mesh import Limits, MeshNetwork, MeshSnapshot, Rectifier

SITE_MERGE_M = 1e-3     # [m] sites closer than this to a node or to each other are one busbar


def _locate_on_routes(rid, track, x, rs_first, rs_count, g_start, g_end, g_fwd, g_tracks,
                     g_pts, g_esec, g_np):
    """Trains at route chainages ``x`` [m] on routes ``rid`` (track ``track`` of the route)
    to ``(bad, section, track, offset [m])`` of the mesh: each route's sections are rows
    ``rs_first[r] .. + rs_count[r]`` of the ``g_*`` table (route chainage ``g_start`` -
    ``g_end``, run forward or not, its section's tracks, its cut points ``g_pts`` padded
    with inf, their mesh sections ``g_esec``, ``g_np`` pieces); ``bad``: the first train
    off its route (-1: none). Compiled with numba where it is available (see ``locate``)."""
    n = x.shape[0]
    sec = np.zeros(n, dtype=np.int64)
    etr = np.zeros(n, dtype=np.int64)
    off = np.zeros(n)
    for k in range(n):
        r = rid[k]
        a = rs_first[r]
        b = a + rs_count[r]
        xk = x[k]
        if not (xk >= g_start[a] - 1e-9):
            return k, sec, etr, off
        j = a + np.searchsorted(g_end[a:b], xk - 1e-9)
        if j >= b:
            return k, sec, etr, off
        length = g_end[j] - g_start[j]
        u = min(max(xk - g_start[j], 0.0), length)
        if g_fwd[j]:
            etr[k] = track[k]
        else:
            u = length - u
            etr[k] = g_tracks[j] - 1 - track[k]
        i = 0
        while i + 1 < g_np[j] and g_pts[j, i + 1] <= u:
            i += 1
        sec[k] = g_esec[j, i]
        # within the piece: route chainages and section lengths may differ by rounding (a
        # train at a route's end was placed 1e-12 m beyond its last section)
        off[k] = min(max(u - g_pts[j, i], 0.0), g_pts[j, i + 1] - g_pts[j, i])
    return -1, sec, etr, off


try:  # one compiled call per locate; the same function in Python without numba
    if os.environ.get("NETSIM_NO_NUMBA"):
        raise ImportError("disabled by NETSIM_NO_NUMBA")
    from numba import njit
    locate_on_routes = njit(cache=True)(_locate_on_routes)
except ImportError:  # pragma: no cover - depends on the environment
    locate_on_routes = _locate_on_routes


class Site(Strict):
    """Where an element sits: a ``node``, or ``section`` + ``offset_m``."""

    node: str | None = None
    section: str | None = None
    offset_m: float | None = Field(default=None, ge=0)

    @model_validator(mode="after")
    def _one_place(self):
        if (self.node is None) == (self.section is None):
            raise ValueError("give either node or section (with offset_m)")
        if self.section is not None and self.offset_m is None:
            raise ValueError("a site on a section needs offset_m")
        if self.node is not None and self.offset_m is not None:
            raise ValueError("offset_m only goes with section")
        return self


class SiteSubstation(Site):
    name: str = Field(min_length=1)
    no_load_voltage_v: float = Field(gt=0)
    source_resistance_ohm: float = Field(gt=0)
    loss_resistance_ohm: float | None = Field(default=None, ge=0)
    feeder_resistance_ohm: float = Field(default=0.0, ge=0)
    reversible: bool = False

    @model_validator(mode="after")
    def _loss(self):
        if self.loss_resistance_ohm is not None and \
                self.loss_resistance_ohm > self.source_resistance_ohm:
            raise ValueError("loss_resistance_ohm cannot exceed source_resistance_ohm")
        return self


class SiteHut(Site):
    name: str = Field(min_length=1)


class RailwaySupplyFile(Strict):
    schema_version: Literal[1]
    name: str = Field(min_length=1)
    nominal_voltage_v: float = Field(gt=0)
    conductors: ConductorConfig
    train_limits: TrainLimitsConfig
    substations: list[SiteSubstation] = Field(min_length=1)
    track_paralleling_huts: list[SiteHut] = []


@dataclass(frozen=True)
class _Cut:
    """An infrastructure section cut into electrical sections at ``points`` (offsets)."""

    points: tuple[float, ...]       # 0, inner sites..., length
    esections: tuple[int, ...]      # electrical section index of each piece


class RailwaySupply:
    """The electrified network: ``mesh`` (a :class:`power.mesh.MeshNetwork`) and the map from
    route positions to its sections."""

    def __init__(self, network: Network, cfg: RailwaySupplyFile, file: str | None = None):
        self.network = network
        self.cfg = cfg
        self.file = file
        secs = network.sections
        # sites: node -> names, or (section, offset)
        inner: dict[str, list[float]] = {s: [] for s in secs}
        busbar_nodes: set[str] = set()
        site_node: dict[str, str] = {}            # element name -> electrical node

        def place(where: str, el) -> str:
            if el.node is not None:
                if el.node not in network.kinds:
                    raise InputError(f"{where}: node {el.node!r} is not in the network "
                                     f"{network.name!r}", file=file)
                busbar_nodes.add(el.node)
                return el.node
            if el.section not in secs:
                raise InputError(f"{where}: section {el.section!r} is not in the network "
                                 f"(sections: {', '.join(secs)})", file=file)
            s = secs[el.section]
            if el.offset_m > s.length_m:
                raise InputError(f"{where}: offset_m {el.offset_m} is beyond the section's "
                                 f"length {s.length_m} m", file=file)
            if el.offset_m < SITE_MERGE_M:
                busbar_nodes.add(s.from_)
                return s.from_
            if s.length_m - el.offset_m < SITE_MERGE_M:
                busbar_nodes.add(s.to)
                return s.to
            pts = inner[el.section]
            for x in pts:
                if abs(x - el.offset_m) < SITE_MERGE_M:
                    return f"{el.section}@{x:g}"
            pts.append(el.offset_m)
            return f"{el.section}@{el.offset_m:g}"

        names = set()
        for k, el in enumerate(cfg.substations):
            if el.name in names:
                raise InputError(f"substations[{k}]: name {el.name!r} is used twice", file=file)
            names.add(el.name)
            site_node[el.name] = place(f"substations[{k}] ({el.name})", el)
        for k, el in enumerate(cfg.track_paralleling_huts):
            place(f"track_paralleling_huts[{k}] ({el.name})", el)
        cond = cfg.conductors
        g = nx.Graph()
        for nd in network.kinds:
            g.add_node(nd, paralleled=nd in busbar_nodes)
        order: list[tuple[str, str]] = []
        self._cuts: dict[str, _Cut] = {}
        for sid, s in secs.items():
            pts = sorted(inner[sid])
            nodes = [s.from_] + [f"{sid}@{x:g}" for x in pts] + [s.to]
            for nd in nodes[1:-1]:
                g.add_node(nd, paralleled=True)
            xs = [0.0] + pts + [s.length_m]
            idx = []
            for k, (a, b) in enumerate(zip(nodes, nodes[1:])):
                g.add_edge(a, b, name=f"{sid}#{k}", length_m=xs[k + 1] - xs[k], tracks=s.tracks,
                           third_rail_ohm_per_km=cond.third_rail_ohm_per_km,
                           return_ohm_per_km=cond.return_ohm_per_km,
                           return_cross_bonded=cond.return_cross_bonded)
                idx.append(len(order))
                order.append((a, b))
            self._cuts[sid] = _Cut(tuple(xs), tuple(idx))
        rect = [Rectifier(el.name, site_node[el.name], el.no_load_voltage_v,
                          el.source_resistance_ohm,
                          el.source_resistance_ohm if el.loss_resistance_ohm is None
                          else el.loss_resistance_ohm, el.feeder_resistance_ohm, el.reversible)
                for el in cfg.substations]
        lim = cfg.train_limits
        try:
            self.mesh = MeshNetwork(g, rect, Limits(lim.max_voltage_v, lim.current_limit_start_v,
                                                    lim.min_voltage_v), edge_order=order,
                                    name=cfg.name)
        except ValueError as e:
            raise InputError(str(e), file=file) from None
        self.sub_names = self.mesh.sub_names
        self.site_node = site_node
        # every route's sections in one table (route order), each with its cut points
        # (padded with inf) and electrical sections, for a vectorised locate
        self.route_names = list(network.routes)
        self._route_ix = {rid: k for k, rid in enumerate(self.route_names)}
        rows, self._rs_first = [], []
        for r in network.routes.values():
            self._rs_first.append(len(rows))
            rows += r.sections
        self._rs_ends = [np.array([rs.end_m for rs in r.sections]) for r in network.routes.values()]
        self._rs_start0 = np.array([r.sections[0].start_m for r in network.routes.values()])
        mp = max(len(self._cuts[rs.section].esections) for rs in rows)
        self._g_start = np.array([rs.start_m for rs in rows])
        self._g_end = np.array([rs.end_m for rs in rows])
        self._g_fwd = np.array([rs.forward for rs in rows])
        self._g_tracks = np.array([rs.tracks for rs in rows], dtype=np.int64)
        self._g_pts = np.full((len(rows), mp + 1), np.inf)
        self._g_esec = np.zeros((len(rows), mp), dtype=np.int64)
        self._g_np = np.array([len(self._cuts[rs.section].esections) for rs in rows], np.int64)
        for q, rs in enumerate(rows):
            cut = self._cuts[rs.section]
            self._g_pts[q, :len(cut.points)] = cut.points
            self._g_esec[q, :len(cut.esections)] = cut.esections
        self._table = (np.array(self._rs_first, np.int64),
                       np.array([len(r.sections) for r in network.routes.values()], np.int64),
                       self._g_start, self._g_end, self._g_fwd, self._g_tracks, self._g_pts,
                       self._g_esec, self._g_np)

    # -------------------------------------------------------------- positions
    def route_index(self, route: str) -> int:
        """The index of a route (``locate`` takes indices as well as names)."""
        try:
            return self._route_ix[route]
        except KeyError:
            raise ValueError(f"no route {route!r} (routes: {', '.join(self.route_names)})") \
                from None

    def locate(self, route, track, chainage_m):
        """(mesh section, mesh track, offset [m]) arrays of trains given by route positions
        (``route``: names, or an integer array of ``route_index``), in one compiled call."""
        if isinstance(route, np.ndarray) and route.dtype.kind in "iu":
            rid = route.astype(np.int64)
            if rid.size and not (0 <= rid.min() and rid.max() < len(self.route_names)):
                raise ValueError(f"route indices must be in 0..{len(self.route_names) - 1}")
        else:
            rid = np.array([self.route_index(r) for r in route], dtype=np.int64)
        x = np.asarray(chainage_m, dtype=float)
        track = np.asarray(track, dtype=np.int64)
        if not rid.shape == track.shape == x.shape:
            raise ValueError("route, track and chainage_m must be of one length")
        bad, sec, etr, off = locate_on_routes(rid, track, x, *self._table)
        if bad >= 0:
            raise ValueError(f"train {bad}: chainage {x[bad]} m is off route "
                             f"{self.route_names[rid[bad]]}")
        return sec, etr, off

    def solve(self, route, track, chainage_m, power_w, **kw) -> MeshSnapshot:
        """One snapshot of trains at route positions (``kw``: rating_w, max_current_a,
        cutout_v as :meth:`power.mesh.MeshNetwork.solve`)."""
        sec, etr, off = self.locate(route, track, chainage_m)
        return self.mesh.solve(sec, etr, off, power_w, **kw)


def load_railway_supply(path: str | Path, network: Network) -> RailwaySupply:
    cfg = load_model(path, RailwaySupplyFile)
    return RailwaySupply(network, cfg, file=str(path))


def route_terms(snap: MeshSnapshot, route: list[str]) -> dict[str, dict[str, float]]:
    """Per-route ledger terms of a snapshot [W]: traction drawn, regeneration offered,
    accepted and burnt by the trains of each route."""
    g, req = snap.granted_power_w, snap.requested_w
    out: dict[str, dict[str, float]] = {}
    for rid in dict.fromkeys(route):
        m = np.array([r == rid for r in route])
        out[rid] = {"traction_w": float(g[m & (g > 0)].sum()),
                    "regen_offered_w": float(-req[m & (req < 0)].sum()),
                    "regen_accepted_w": float(-g[m & (g < 0)].sum()),
                    "burnt_w": float(snap.burnt_w[m].sum()),
                    "curtailed_w": float(snap.curtailed_w[m].sum())}
    return out
