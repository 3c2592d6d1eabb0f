"""``netsim profile``: one train between two stations (speed, forces, energy)."""

from __future__ import annotations

import pandas as pd

from netsim.commands._common import load_line_arg, load_train
from netsim.foundation.io import prepare_out_dir, write_csv, write_json
from netsim.driving import (CONTROLS, DEFAULT_DT_S, SCENARIOS, coast_for_running_time,
                            kim_chien_plan, run_profile, scenario_plan)
from netsim.foundation.errors import InputError
from netsim.report import plot_profile, table
from netsim.tps import DrivingPlan, StallError
from netsim.foundation.units import KMH_M_PER_S

CSV_COLUMNS = ["time_s", "position_m", "speed_m_per_s", "acceleration_m_per_s2", "regime",
               "tractive_force_n", "braking_force_n", "electric_braking_force_n", "resistance_n",
               "grade_permille", "power_w", "energy_kwh"]


def add_profile_args(p, *, out_required: bool = True) -> None:
    p.add_argument("--line", required=True, help="line file or name in data/lines (e.g. jamaica_eny)")
    p.add_argument("--vehicle", required=True, help="vehicle file or name in data/vehicles (e.g. m7_10car)")
    p.add_argument("--from", dest="origin", help="origin station code (default: first station)")
    p.add_argument("--to", dest="destination", help="destination station code (default: last station)")
    p.add_argument("--load", default="peak", help="load level of the vehicle file (peak, offpeak)")
    p.add_argument("--dt-s", type=float, default=DEFAULT_DT_S, help=f"tick [s] (default {DEFAULT_DT_S})")
    p.add_argument("--out", required=out_required, help="output directory")


def register(sub) -> None:
    p = sub.add_parser("profile", help="simulate one train between two stations")
    add_profile_args(p)
    p.add_argument("--scenario", choices=SCENARIOS,
                   help="Allen (2022): I flat-out, II coasting for --running-time-s, III flat-out + regeneration")
    p.add_argument("--control", choices=CONTROLS, help="Kim & Chien (2010) train control of Table 1")
    p.add_argument("--alignment", choices=("level", "convex", "concave"),
                   help="alignment type for --control (default: from the line's mid-point elevation)")
    p.add_argument("--running-time-s", type=float, help="running time to meet by coasting [s]")
    p.add_argument("--coast-start-m", type=float, help="start coasting at this distance from the origin [m]")
    p.add_argument("--coast-end-speed-kmh", type=float, help="coasting-termination speed (braking starts) [km/h]")
    p.add_argument("--coast1-speed-kmh", type=float, help="1st coasting speed V_c1 for --control [km/h]")
    p.add_argument("--max-speed-kmh", type=float, help="maximum operating speed V_M [km/h]")
    p.add_argument("--no-regen", action="store_true", help="friction brakes only")
    p.set_defaults(func=_run)


def _positive(value, name):
    if value is not None and not value > 0:
        raise InputError("must be positive", where=name)


def _alignment_of(path) -> str:
    mid = path.elevation_m(path.length_m / 2) - 0.5 * (path.elevation_m(0) + path.elevation_m(path.length_m))
    if mid < -0.5:
        return "convex"
    if mid > 0.5:
        return "concave"
    return "level"


def compute(args):
    for name in ("dt_s", "running_time_s", "max_speed_kmh", "coast_end_speed_kmh", "coast1_speed_kmh"):
        _positive(getattr(args, name, None), "--" + name.replace("_", "-"))
    if args.coast_start_m is not None and args.coast_start_m < 0:
        raise InputError("must not be negative", where="--coast-start-m")
    line = load_line_arg(args.line)
    veh, tp = load_train(args.vehicle, args.load)
    origin = args.origin or line.codes[0]
    dest = args.destination or line.codes[-1]
    path = line.path(origin, dest)
    vmax = args.max_speed_kmh * KMH_M_PER_S if args.max_speed_kmh else float("inf")
    regen = not args.no_regen
    if args.scenario and args.control:
        raise InputError("give --scenario or --control, not both", where="--control")
    try:
        if args.scenario:
            return scenario_plan(args.scenario, tp, path, running_time_s=args.running_time_s,
                                 max_speed_m_per_s=vmax, dt_s=args.dt_s), line, path
        if args.control:
            align = args.alignment or _alignment_of(path)
            plan = kim_chien_plan(args.control, align,
                                  v_m=vmax if args.max_speed_kmh else 105 * KMH_M_PER_S,
                                  v_c1=args.coast1_speed_kmh * KMH_M_PER_S if args.coast1_speed_kmh else None,
                                  coast2_start_m=args.coast_start_m if args.coast_start_m is not None else 1828.0,
                                  regen=regen and tp.regen_max_power_w > 0)
            return run_profile(tp, path, plan, args.dt_s), line, path
        if args.running_time_s is not None and args.coast_start_m is None and args.coast_end_speed_kmh is None:
            return coast_for_running_time(tp, path, args.running_time_s, max_speed_m_per_s=vmax,
                                          regen=regen, dt_s=args.dt_s), line, path
        plan = DrivingPlan(vmax, coast_start_m=args.coast_start_m,
                           coast_end_speed_m_per_s=(args.coast_end_speed_kmh * KMH_M_PER_S
                                                    if args.coast_end_speed_kmh else None),
                           regen=regen, label="coasting" if (args.coast_start_m is not None or
                                                             args.coast_end_speed_kmh) else "flat-out")
        return run_profile(tp, path, plan, args.dt_s), line, path
    except StallError as e:
        raise InputError(str(e), where="plan") from None


def write_outputs(res, out_dir, extra: dict | None = None) -> dict:
    arrays = res.arrays()
    frame = pd.DataFrame({c: arrays[c] for c in CSV_COLUMNS})
    summary = res.summary()
    if extra:
        summary.update(extra)
    write_csv(out_dir / "profile.csv", frame)
    title = (f"{res.path.origin} - {res.path.destination}, {res.train.name} ({res.train.load}), "
             f"{res.plan.label or 'plan'}: {summary['running_time_s']:.1f} s, "
             f"{summary['net_energy_kwh']:.1f} kWh")
    plot_profile(arrays, title, out_dir / "profile.png")
    write_json(out_dir / "summary.json", summary)
    return summary


def print_summary(summary: dict, out_dir) -> None:
    rows = [("running time [s]", summary["running_time_s"]),
            ("distance [m]", summary["distance_m"]),
            ("max speed [km/h]", summary["max_speed_m_per_s"] * 3.6),
            ("traction energy [kWh]", summary["traction_energy_kwh"]),
            ("regenerated energy [kWh]", summary["regenerated_energy_kwh"]),
            ("auxiliary energy [kWh]", summary["auxiliary_energy_kwh"]),
            ("net energy [kWh]", summary["net_energy_kwh"]),
            ("stop error [m]", summary["stop_error_m"])]
    print(table(rows, f"{summary['line_path']}  {summary['plan']['label']}"))
    if summary.get("note"):
        print(f"  note: {summary['note']}")
    print(f"  wrote {out_dir}/profile.csv, summary.json, profile.png")


def _run(args) -> int:
    res, line, path = compute(args)
    out = prepare_out_dir(args.out)
    summary = write_outputs(res, out)
    print_summary(summary, out)
    return 0
