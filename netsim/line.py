"""Lines and paths: the line file schema and the narrow path protocol of the TPS kernel.

A line has stations at chainages, a piecewise-constant gradient profile (positive = rising
with increasing chainage), optional curves, a piecewise speed-limit profile and optional
signalling (block boundaries). The kernel sees only a :class:`Path`: one direction of
travel between two stations, in path coordinates ``s`` [m] from the origin (0 .. length).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path as FsPath
from typing import Annotated, Literal

from pydantic import Field, PositiveFloat, PositiveInt, model_validator

from netsim.foundation.errors import InputError
from netsim.foundation.schema import Strict, load_model
from netsim.foundation.units import KMH_M_PER_S
from netsim.vehicle import DEG_CURVE_TIMES_RADIUS_M


class StationIn(Strict):
    code: Annotated[str, Field(min_length=1, max_length=12)]
    name: str
    chainage_m: float


class GradePiece(Strict):
    start_m: float
    grade_permille: Annotated[float, Field(ge=-100, le=100)]


class Curve(Strict):
    start_m: float
    end_m: float
    radius_m: PositiveFloat


class LimitPiece(Strict):
    start_m: float
    limit_kmh: Annotated[float, Field(gt=0, le=500)]


class Signalling(Strict):
    block_length_m: PositiveFloat | None = Field(
        None, description="fixed blocks of about this length between stations")
    block_boundaries_m: list[float] | None = Field(None, description="explicit signal positions")
    aspects: Literal[3, 4] = Field(3, description="signal aspects: a train reads aspects - 1 blocks "
                                   "beyond the last signal it passed (docs/signalling.md)")


class LineFile(Strict):
    schema_version: Literal[1]
    name: str
    source: str = ""
    tracks: PositiveInt = 2
    stations: Annotated[list[StationIn], Field(min_length=2)]
    gradients: Annotated[list[GradePiece], Field(min_length=1)]
    curves: list[Curve] = []
    speed_limits: Annotated[list[LimitPiece], Field(min_length=1)]
    signalling: Signalling | None = None

    @model_validator(mode="after")
    def _consistent(self):
        ch = [s.chainage_m for s in self.stations]
        for i in range(1, len(ch)):
            if ch[i] <= ch[i - 1]:
                raise ValueError(f"stations[{i}].chainage_m: station chainages must increase "
                                 f"({ch[i]} after {ch[i - 1]})")
        codes = [s.code for s in self.stations]
        dup = {c for c in codes if codes.count(c) > 1}
        if dup:
            raise ValueError(f"station codes must be unique (repeated: {sorted(dup)})")
        for name, pieces in (("gradients", self.gradients), ("speed_limits", self.speed_limits)):
            st = [p.start_m for p in pieces]
            for i in range(1, len(st)):
                if st[i] <= st[i - 1]:
                    raise ValueError(f"{name}[{i}].start_m must increase ({st[i]} after {st[i - 1]})")
            if st[0] > ch[0]:
                raise ValueError(f"{name}[0].start_m ({st[0]}) must be at or before the first station")
        sig = self.signalling
        if sig is not None and sig.block_boundaries_m:
            for i, b in enumerate(sig.block_boundaries_m):
                if not ch[0] <= b <= ch[-1]:
                    raise ValueError(f"signalling.block_boundaries_m[{i}] ({b}) must lie between the "
                                     f"first and the last station ({ch[0]} .. {ch[-1]})")
        prev_end = -math.inf
        for i, c in enumerate(sorted(self.curves, key=lambda c: c.start_m)):
            if c.end_m <= c.start_m or c.start_m < prev_end:
                raise ValueError(f"curves[{i}]: curves need end_m > start_m and must not overlap")
            prev_end = c.end_m
        return self


@dataclass(frozen=True)
class Station:
    code: str
    name: str
    chainage_m: float


@dataclass(frozen=True)
class Path:
    """One direction of travel from ``origin`` to ``destination`` in path coordinates.

    Piecewise-constant profiles are given by breakpoints ``*_s`` (ascending, first 0) and
    values: ``grade`` [-] (rise/run in the direction of travel), ``limit_m_per_s`` [m/s],
    ``curvature_deg`` [degree of curve, 100-ft chord].
    """

    origin: str
    destination: str
    length_m: float
    direction: int                     # +1: increasing chainage
    origin_chainage_m: float
    grade_s: tuple[float, ...]
    grade: tuple[float, ...]
    limit_s: tuple[float, ...]
    limit_m_per_s: tuple[float, ...]
    curve_s: tuple[float, ...] = (0.0,)
    curvature_deg: tuple[float, ...] = (0.0,)
    intermediate: tuple[tuple[str, float], ...] = ()   # stations passed: (code, s)

    def grade_at(self, s: float) -> float:
        return self.grade[bisect.bisect_right(self.grade_s, s) - 1]

    def limit_at(self, s: float) -> float:
        return self.limit_m_per_s[bisect.bisect_right(self.limit_s, s) - 1]

    def curvature_at(self, s: float) -> float:
        return self.curvature_deg[bisect.bisect_right(self.curve_s, s) - 1]

    def chainage_at(self, s: float) -> float:
        return self.origin_chainage_m + self.direction * s

    @cached_property
    def _sin(self) -> tuple[float, ...]:
        return tuple(g / math.sqrt(1.0 + g * g) for g in self.grade)

    @cached_property
    def _elev_nodes(self) -> tuple[float, ...]:
        z, out = 0.0, [0.0]
        for i in range(1, len(self.grade_s)):
            z += self._sin[i - 1] * (self.grade_s[i] - self.grade_s[i - 1])
            out.append(z)
        return tuple(out)

    def elevation_m(self, s: float) -> float:
        """Height above the origin [m]; s is measured along the track, so the rise per metre
        is sin(theta) for a grade tan(theta)."""
        i = bisect.bisect_right(self.grade_s, s) - 1
        return self._elev_nodes[i] + self._sin[i] * (s - self.grade_s[i])


def _pieces_along(starts: list[float], values: list[float], a: float, b: float,
                  sign: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Restrict a piecewise-constant profile over chainage to [a, b] and map it to path s."""
    lo, hi = min(a, b), max(a, b)
    pts: list[tuple[float, float]] = []   # (chainage of piece start within [lo, hi], value)
    for i, st in enumerate(starts):
        end = starts[i + 1] if i + 1 < len(starts) else math.inf
        if end <= lo or st >= hi:
            continue
        pts.append((max(st, lo), values[i]))
    if a <= b:
        s = [p[0] - a for p in pts]
        v = [p[1] * sign for p in pts]
    else:  # travelling towards decreasing chainage: pieces reversed, start at their upper end
        s, v = [], []
        for i in range(len(pts) - 1, -1, -1):
            upper = pts[i + 1][0] if i + 1 < len(pts) else hi
            s.append(a - upper)
            v.append(pts[i][1] * sign)
    s[0] = 0.0
    return tuple(s), tuple(v)


