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
        # per route: arrays of its sections for a vectorised locate
        self._route_arrays = {}
        for rid, r in network.routes.items():
            self._route_arrays[rid] = (np.array([rs.start_m for rs in r.sections]),
                                       np.array([rs.end_m for rs in r.sections]), r.sections)

    # -------------------------------------------------------------- positions
    def locate(self, route: list[str] | np.ndarray, track, chainage_m):
        """(mesh section, mesh track, offset [m]) arrays of trains given by route positions."""
        n = len(route)
        track = np.asarray(track, dtype=np.int64)
        x = np.asarray(chainage_m, dtype=float)
        sec = np.zeros(n, np.int64)
        etr = np.zeros(n, np.int64)
        off = np.zeros(n)
        for k in range(n):
            starts, ends, rsecs = self._route_arrays[route[k]]
            j = int(np.searchsorted(ends, x[k] - 1e-9))
            if j >= len(rsecs) or x[k] < starts[0] - 1e-9:
                raise ValueError(f"train {k}: chainage {x[k]} m is off route {route[k]}")
            rs = rsecs[j]
            length = rs.end_m - rs.start_m
            u = min(max(x[k] - rs.start_m, 0.0), length)
            u = u if rs.forward else length - u
            t = int(track[k]) if rs.forward else rs.tracks - 1 - int(track[k])
            cut = self._cuts[rs.section]
            i = min(int(np.searchsorted(cut.points, u, side="right")) - 1, len(cut.esections) - 1)
            sec[k] = cut.esections[i]
            etr[k] = t
            # within the piece: route chainages and section lengths may differ by rounding
            # (a train at a route's end was placed 1e-12 m beyond its last section)
            off[k] = min(max(u - cut.points[i], 0.0), cut.points[i + 1] - cut.points[i])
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
