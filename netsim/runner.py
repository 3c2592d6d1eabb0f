"""The orchestrator of ``netsim run``: load and validate, simulate each service day,
check each day's energy balance, annualise over the 2022 calendar, report.

Library use::

    from netsim.runner import RunConfig, run_timetable
    result = run_timetable(RunConfig(timetable="timetables/babylon_2022.csv"))
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from netsim.foundation.calendar import DAY_TYPES, day_type_counts
from netsim.foundation.errors import EnergyBalanceError, InputError
from netsim.foundation.io import OutputFolder
from netsim.foundation.schema import check_tick_s
from netsim.line import Line, load_line
from netsim.foundation.paths import DEFAULT_LINE, DEFAULT_NETWORK, DEFAULT_VEHICLE, bundled_dir, resolve_data_file, user_cache_dir
from netsim.simulation import DayResult, DaySimulation, Perturbation, SimOptions, same_service
from netsim.supply import IdealSupply
from netsim.foundation.units import J_PER_KWH
from netsim.vehicle import TrainParams, load_vehicle, train_params

BALANCE_TOLERANCE = 1e-3      # a ledger that does not close to 0.1 % is an error
REGEN_CLOSURE_TOLERANCE = 1e-9   # the regeneration identity is exact up to rounding
# where the kernel's regeneration goes (power.ledger): their sum is regenerated_energy_kwh
REGEN_TERMS = ("regen_used_on_board_kwh", "regen_reused_by_trains_kwh", "regen_to_wess_kwh",
               "regen_returned_to_substations_kwh", "regen_burnt_kwh")


@dataclass
class RunConfig:
    timetable: str
    line: str = DEFAULT_LINE
    vehicle: str = DEFAULT_VEHICLE
    services: tuple[str, ...] = DAY_TYPES
    supply: str = "network"
    network: str | None = None
    wess: str | None = None
    tariff: str | None = None
    tick_s: float = 1.0
    year: int = 2022
    progress: bool = False
    record_series: bool = True
    plans: str = "optimal"                    # optimal (DP, cached) | coasting (kernel only)
    plan_receptivity: float | None = None     # None: 1 with the ideal supply, 0.2 with the network
    plan_cache_dir: str | None = None         # None: ~/.cache/netsim/plans
    planner: Any = None
    perturb: str | None = None                # Perturbation.SPEC (None: no disturbances)
    seed: int = 0
    failure_dir: str = "."                    # where a network failure's snapshot CSV goes
    railway: str | None = None                # a railway network (data/railways): trips run on routes
    railway_supply: str | None = None         # its supply file (None: <railway>_supply beside it)


@dataclass
class RunResult:
    config: RunConfig
    line: Line                     # on a railway: its first route's line
    days: dict[str, DayResult]
    annual: dict[str, Any]
    summary: dict[str, Any] = field(default_factory=dict)
    railway: Any = None            # netsim.infrastructure.Network of a railway run, else None


class VehicleBook:
    """TrainParams per (vehicle name, load), loaded once."""

    def __init__(self, default_vehicle: str) -> None:
        self.default = default_vehicle
        self._files: dict[str, Any] = {}
        self._params: dict[tuple[str, str], TrainParams] = {}

    def get(self, vehicle: str | None, load: str | None, *, where: str = "--load") -> TrainParams:
        name = vehicle or self.default
        load = load or "peak"
        key = (name, load)
        tp = self._params.get(key)
        if tp is None:
            path = resolve_data_file(name, "vehicles")
            if name not in self._files:
                self._files[name] = load_vehicle(path)
            tp = train_params(self._files[name], load, file=path, where=where)
            self._params[key] = tp
        return tp

    def check_trips(self, trips, timetable: str | Path) -> None:
        """Load the vehicle and load level of every trip; an error names the timetable, the trip
        and the column (and the vehicle file for a problem inside it)."""
        for trip in trips:
            where = f"trip {trip.trip_id}"
            if trip.vehicle is not None and not resolve_data_file(trip.vehicle, "vehicles").is_file():
                raise InputError(f"unknown vehicle {trip.vehicle!r} (not a file, nor a bundled vehicle)",
                                 file=timetable, where=f"{where}, column vehicle")
            if trip.vehicle is None and not resolve_data_file(self.default, "vehicles").is_file():
                raise InputError(f"unknown vehicle {self.default!r} (not a file, nor a bundled vehicle)",
                                 where="--vehicle")
            col = f"{where}, column load"
            try:
                self.get(trip.vehicle, trip.load, where=col if trip.load else "--load")
            except InputError as e:
                if e.where != col:
                    raise
                raise InputError(f"{e.detail} (vehicle file {e.file})", file=timetable,
                                 where=col) from None


def make_supply(cfg: RunConfig, line: Line, railway=None):
    if cfg.supply == "ideal":
        return IdealSupply()
    if cfg.supply == "network" and railway is not None:
        from netsim.coupling import RailwayNetworkSupply
        return RailwayNetworkSupply.from_files(railway_supply_file(cfg), railway)
    if cfg.supply == "network":
        from netsim.coupling import NetworkSupply
        return NetworkSupply.from_files(cfg.network, cfg.wess, line)
    raise InputError(f"unknown supply '{cfg.supply}' (expected ideal or network)", where="--supply")


# Receptivity the optimal plans assume with the network: the share of regeneration the
# Babylon network without storage took on the simulated 2022 weekday (0.20; 0.13 at weekends).
NETWORK_PLAN_RECEPTIVITY = 0.2
BUNDLED_PLANS = bundled_dir("plans")


def make_planner(cfg: RunConfig, line: Line, name: str | None = None):
    from netsim.planning import CoastingPlanner
    from optimise.profiles.plans import OptimalPlanner
    if cfg.plans == "coasting":
        return CoastingPlanner(cfg.tick_s)
    if cfg.plans != "optimal":
        raise InputError(f"unknown plans '{cfg.plans}' (expected optimal or coasting)", where="--plans")
    rec = cfg.plan_receptivity
    if rec is None:
        rec = 1.0 if cfg.supply == "ideal" else NETWORK_PLAN_RECEPTIVITY
    if not 0.0 <= rec <= 1.0:
        raise InputError("must be between 0 and 1", where="--plan-receptivity")
    cache = Path(cfg.plan_cache_dir) if cfg.plan_cache_dir else user_cache_dir("plans")
    return OptimalPlanner(cfg.tick_s, name or line.name, rec, cache_dir=cache, read_dirs=(BUNDLED_PLANS,),
                          progress=cfg.progress)


def regen_closure_error(summary: dict[str, Any]) -> float:
    """(regenerated - (on board + reused + to WESS + returned + burnt)) / regenerated: the
    kernel's regeneration (trip totals) against the supply's split of it (power.ledger)."""
    regen = summary["regenerated_energy_kwh"]
    return (regen - sum(summary[k] for k in REGEN_TERMS)) / max(abs(regen), 1.0)


def check_day_balance(day: DayResult, tick_s: float) -> float:
    """The day's ledger must close: tick series vs trip totals, every segment's mechanical
    ledger, the network's balance, and the regeneration identity (to
    REGEN_CLOSURE_TOLERANCE). Returns the relative error of the energy balance; raises
    EnergyBalanceError if any of them does not close."""
    s = day.summary
    if any(k not in s for k in REGEN_TERMS):
        raise EnergyBalanceError(f"{day.service_id}: the supply reports no regeneration ledger "
                                 f"({', '.join(k for k in REGEN_TERMS if k not in s)} missing)")
    closure = regen_closure_error(s)
    if not abs(closure) <= REGEN_CLOSURE_TOLERANCE:
        raise EnergyBalanceError(f"{day.service_id}: the regeneration identity does not close "
                                 f"(relative error {closure:.2e} > {REGEN_CLOSURE_TOLERANCE:g})")
    errs = [s.get("mechanical_balance_error", 0.0)]
    if day.series and len(day.series.get("power_w", [])):
        series_kwh = float(np.sum(day.series["power_w"]) * tick_s / J_PER_KWH)
        ref = s["net_energy_kwh"]
        errs.append(abs(series_kwh - ref) / max(abs(ref), 1.0))
    if "energy_balance_error" in s:
        errs.append(abs(s["energy_balance_error"]))
    err = max(errs)
    if not err <= BALANCE_TOLERANCE:
        raise EnergyBalanceError(f"{day.service_id}: the energy ledger does not close "
                                 f"(relative error {err:.2e} > {BALANCE_TOLERANCE:g})")
    return err


ADDITIVE_KEYS = ("trips", "train_km", "traction_energy_kwh", "regenerated_energy_kwh",
                 "auxiliary_energy_kwh", "net_energy_kwh", "substation_energy_kwh",
                 "regen_used_on_board_kwh", "regen_reused_by_trains_kwh", "regen_to_wess_kwh",
                 "regen_burnt_kwh", "line_loss_kwh",
                 "substation_loss_kwh", "wess_loss_kwh")


def annualise(days: dict[str, DayResult], year: int) -> dict[str, Any]:
    counts = day_type_counts(year)
    out: dict[str, Any] = {"year": year, "days": counts}
    missing = [d for d in DAY_TYPES if d not in days and counts[d]]
    if missing:
        out["note"] = f"service days not simulated (counted as zero): {', '.join(missing)}"
    for k in ADDITIVE_KEYS:
        vals = [days[d].summary.get(k) for d in days]
        if all(v is None for v in vals):
            continue
        out[k] = sum(counts[d] * (days[d].summary.get(k) or 0.0) for d in days)
    return out


def option_warnings(cfg: RunConfig) -> list[str]:
    """Options that have no effect with the others given (said, not silently ignored)."""
    out = []
    if cfg.supply == "ideal":
        for name, val in (("--network", cfg.network), ("--wess", cfg.wess)):
            if val is not None:
                out.append(f"{name} has no effect with --supply ideal (every train gets its power)")
    if cfg.railway is not None:
        for name, val in (("--line", None if cfg.line == DEFAULT_LINE else cfg.line),
                          ("--network", cfg.network)):
            if val is not None:
                out.append(f"{name} has no effect with --railway (the railway's routes are the lines"
                           f"{' and --railway-supply its supply' if name == '--network' else ''})")
    elif cfg.railway_supply is not None:
        out.append("--railway-supply has no effect without --railway")
    if cfg.railway is not None and cfg.supply == "ideal" and cfg.railway_supply is not None:
        out.append("--railway-supply has no effect with --supply ideal (every train gets its power)")
    if cfg.plans == "coasting":
        for name, val in (("--plan-receptivity", cfg.plan_receptivity),
                          ("--plan-cache", cfg.plan_cache_dir)):
            if val is not None:
                out.append(f"{name} has no effect with --plans coasting (no optimal plans are used)")
    return out


def check_folder_usable(path: str | Path, option: str) -> Path:
    """A folder netsim will create files in (a cache): an existing non-folder, or a place where
    no file can be created, is an InputError naming ``option``. Nothing is left behind."""
    import tempfile
    p = Path(path).expanduser()
    if p.exists() and not p.is_dir():
        raise InputError("exists and is not a folder", where=option, file=p)
    anc = p
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"cannot be created: {anc} is a file, not a folder", where=option, file=p)
    try:
        os.rmdir(tempfile.mkdtemp(dir=anc, prefix=".netsim-probe-"))
    except OSError as e:
        raise InputError(f"cannot create files in {anc} ({e.strerror or e})", where=option,
                         file=p) from None
    return p


def check_network(cfg: RunConfig, line: Line, trips) -> None:
    """The network (and WESS) files of a networked run, against the line and the timetable:
    tracks for every direction run, the line's stations within the network."""
    import power
    path = resolve_data_file(cfg.network or DEFAULT_NETWORK, "networks")
    wess = resolve_data_file(cfg.wess, "wess") if cfg.wess else None
    net = power.load_network_with_wess(path, wess)
    used = sorted({0 if t.direction_sign > 0 else 1 for t in trips})
    if used and used[-1] >= net.tracks:
        raise InputError(f"the network has {net.tracks} track{'s' if net.tracks != 1 else ''} but "
                         f"the timetable runs westbound trips, which use track 1 (eastbound 0, "
                         f"westbound 1): expected tracks: 2 or more", file=path, where="tracks")
    lo = min(s.chainage_m for s in line.stations)
    hi = max(s.chainage_m for s in line.stations)
    if net.line_start_m > lo + 1e-6 or net.line_end_m < hi - 1e-6:
        raise InputError(f"the network covers {net.line_start_m:g}-{net.line_end_m:g} m but the "
                         f"line {line.name} runs {lo:g}-{hi:g} m", file=path,
                         where="line_start_m/line_end_m")


