"""``netsim profile``: one train between two stations (speed, forces, energy)."""

from __future__ import annotations

from netsim.driving import CONTROLS, DEFAULT_DT_S, SCENARIOS
from netsim.report import table
from netsim.single_train import ProfileRequest, profile_to_folder


def add_profile_args(p, *, out_required: bool = True) -> None:
    p.add_argument("--line", required=True, help="line file or name in data/lines (e.g. jamaica_eny)")
    p.add_argument("--vehicle", required=True, help="vehicle file or name in data/vehicles (e.g. m7_10car)")
    p.add_argument("--from", dest="origin", help="origin station code (default: first station)")
    p.add_argument("--to", dest="destination", help="destination station code (default: last station)")
    p.add_argument("--load", default="peak", help="load level of the vehicle file (peak, offpeak)")
    p.add_argument("--dt-s", "--dt", dest="dt_s", type=float, default=DEFAULT_DT_S,
                   help=f"tick [s] (default {DEFAULT_DT_S}; --dt is an old spelling)")
    p.add_argument("--out", required=out_required,
                   help="output folder (replaced in one step at the end; refused if it holds "
                        "files netsim did not write)")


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
    req = ProfileRequest(line=args.line, vehicle=args.vehicle, origin=args.origin,
                         destination=args.destination, load=args.load, dt_s=args.dt_s,
                         scenario=args.scenario, control=args.control, alignment=args.alignment,
                         running_time_s=args.running_time_s, coast_start_m=args.coast_start_m,
                         coast_end_speed_kmh=args.coast_end_speed_kmh,
                         coast1_speed_kmh=args.coast1_speed_kmh, max_speed_kmh=args.max_speed_kmh,
                         regen=not args.no_regen)
    _, summary, out = profile_to_folder(req, args.out)
    print_summary(summary, out)
    return 0
