"""Driving plans from optimised profiles, and their cache (issue #3 item 6).

An optimised profile is exported as a :class:`netsim.tps.DrivingPlan` of position-triggered
commands (switch points by position and target speeds; braking for the stop and for limits is
the kernel's own), which is JSON-serialisable with :func:`plan_to_dict` / :func:`plan_from_dict`.

:class:`PlanCache` keeps plans by (segment, vehicle, load, running time, receptivity) in memory
and, optionally, as one JSON file per key in a directory, so the multi-train simulation can ask
:func:`get_plan` for every trip cheaply. The key is robust: the segment is the line name plus a
hash of the path's geometry (grades, limits, curves, length), the vehicle is a hash of all its
:class:`~netsim.vehicle.TrainParams` fields (so two files describing the same train share
plans, and any change to a parameter misses), the running time is rounded to 0.1 s and the
receptivity to 0.001.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
import sys
import threading
import time as _time
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

from netsim.line import Path
from netsim.planning import CoastingPlanner
from netsim.tps import DrivingPlan, PlanCommand
from netsim.vehicle import TrainParams

PLAN_FORMAT = 1


def plan_to_dict(plan: DrivingPlan) -> dict[str, Any]:
    """JSON-serialisable form (inf speeds as null)."""
    d = plan.describe()
    d["format"] = PLAN_FORMAT
    return d


def plan_from_dict(d: dict[str, Any]) -> DrivingPlan:
    v = d.get("target_speed_m_per_s")
    return DrivingPlan(
        target_speed_m_per_s=math.inf if v is None else float(v),
        coast1_speed_m_per_s=d.get("coast1_speed_m_per_s"),
        coast_start_m=d.get("coast_start_m"),
        coast_end_speed_m_per_s=d.get("coast_end_speed_m_per_s"),
        regen=bool(d.get("regen", True)),
        cruise=bool(d.get("cruise", True)),
        commands=tuple(PlanCommand(float(c["start_m"]), c["mode"], float(c.get("speed_m_per_s", 0.0)),
                                   float(c.get("decel_m_per_s2", 0.0)), bool(c.get("electric_only", False)))
                       for c in d.get("commands", [])),
        label=d.get("label", ""),
        braking=_braking_from_json(d.get("braking", "service")),
    )


def _braking_from_json(b: Any) -> str | float:
    """The plan's braking law: "service" (absent in plans written before issue #13),
    "electric", or a deceleration [m/s^2]."""
    from netsim.physics import check_braking_law
    return check_braking_law(b if isinstance(b, str) else float(b))


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, default=repr, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# the train's electrical limits at the shoe act only in the network solve, never in a plan
_NOT_IN_PLANS = ("max_line_current_a", "low_voltage_cutout_v")
# train parameters added after plans were first cached: left out of the hash at their
# default (which is how the kernel ran before they existed), so cached plans stay valid
_HASH_LATER_DEFAULTS = {"blended_braking": True}


def train_hash(tp: TrainParams) -> str:
    """Hash of every train parameter a plan depends on (floats by repr, so exact)."""
    return _digest({k: repr(v) for k, v in dataclasses.asdict(tp).items()
                    if k not in _NOT_IN_PLANS
                    and not (k in _HASH_LATER_DEFAULTS and v == _HASH_LATER_DEFAULTS[k])})


def path_hash(path: Path) -> str:
    return _digest({k: repr(getattr(path, k)) for k in (
        "origin", "destination", "length_m", "grade_s", "grade", "limit_s", "limit_m_per_s",
        "curve_s", "curvature_deg")})


@dataclass(frozen=True)
class PlanKey:
    line: str
    origin: str
    destination: str
    path_hash: str
    vehicle: str
    load: str
    train_hash: str
    running_time_ds: int           # running time in tenths of a second
    receptivity_milli: int
    method: str

    def file_name(self) -> str:
        return f"{self.origin}-{self.destination}_{_digest(dataclasses.asdict(self))}.json"


def plan_key(line_name: str, path: Path, tp: TrainParams, running_time_s: float, receptivity: float,
             method: str = "dp") -> PlanKey:
    return PlanKey(line_name, path.origin, path.destination, path_hash(path), tp.name, tp.load,
                   train_hash(tp), int(round(running_time_s * 10.0)), int(round(receptivity * 1000.0)),
                   method)


@dataclass(frozen=True)
class CachedPlan:
    plan: DrivingPlan
    running_time_s: float          # the kernel's running time of the plan (ideal supply)
    net_energy_kwh: float          # traction - receptivity x regenerated (kernel)
    flat_out: bool
    key: PlanKey

    def to_dict(self) -> dict[str, Any]:
        return {"key": dataclasses.asdict(self.key), "plan": plan_to_dict(self.plan),
                "running_time_s": self.running_time_s, "net_energy_kwh": self.net_energy_kwh,
                "flat_out": self.flat_out}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "CachedPlan":
        return cls(plan_from_dict(d["plan"]), float(d["running_time_s"]), float(d["net_energy_kwh"]),
                   bool(d["flat_out"]), PlanKey(**d["key"]))


class PlanCache:
    """Optimised plans by key, in memory and (optionally) on disk. Thread-safe."""

    def __init__(self, directory: str | FsPath | None = None) -> None:
        self.directory = FsPath(directory) if directory else None
        if self.directory:
            self.directory.mkdir(parents=True, exist_ok=True)
        self._mem: dict[PlanKey, CachedPlan] = {}
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def _load(self, key: PlanKey) -> CachedPlan | None:
        if not self.directory:
            return None
        f = self.directory / key.file_name()
        if not f.exists():
            return None
        try:
            entry = CachedPlan.from_dict(json.loads(f.read_text()))
        except (ValueError, KeyError, TypeError):
            return None                      # a damaged file is recomputed
        return entry if entry.key == key else None

    def _store(self, entry: CachedPlan) -> None:
        if not self.directory:
            return
        fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=".tmp-", suffix=".json")
        with os.fdopen(fd, "w") as fh:
            json.dump(entry.to_dict(), fh, indent=1)
        os.replace(tmp, self.directory / entry.key.file_name())

    def get(self, line_name: str, path: Path, tp: TrainParams, running_time_s: float,
            receptivity: float, method: str = "dp") -> CachedPlan:
        key = plan_key(line_name, path, tp, running_time_s, receptivity, method)
        with self._lock:
            hit = self._mem.get(key)
        if hit is None:
            hit = self._load(key)
            if hit is not None:
                with self._lock:
                    self._mem[key] = hit
        if hit is not None:
            self.hits += 1
            return hit
        self.misses += 1
        from optimise.profiles import optimise_profile
        opt = optimise_profile(tp, path, key.running_time_ds / 10.0, key.receptivity_milli / 1000.0,
                               method=method)
        if opt.status in ("late", "not_converged"):
            # never cached as a plan for this running time: the simulation would run it
            from netsim.foundation.errors import ConvergenceError
            raise ConvergenceError(f"{path.origin}-{path.destination}, {tp.name} ({tp.load}), "
                                   f"{key.running_time_ds / 10.0:.1f} s: {opt.status}: {opt.problem}")
        entry = CachedPlan(opt.plan, opt.running_time_s, opt.net_energy_kwh,
                           bool(opt.info.get("flat_out", False)), key)
        with self._lock:
            self._mem[key] = entry
        self._store(entry)
        return entry

    def __len__(self) -> int:
        return len(self._mem)


_DEFAULT = PlanCache()


def default_cache() -> PlanCache:
    return _DEFAULT


def get_plan(line, path: Path, train_params: TrainParams, running_time_s: float,
             receptivity: float = 0.0, *, cache: PlanCache | None = None, method: str = "dp") -> DrivingPlan:
    """The energy-optimal plan for ``path`` (of ``line``: a :class:`netsim.line.Line` or its
    name) within ``running_time_s``; flat-out when the time is shorter than the minimum."""
    name = line if isinstance(line, str) else getattr(line, "name", str(line))
    return (cache or _DEFAULT).get(name, path, train_params, running_time_s, receptivity, method).plan


__all__ = ["plan_to_dict", "plan_from_dict", "train_hash", "path_hash", "PlanKey", "plan_key",
           "CachedPlan", "PlanCache", "get_plan", "default_cache"]


class OptimalPlanner(CoastingPlanner):
    """Energy-optimal plans (the DP of :mod:`optimise.profiles`) for the running time the
    timetable gives a segment; flat-out when late. Plans are cached by (segment, train,
    running time, receptivity) in memory and on disk: ``cache_dir`` is written, and the
    ``read_dirs`` (e.g. the bundled ``data/plans/``) are looked up first.

    The plan is asked for the available time less ``margin_s`` so that the run, stepped at
    the simulation's tick, arrives on time."""

    def __init__(self, dt_s: float, line_name: str, receptivity: float, *,
                 cache_dir=None, read_dirs=(), progress: bool = False, margin_s: float = 0.5) -> None:
        super().__init__(dt_s)

        class _Layered(PlanCache):
            def _load(inner, key):                          # noqa: N805
                hit = PlanCache._load(inner, key)
                for d in read_dirs:
                    if hit is not None:
                        break
                    hit = PlanCache(d)._load(key) if FsPath(d).is_dir() else None
                return hit

        self.cache = _Layered(cache_dir)
        self.line_name = line_name
        self.receptivity = receptivity
        self.progress = progress
        self.margin_s = margin_s
        self.computed = 0

    def plan(self, tp: TrainParams, path: Path, available_s: float) -> tuple[DrivingPlan, str]:
        t_flat, _ = self.flat_out(tp, path)
        t_key = round(available_s) - self.margin_s
        if t_key <= t_flat + 0.5:
            return DrivingPlan(regen=True, label="flat-out"), "flat-out"
        misses = self.cache.misses
        t0 = _time.perf_counter()
        entry = self.cache.get(self.line_name, path, tp, t_key, self.receptivity)
        if self.cache.misses > misses:
            self.computed += 1
            if self.progress:
                print(f"  planned {path.origin}-{path.destination} ({tp.load}, {t_key:.0f} s, "
                      f"receptivity {self.receptivity:g}) in {_time.perf_counter() - t0:.1f} s",
                      file=sys.stderr)
        return entry.plan, ("flat-out" if entry.flat_out else "optimal")