def check_run(cfg: RunConfig):
    """Every argument and every file of a run, before any simulation: (line, timetable, vehicle
    book, railway or None). Problems are InputErrors naming the option, file, row or field."""
    check_tick_s(cfg.tick_s, "--dt-s")
    if cfg.supply not in ("ideal", "network"):
        raise InputError(f"unknown supply '{cfg.supply}' (expected ideal or network)", where="--supply")
    if cfg.plans not in ("optimal", "coasting"):
        raise InputError(f"unknown plans '{cfg.plans}' (expected optimal or coasting)", where="--plans")
    if cfg.plan_receptivity is not None and not 0.0 <= cfg.plan_receptivity <= 1.0:
        raise InputError(f"expected a share between 0 and 1, got {cfg.plan_receptivity!r}",
                         where="--plan-receptivity")
    if not set(cfg.services) <= set(DAY_TYPES):
        raise InputError(f"unknown service day {sorted(set(cfg.services) - set(DAY_TYPES))} "
                         f"(expected {', '.join(DAY_TYPES)})", where="--service")
    if cfg.tariff:
        from optimise.tariffs import load_tariff
        load_tariff(resolve_data_file(cfg.tariff, "tariffs"))
        if set(cfg.services) != set(DAY_TYPES):
            raise InputError("pricing a year needs every service day type (--service all)",
                             where="--tariff")
        if not cfg.record_series:
            raise InputError("pricing needs the per-tick series: drop --no-series or --tariff",
                             where="--no-series")
    if cfg.railway is not None and cfg.wess:
        raise InputError("a railway's supply has no WESS (only a line's network has); "
                         "drop --wess or run the line", where="--wess")
    line, tt, railway = load_timetable_on(cfg.timetable, cfg.line, cfg.railway)
    if not any(t.service_id in cfg.services for t in tt.trips):
        raise InputError(f"no trips for the service days {', '.join(cfg.services)}", file=cfg.timetable)
    book = VehicleBook(cfg.vehicle)
    book.check_trips(tt.trips, cfg.timetable)
    if cfg.supply == "network" and railway is not None:
        check_railway_supply(cfg, railway, [t for t in tt.trips if t.service_id in cfg.services])
    elif cfg.supply == "network":
        check_network(cfg, line, [t for t in tt.trips if t.service_id in cfg.services])
    if cfg.plans == "optimal" and cfg.planner is None:
        check_folder_usable(cfg.plan_cache_dir or user_cache_dir("plans"), "--plan-cache")
    return line, tt, book, railway


