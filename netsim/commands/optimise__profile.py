"""``netsim optimise profile``: the minimum-energy speed profile for a running time.

Same outputs as ``netsim profile`` (profile.csv, summary.json, profile.png) plus, in
summary.json, ``method``, the resolution and the optimiser's own figures (DP: lambda and its
iterations, DP-predicted vs re-simulated energy; GA: best per generation).
"""

from __future__ import annotations

import math

from netsim.commands._common import load_line_arg, load_train
from netsim.foundation.io import prepare_out_dir
from netsim.commands.profile import add_profile_args, print_summary, write_outputs
from netsim.foundation.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("profile", help="energy-optimal speed profile for a running time (DP or the seed's GA)",
                       description="Minimum net energy (traction minus useful regeneration) between two "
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
    from optimise.profiles import GAConfig, Resolution, optimise_profile
    T = args.running_time_s
    if not (T > 0 and math.isfinite(T)):
        raise InputError("must be a positive number of seconds", where="--running-time-s")
    rec = args.regen_receptivity
    if not 0.0 <= rec <= 1.0:
        raise InputError("must be between 0 and 1", where="--regen-receptivity")
    if not args.dt_s > 0:
        raise InputError("must be positive", where="--dt-s")
    for name in ("step_m", "dv_m_per_s"):
        v = getattr(args, name)
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise InputError("must be positive", where="--" + name.replace("_", "-"))
    res_kw = {}
    if args.step_m:
        res_kw["step_m"] = args.step_m
    if args.dv_m_per_s:
        res_kw["dv_m_per_s"] = args.dv_m_per_s
    line = load_line_arg(args.line)
    _, tp = load_train(args.vehicle, args.load)
    path = line.path(args.origin or line.codes[0], args.destination or line.codes[-1])
    try:
        opt = optimise_profile(tp, path, T, rec, method=args.method, resolution=Resolution(**res_kw),
                               ga_config=GAConfig(seed=args.seed), dt_s=args.dt_s)
    except RuntimeError as e:
        raise InputError(str(e), where="optimiser") from None
    out = prepare_out_dir(args.out)
    extra = opt.extra()
    extra["resolution"] = opt.info.get("resolution") if args.method == "dp" else {
        "ga_bits_per_variable": opt.info["config"]["bits"], "dt_s": args.dt_s}
    summary = write_outputs(opt.result, out, extra)
    print_summary(summary, out)
    print(f"  method {opt.method}: net energy (traction - {rec:g} x regenerated) "
          f"{opt.net_energy_kwh:.2f} kWh in {opt.running_time_s:.1f} s (allowed {T:.1f} s)")
    return 0
