"""``netsim optimise profile``: the minimum-energy speed profile for a running time.

Same outputs as ``netsim profile`` (profile.csv, summary.json, profile.png) plus, in
summary.json, ``method``, the resolution and the optimiser's own figures (DP: lambda and its
iterations, DP-predicted vs re-simulated energy; GA: best per generation).

A running time shorter than flat-out, a run that misses it (late, or early by more than 0.5 s
when more time would save energy) or a non-converged optimiser is an error: exit 1, the best
plan found written as ``best_found_*`` files, never as the result.
"""

from __future__ import annotations

import sys

from netsim.commands.profile import add_profile_args, print_summary
from netsim.single_train import BEST_FOUND_PREFIX, OptimiseRequest, OptimiserFailed, optimise_to_folder


def register(sub) -> None:
    p = sub.add_parser("profile", help="energy-optimal speed profile for a running time (DP or the seed's GA)",
                       description="Minimum energy objective (traction minus the useful share of regeneration) between two "
                                   "stations within a running time.")
    add_profile_args(p)
    p.add_argument("--running-time-s", type=float, required=True, help="running time to meet [s]")
    p.add_argument("--regen-receptivity", type=float, default=0.0,
                   help="share of the regenerated energy that is useful, 0..1 (0: no receiver; default 0)")
    p.add_argument("--method", choices=("dp", "ga"), default="dp",
                   help="dp: dynamic programming (default); ga: the seed's two-parameter genetic algorithm")
    p.add_argument("--step-m", type=float, help="DP stage length [m] (default 20)")
    p.add_argument("--dv-m-per-s", type=float, help="DP speed step [m/s] (default 0.1)")
    p.add_argument("--seed", type=int, default=2022, help="GA random seed (default 2022)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    req = OptimiseRequest(line=args.line, vehicle=args.vehicle, running_time_s=args.running_time_s,
                          origin=args.origin, destination=args.destination, load=args.load,
                          regen_receptivity=args.regen_receptivity, method=args.method,
                          step_m=args.step_m, dv_m_per_s=args.dv_m_per_s, seed=args.seed,
                          dt_s=args.dt_s)
    try:
        opt, summary, out = optimise_to_folder(req, args.out)
    except OptimiserFailed as err:
        print(f"netsim optimise profile: error: {err}; the best plan found is in {err.folder}/"
              f"{BEST_FOUND_PREFIX}profile.csv, {BEST_FOUND_PREFIX}summary.json (not a result)",
              file=sys.stderr)
        return 1
    print_summary(summary, out)
    print(f"  method {opt.method}: objective (traction - {req.regen_receptivity:g} x regenerated, not net energy) "
          f"{opt.net_energy_kwh:.2f} kWh in {opt.running_time_s:.1f} s (allowed {req.running_time_s:.1f} s)")
    return 0