def load_timetable_on(timetable, line_name: str, railway_name: str | None):
    """(line, timetable, railway) of a timetable on a line or, with ``railway_name``, on a
    railway's routes (then ``line`` is its first route's and ``railway`` the Network, else None)."""
    from netsim.timetable import load_timetable
    if railway_name is None:
        line = load_line(resolve_data_file(line_name, "lines"))
        return line, _load_line_timetable(timetable, line), None
    railway = load_railway(railway_name)
    return next(iter(railway.routes.values())).line, load_timetable(timetable, railway), railway


def load_railway(name: str):
    """A railway network by file or bundled name (``lirr_jamaica``); an unknown one is an
    InputError naming --railway and the bundled ones."""
    from netsim.infrastructure import load_infrastructure
    rpath = resolve_data_file(name, "railways")
    if not rpath.is_file():
        bundled = sorted(p.stem for p in bundled_dir("railways").glob("*.yaml")
                         if not p.stem.endswith("_supply"))
        raise InputError(f"not a file, nor a bundled railway (bundled: {', '.join(bundled)})",
                         file=name, where="--railway")
    return load_infrastructure(rpath)


def _load_line_timetable(path, line):
    """The timetable on a plain line; one that names routes is a railway's: the error says how
    to run it."""
    from netsim.timetable import load_timetable
    try:
        return load_timetable(path, line)
    except InputError as e:
        import csv
        try:
            with open(path, newline="", encoding="utf-8") as fh:
                named = any((row.get("route") or "").strip() for row in csv.DictReader(fh))
        except (OSError, UnicodeDecodeError, csv.Error):
            named = False
        if not named:
            raise
        raise InputError(f"it names routes, so it is a railway's timetable: run it with --railway "
                         f"NAME (e.g. --railway lirr_jamaica). Against the line {line.name}: "
                         f"{e.detail}", file=e.file, where=e.where) from None