class Line:
    """A loaded, validated line."""

    def __init__(self, spec: LineFile, file: str | FsPath | None = None) -> None:
        self.spec = spec
        self.file = str(file) if file else None
        self.name = spec.name
        self.stations = [Station(s.code, s.name, s.chainage_m) for s in spec.stations]
        self._by_code = {s.code: s for s in self.stations}

    @property
    def codes(self) -> list[str]:
        return [s.code for s in self.stations]

    def station(self, code: str, where: str = "station") -> Station:
        try:
            return self._by_code[code]
        except KeyError:
            raise InputError(f"station code '{code}' is not on the line "
                             f"(stations: {', '.join(self.codes)})", file=self.file, where=where) from None

    def path(self, origin: str, destination: str) -> Path:
        a = self.station(origin, "--from")
        b = self.station(destination, "--to")
        if a.code == b.code:
            raise InputError("origin and destination are the same station", where="--to")
        ca, cb = a.chainage_m, b.chainage_m
        direction = 1 if cb > ca else -1
        sp = self.spec
        gs, gv = _pieces_along([g.start_m for g in sp.gradients],
                               [g.grade_permille / 1000.0 for g in sp.gradients], ca, cb, direction)
        ls, lv = _pieces_along([p.start_m for p in sp.speed_limits],
                               [p.limit_kmh * KMH_M_PER_S for p in sp.speed_limits], ca, cb, 1.0)
        c_starts, c_vals = [-1e18], [0.0]
        for c in sorted(sp.curves, key=lambda c: c.start_m):
            c_starts += [c.start_m, c.end_m]
            c_vals += [DEG_CURVE_TIMES_RADIUS_M / c.radius_m, 0.0]
        cs, cv = _pieces_along(c_starts, c_vals, ca, cb, 1.0)
        inter = tuple((s.code, abs(s.chainage_m - ca)) for s in self.stations
                      if min(ca, cb) < s.chainage_m < max(ca, cb))
        if direction < 0:
            inter = tuple(reversed(inter))
        return Path(origin=a.code, destination=b.code, length_m=abs(cb - ca), direction=direction,
                    origin_chainage_m=ca, grade_s=gs, grade=gv, limit_s=ls, limit_m_per_s=lv,
                    curve_s=cs, curvature_deg=cv, intermediate=inter)

    @property
    def aspects(self) -> int:
        sig = self.spec.signalling
        return sig.aspects if sig is not None else 3

    def block_boundaries_m(self, default_block_length_m: float = 1500.0) -> list[float]:
        """Signal positions (chainage): explicit ones, or fixed blocks between stations.

        Every station is a block boundary; between stations the interval is split into
        equal blocks no longer than the block length.
        """
        sig = self.spec.signalling
        if sig and sig.block_boundaries_m:
            return sorted(set(sig.block_boundaries_m) | {s.chainage_m for s in self.stations})
        length = (sig.block_length_m if sig and sig.block_length_m else default_block_length_m)
        out = []
        for a, b in zip(self.stations, self.stations[1:]):
            n = max(1, math.ceil((b.chainage_m - a.chainage_m) / length - 1e-9))
            out += [a.chainage_m + (b.chainage_m - a.chainage_m) * k / n for k in range(n)]
        out.append(self.stations[-1].chainage_m)
        return out


def load_line(path: str | FsPath) -> Line:
    return Line(load_model(path, LineFile), file=path)
