"""One train between two stations (orchestration for ``netsim profile`` and
``netsim optimise profile``): load the line and vehicle, build the plan the options ask for, run
the kernel (or the optimiser), and write ``profile.csv``, ``summary.json`` and ``profile.png``.

Library use::

    from netsim.single_train import ProfileRequest, run_single_profile, write_profile_outputs
    res = run_single_profile(ProfileRequest(line="babylon", vehicle="m7_10car",
                                            origin="JAM", destination="LYN", scenario="I"))
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from netsim.driving import (DEFAULT_DT_S, coast_for_running_time, flat_out_run, kim_chien_plan,
                            run_profile, scenario_plan)
from netsim.foundation.errors import EnergyBalanceError, InputError, RunningTimeError
from netsim.foundation.io import OutputFolder, write_csv, write_json
from netsim.foundation.schema import check_tick_s
from netsim.foundation.paths import resolve_data_file
from netsim.foundation.units import KMH_M_PER_S
from netsim.line import load_line
from netsim.report import plot_profile
from netsim.tps import DrivingPlan, StallError
from netsim.vehicle import load_vehicle, train_params

CSV_COLUMNS = ["time_s", "position_m", "speed_m_per_s", "acceleration_m_per_s2", "regime",
               "tractive_force_n", "braking_force_n", "electric_braking_force_n", "resistance_n",
               "grade_permille", "power_w", "energy_kwh"]


@dataclass
class ProfileRequest:
    """What ``netsim profile`` asks for (speeds in km/h and distances in m, as on the command line)."""
    line: str
    vehicle: str
    origin: str | None = None              # default: the line's first station
    destination: str | None = None         # default: the line's last station
    load: str = "peak"
    dt_s: float = DEFAULT_DT_S
    scenario: str | None = None            # Allen (2022) I, II, III
    control: str | None = None             # Kim & Chien (2010) TC1-TC3
    alignment: str | None = None           # level, convex, concave (default: from the line)
    running_time_s: float | None = None
    coast_start_m: float | None = None
    coast_end_speed_kmh: float | None = None
    coast1_speed_kmh: float | None = None
    max_speed_kmh: float | None = None
    regen: bool = True


def load_train(vehicle: str, load: str):
    """(VehicleFile, TrainParams) from a vehicle file name or path."""
    vpath = resolve_data_file(vehicle, "vehicles")
    veh = load_vehicle(vpath)
    return veh, train_params(veh, load, file=vpath)


def load_path(line_name: str, origin: str | None, destination: str | None):
    """(Line, Path) between two station codes (default: the whole line)."""
    line = load_line(resolve_data_file(line_name, "lines"))
    return line, line.path(origin or line.codes[0], destination or line.codes[-1])


def _alignment_of(path) -> str:
    mid = path.elevation_m(path.length_m / 2) - 0.5 * (path.elevation_m(0) + path.elevation_m(path.length_m))
    if mid < -0.5:
        return "convex"
    if mid > 0.5:
        return "concave"
    return "level"


#: a mechanical ledger that does not close to 0.1 % is an error (as a run's, netsim.runner)
BALANCE_TOLERANCE = 1e-3


def running_time_tolerance_s(dt_s: float) -> float:
    """How far a run may miss the running time asked for [s]: one tick, at least 0.5 s (the
    plans are fitted on the kernel's own tick grid)."""
    return max(dt_s, 0.5)


def _check(req: ProfileRequest) -> None:
    check_tick_s(req.dt_s, "--dt-s")
    for name in ("running_time_s", "max_speed_kmh", "coast_end_speed_kmh", "coast1_speed_kmh"):
        value = getattr(req, name)
        if value is not None and not (value > 0 and math.isfinite(value)):
            raise InputError(f"expected a positive finite number, got {value!r}",
                             where="--" + name.replace("_", "-"))
    if req.coast_start_m is not None and not (req.coast_start_m >= 0 and math.isfinite(req.coast_start_m)):
        raise InputError(f"expected a finite distance >= 0, got {req.coast_start_m!r}",
                         where="--coast-start-m")
    if req.scenario and req.control:
        raise InputError("give --scenario or --control, not both", where="--control")


def check_profile_result(res, running_time_s: float | None = None) -> None:
    """The run's own checks: its mechanical ledger closes (EnergyBalanceError if not) and it
    meets ``running_time_s`` within :func:`running_time_tolerance_s` (RunningTimeError)."""
    s = res.summary()
    err = s["mechanical"]["energy_balance_error"]
    if not abs(err) <= BALANCE_TOLERANCE:
        raise EnergyBalanceError(f"{s['line_path']}: the mechanical energy ledger does not close "
                                 f"(relative error {err:.3g} > {BALANCE_TOLERANCE:g}); a smaller "
                                 f"--dt-s than {s['dt_s']:g} s may help")
    if running_time_s is not None:
        tol = running_time_tolerance_s(s["dt_s"])
        if s["running_time_s"] > running_time_s + tol:
            raise RunningTimeError(f"{s['line_path']}: the running time {running_time_s:g} s cannot "
                                   f"be met: the fastest run takes {s['running_time_s']:.1f} s "
                                   f"(tolerance {tol:g} s)")


def run_single_profile(req: ProfileRequest):
    """Run the plan ``req`` describes and check it (:func:`check_profile_result`); returns the
    kernel's ProfileResult."""
    _check(req)
    _, path = load_path(req.line, req.origin, req.destination)
    _, tp = load_train(req.vehicle, req.load)
    res = _run_plan(req, path, tp)
    aims_at_time = req.scenario == "II" or (not req.scenario and not req.control
                                            and req.coast_start_m is None
                                            and req.coast_end_speed_kmh is None)
    check_profile_result(res, req.running_time_s if aims_at_time else None)
    return res


def profile_to_folder(req: ProfileRequest, out: str | Path):
    """``netsim profile``: check ``out`` and the request, run, write the folder in one step.
    Returns (ProfileResult, summary, folder)."""
    folder = OutputFolder.check(out, command="netsim profile")
    res = run_single_profile(req)
    with folder.writing() as tmp:
        summary = write_profile_outputs(res, tmp)
    return res, summary, folder.path


GA_SEED_RANGE = (0, 2**32 - 1)      # numpy's SeedSequence takes non-negative integers


def optimise_to_folder(req: "OptimiseRequest", out: str | Path):
    """``netsim optimise profile``: check ``out``, the tick and the GA seed, optimise
    (:func:`optimise_single_profile`), check the re-simulated run's ledger, write the folder in
    one step. Returns (OptimisedProfile, summary, folder)."""
    folder = OutputFolder.check(out, command="netsim optimise profile")
    check_tick_s(req.dt_s, "--dt-s")
    lo, hi = GA_SEED_RANGE
    if not lo <= req.seed <= hi:
        raise InputError(f"expected a whole number from {lo} to {hi}, got {req.seed}", where="--seed")
    T = req.running_time_s
    if not (T > 0 and math.isfinite(T)):
        raise InputError(f"expected a positive number of seconds, got {T!r}", where="--running-time-s")
    if not 0.0 <= req.regen_receptivity <= 1.0:
        raise InputError(f"expected a share between 0 and 1, got {req.regen_receptivity!r}",
                         where="--regen-receptivity")
    _, path = load_path(req.line, req.origin, req.destination)
    _, tp = load_train(req.vehicle, req.load)
    fastest = flat_out_run(tp, path, dt_s=req.dt_s).running_time_s
    if T < fastest - running_time_tolerance_s(req.dt_s):
        raise InputError(f"{T:g} s is shorter than the fastest (flat-out) run {path.origin}-"
                         f"{path.destination}, {fastest:.1f} s: no profile can meet it",
                         where="--running-time-s")
    try:
        opt, extra = optimise_single_profile(req)
    except OptimiserFailed as err:           # the best plan found, named as such, not a result
        with folder.writing() as tmp:
            write_best_found(err, tmp)
        err.folder = folder.path
        raise
    check_profile_result(opt.result, T)
    with folder.writing() as tmp:
        summary = write_profile_outputs(opt.result, tmp, extra)
    return opt, summary, folder.path


def _run_plan(req: ProfileRequest, path, tp):
    vmax = req.max_speed_kmh * KMH_M_PER_S if req.max_speed_kmh else float("inf")
    try:
        if req.scenario:
            return scenario_plan(req.scenario, tp, path, running_time_s=req.running_time_s,
                                 max_speed_m_per_s=vmax, dt_s=req.dt_s)
        if req.control:
            plan = kim_chien_plan(req.control, req.alignment or _alignment_of(path),
                                  v_m=vmax if req.max_speed_kmh else 105 * KMH_M_PER_S,
                                  v_c1=req.coast1_speed_kmh * KMH_M_PER_S if req.coast1_speed_kmh else None,
                                  coast2_start_m=req.coast_start_m if req.coast_start_m is not None else 1828.0,
                                  regen=req.regen and tp.regen_max_power_w > 0)
            return run_profile(tp, path, plan, req.dt_s)
        if req.running_time_s is not None and req.coast_start_m is None and req.coast_end_speed_kmh is None:
            return coast_for_running_time(tp, path, req.running_time_s, max_speed_m_per_s=vmax,
                                          regen=req.regen, dt_s=req.dt_s)
        coasting = req.coast_start_m is not None or bool(req.coast_end_speed_kmh)
        plan = DrivingPlan(vmax, coast_start_m=req.coast_start_m,
                           coast_end_speed_m_per_s=(req.coast_end_speed_kmh * KMH_M_PER_S
                                                    if req.coast_end_speed_kmh else None),
                           regen=req.regen, label="coasting" if coasting else "flat-out")
        return run_profile(tp, path, plan, req.dt_s)
    except StallError as e:
        raise InputError(str(e), where="plan") from None


@dataclass
class OptimiseRequest:
    """What ``netsim optimise profile`` asks for."""
    line: str
    vehicle: str
    running_time_s: float
    origin: str | None = None
    destination: str | None = None
    load: str = "peak"
    regen_receptivity: float = 0.0
    method: str = "dp"
    step_m: float | None = None
    dv_m_per_s: float | None = None
    seed: int = 2022
    dt_s: float = DEFAULT_DT_S


def optimise_single_profile(req: OptimiseRequest):
    """The minimum-energy profile (DP or the seed's GA); returns (OptimisedProfile, extra summary)."""
    from optimise.profiles import GAConfig, Resolution, optimise_profile
    T = req.running_time_s
    if not (T > 0 and math.isfinite(T)):
        raise InputError("must be a positive number of seconds", where="--running-time-s")
    if not 0.0 <= req.regen_receptivity <= 1.0:
        raise InputError("must be between 0 and 1", where="--regen-receptivity")
    if not req.dt_s > 0:
        raise InputError("must be positive", where="--dt-s")
    res_kw = {}
    for name in ("step_m", "dv_m_per_s"):
        v = getattr(req, name)
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise InputError("must be positive", where="--" + name.replace("_", "-"))
        if v:
            res_kw[name] = v
    _, path = load_path(req.line, req.origin, req.destination)
    _, tp = load_train(req.vehicle, req.load)
    try:
        opt = optimise_profile(tp, path, T, req.regen_receptivity, method=req.method,
                               resolution=Resolution(**res_kw), ga_config=GAConfig(seed=req.seed),
                               dt_s=req.dt_s)
    except RuntimeError as e:
        raise InputError(str(e), where="optimiser") from None
    extra = opt.extra()
    extra["resolution"] = opt.info.get("resolution") if req.method == "dp" else {
        "ga_bits_per_variable": opt.info["config"]["bits"], "dt_s": req.dt_s}
    if not opt.ok:
        raise OptimiserFailed(opt, extra)
    return opt, extra


class OptimiserFailed(RuntimeError):
    """The optimiser's best plan misses the running time or did not converge (exit 1): not a
    result. ``opt`` and ``extra`` are the best plan found, for :func:`write_best_found`."""

    def __init__(self, opt, extra: dict) -> None:
        super().__init__(f"{opt.status.replace('_', ' ')}: {opt.problem}")
        self.opt, self.extra = opt, extra


BEST_FOUND_PREFIX = "best_found_"


def write_best_found(err: OptimiserFailed, out_dir: Path) -> dict[str, Any]:
    """The best plan of a failed optimisation, written as ``best_found_profile.csv``,
    ``best_found_summary.json`` and ``best_found_profile.png`` (never under the result names);
    a result of an earlier run in ``out_dir`` is removed so that it cannot be mistaken for
    this one's."""
    for name in ("profile.csv", "summary.json", "profile.png"):
        (Path(out_dir) / name).unlink(missing_ok=True)
    extra = dict(err.extra, best_found_not_a_result=True)
    return write_profile_outputs(err.opt.result, out_dir, extra, prefix=BEST_FOUND_PREFIX)


def write_profile_outputs(res, out_dir: Path, extra: dict | None = None, *,
                          prefix: str = "") -> dict[str, Any]:
    """``profile.csv``, ``profile.png`` and ``summary.json`` of one run (names after
    ``prefix``); returns the summary."""
    arrays = res.arrays()
    frame = pd.DataFrame({c: arrays[c] for c in CSV_COLUMNS})
    summary = res.summary()
    if extra:
        summary.update(extra)
    write_csv(out_dir / f"{prefix}profile.csv", frame)
    title = (f"{res.path.origin} - {res.path.destination}, {res.train.name} ({res.train.load}), "
             f"{res.plan.label or 'plan'}: {summary['running_time_s']:.1f} s, "
             f"{summary['net_energy_kwh']:.1f} kWh")
    plot_profile(arrays, title, out_dir / f"{prefix}profile.png",
                 limit=(np.asarray(res.path.limit_s), np.asarray(res.path.limit_m_per_s)))
    write_json(out_dir / f"{prefix}summary.json", summary)
    return summary