def railway_supply_file(cfg: RunConfig) -> Path:
    """The supply file of a railway run: --railway-supply, else ``<railway>_supply.yaml`` beside
    the railway file (the bundled ``lirr_jamaica`` has ``lirr_jamaica_supply``)."""
    if cfg.railway_supply is not None:
        return resolve_data_file(cfg.railway_supply, "railways")
    rail = resolve_data_file(cfg.railway, "railways")
    return rail.with_name(f"{rail.stem}_supply{rail.suffix or '.yaml'}")


def check_railway_supply(cfg: RunConfig, railway, trips) -> None:
    """The supply file of a networked railway run loads against the railway, and every route
    the trips run on has the tracks they use."""
    from netsim.network_supply import load_railway_supply
    path = railway_supply_file(cfg)
    if not path.is_file():
        if cfg.railway_supply is not None:
            raise InputError("file not found (nor a bundled railway supply)", file=path,
                             where="--railway-supply")
        raise InputError(f"the railway has no supply file beside it (expected {path.name}): give "
                         "one with --railway-supply, or run --supply ideal", file=cfg.railway,
                         where="--railway")
    load_railway_supply(path, railway)
    for t in trips:
        tracks = min(rs.tracks for rs in railway.routes[t.route].sections)
        if t.direction_sign < 0 and tracks < 2:
            raise InputError(f"trip {t.trip_id} runs {t.direction} on route {t.route}, which has a "
                             f"single-track section: expected 2 tracks", file=cfg.railway)


def run_to_folder(cfg: RunConfig, out: str | Path, *, warn=None) -> tuple[RunResult, dict, Path]:
    """``netsim run``: check ``out`` and every input, simulate, then write the results into
    ``out`` in one step (:class:`~netsim.foundation.io.OutputFolder`). ``warn(message)`` is
    called for each option that has no effect, before the simulation.
    Returns (result, summary, the folder)."""
    folder = OutputFolder.check(out, command="netsim run")
    for m in option_warnings(cfg):
        if warn is not None:
            warn(m)
    if cfg.failure_dir == ".":
        # a network failure's snapshot goes beside the output folder (which is written only
        # when the run succeeds), not into whatever the working directory is
        from dataclasses import replace
        cfg = replace(cfg, failure_dir=str(Path(out).resolve().parent))
    res = run_timetable(cfg)
    with folder.writing() as tmp:
        summary = write_run_outputs(res, tmp)
    return res, summary, folder.path


def run_timetable(cfg: RunConfig) -> RunResult:
    line, tt, book, railway = check_run(cfg)          # every input, before simulating
    supply = make_supply(cfg, line, railway)
    pert = Perturbation.parse(cfg.perturb, cfg.seed) if cfg.perturb else None
    from netsim.headway import HeadwayBook, headway_warnings
    def trains_for(t):
        return book.get(t.vehicle, t.load)
    # headway warnings per line (on a railway: per route)
    lines = {None: line} if railway is None else {r: railway.route(r).line for r in railway.routes}
    headways = {r: HeadwayBook(ln, trains_for, dt_s=cfg.tick_s) for r, ln in lines.items()}
    days: dict[str, DayResult] = {}
    planner = cfg.planner or make_planner(cfg, line, None if railway is None else railway.name)
    simulated: dict[str, list] = {}           # service day -> its trips, as simulated
    for service in cfg.services:
        trips = list(tt.by_service(service))
        if not trips:
            continue
        warn = [w for r, ln in lines.items()
                for w in headway_warnings(ln, [t for t in trips if r is None or t.route == r],
                                          headways[r])]
        for w in warn[:20]:
            print(f"warning: {service}: {w.message()}", file=sys.stderr)
        if len(warn) > 20:
            print(f"warning: {service}: {len(warn) - 20} more headway warnings (summary.json)", file=sys.stderr)
        # a day with the same trips as one already simulated (Saturday and Sunday in the 2022
        # timetable) is that day's result under its own ids: the simulation is deterministic
        # and its supply starts each day afresh (Supply.begin_day)
        same = next(((s, ids) for s, src in simulated.items()
                     if (ids := same_service(src, trips)) is not None), None)
        if same is not None:
            day = days[same[0]].relabelled(service, same[1])
            if cfg.progress:
                print(f"  {service}: the same trips as {same[0]}, its simulation reused", file=sys.stderr)
        else:
            sim = DaySimulation(None if railway is not None else line, trips, trains_for,
                                SimOptions(tick_s=cfg.tick_s, progress=cfg.progress,
                                           record_series=cfg.record_series, perturbation=pert,
                                           failure_dir=cfg.failure_dir),
                                supply=supply, planner=planner, service_id=service, railway=railway)
            planner = sim.planner                     # plans are shared between the days
            day = sim.run()
            simulated[service] = trips
        day.summary["headway_warnings"] = [w.message() for w in warn]
        day.summary["energy_check_error"] = check_day_balance(day, cfg.tick_s)
        days[service] = day
    if not days:
        raise InputError(f"no trips for the service days {', '.join(cfg.services)}", file=cfg.timetable)
    annual = annualise(days, cfg.year)
    if cfg.tariff:
        from optimise.pricing import price_run
        from optimise.tariffs import load_tariff
        annual["tariff"] = price_run(days, load_tariff(resolve_data_file(cfg.tariff, "tariffs")),
                                     cfg.tick_s, cfg.year)
    return RunResult(cfg, line, days, annual, railway=railway)


class _RouteDay:
    """A service day's trains of one route (what the per-line plots read of a DayResult)."""

    def __init__(self, day: DayResult, route: str) -> None:
        ids = {r["trip_id"] for r in day.trip_rows if r.get("route") == route}
        self.trips = len(ids)
        self.supply_series = day.supply_series
        ser = day.series
        if len(ser.get("time_s", [])):
            keep = np.isin(ser["train"], [k for k, t in enumerate(day.trip_ids) if t in ids])
            self.series = {k: np.asarray(v)[keep] for k, v in ser.items()}
        else:
            self.series = ser


def route_views(res: RunResult) -> dict[str, dict[str, _RouteDay]]:
    """Per route that trips ran on: its service days, with only its trains."""
    routes = sorted({r["route"] for d in res.days.values() for r in d.trip_rows})
    return {rid: {s: _RouteDay(d, rid) for s, d in res.days.items()} for rid in routes}


def write_run_outputs(res: RunResult, out: Path) -> dict:
    """The run's result files in ``out`` (each written atomically); returns the summary."""
    import pandas as pd

    from netsim.foundation.io import write_csv, write_json, write_parquet
    from netsim.report import plot_network, plot_train_graph
    from netsim.report_html import write_run_report
    rows = [r for d in res.days.values() for r in d.stop_rows]
    write_csv(out / "trips.csv", pd.DataFrame(rows))
    write_csv(out / "trip_energy.csv",
              pd.DataFrame([dict(service_id=s, **r) for s, d in res.days.items() for r in d.trip_rows]))
    frames = []
    for s, d in res.days.items():
        if len(d.series.get("time_s", [])):
            f = pd.DataFrame(d.series)
            f.insert(0, "service_id", s)
            f.insert(1, "trip_id", pd.Categorical.from_codes(f.pop("train"), d.trip_ids))
            if res.railway is not None:
                route_of = {r["trip_id"]: r["route"] for r in d.trip_rows}
                f.insert(2, "route", f["trip_id"].map(route_of).astype("category"))
            frames.append(f)
    files = ["trips.csv", "trip_energy.csv"]
    if frames:
        series = pd.concat(frames, ignore_index=True)
        series["service_id"] = series["service_id"].astype("category")
        for c in ("chainage_m", "speed_m_per_s", "power_w", "voltage_v"):
            series[c] = series[c].astype("float32")
        write_parquet(out / "train_series.parquet", series)
        files.append("train_series.parquet")
    if res.railway is None:
        plot_train_graph(res.days, res.line, out / "train_graph.png")
        files.append("train_graph.png")
    else:                       # a train graph (and voltage map) per route, on its own chainage
        for rid, rdays in route_views(res).items():
            name = f"train_graph_{rid}.png"
            plot_train_graph(rdays, res.railway.route(rid).line, out / name, title=f"route {rid}")
            files.append(name)
            if res.config.supply == "network":
                files += plot_network(rdays, res.railway.route(rid).line, out, parts=("voltage",),
                                      heatmap_name=f"voltage_heatmap_{rid}.png", title=f"route {rid}")
    if res.config.supply == "network":
        sup = next(iter(res.days.values())).supply_series     # names as the supply had them
        files += plot_network(res.days, res.line, out, list(sup["substation_name"]),
                              list(sup["wess_name"]),
                              parts=("substation", "wess") if res.railway is not None
                              else ("voltage", "substation", "wess"))
    files += write_run_report(res, out, files)     # report.html: the plots above, embedded
    summary = {
        "timetable": str(res.config.timetable),
        **({"line": res.line.name} if res.railway is None else
           {"railway": res.railway.name, "railway_file": str(res.config.railway), "routes": sorted({r["route"] for d in res.days.values()
                                                           for r in d.trip_rows})}),
        "supply": res.config.supply,
        "tick_s": res.config.tick_s,
        "service_days": {s: d.summary for s, d in res.days.items()},
        "annual": res.annual,
        "files": files,
    }
    summary.update(res.summary)
    write_json(out / "summary.json", summary)
    return summary
