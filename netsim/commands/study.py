"""``netsim study NAME --out DIR``: the seeds' speed-profile analyses as CSV + PNG.

Names: table5_2, table5_3, fig5_6, fig5_8, fig5_9 (Allen 2022), fig8, fig9, fig10 (Kim & Chien
2010). See docs/validation.md for the comparison with the published values.
"""

from __future__ import annotations

import math

from netsim.foundation.io import OutputFolder, write_csv

NAMES = ("table5_2", "table5_3", "fig5_6", "fig5_8", "fig5_9", "fig8", "fig9", "fig10")


def register(sub) -> None:
    p = sub.add_parser("study", help="reproduce a seed analysis (CSV + PNG)",
                       description="Reproduce one of the seeds' speed-profile analyses.")
    p.add_argument("name", choices=NAMES, help="the study")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--running-time-s", type=float,
                   help="running time for table5_2 / fig5_6 / fig5_8 / fig5_9 (default 400 s, 001 scheduled) "
                        "or the golden run of fig8 (default 170 s)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from netsim.foundation.errors import InputError
    from netsim.studies import STUDIES, plot_study
    kw = {}
    if args.running_time_s is not None:
        if not (args.running_time_s > 0 and math.isfinite(args.running_time_s)):
            raise InputError("must be a positive number of seconds", where="--running-time-s")
        if args.name in ("table5_2", "fig5_6", "fig5_8", "fig5_9"):
            kw["running_time_s"] = args.running_time_s
        elif args.name == "fig8":
            kw["golden_time_s"] = args.running_time_s
        else:
            raise InputError(f"{args.name} sweeps its own times", where="--running-time-s")
    folder = OutputFolder.check(args.out, command=f"netsim study {args.name}")
    df = STUDIES[args.name](**kw)
    with folder.writing() as tmp:
        write_csv(tmp / f"{args.name}.csv", df)
        plot_study(args.name, df, tmp / f"{args.name}.png")
    out = folder.path
    print(df.to_string(index=False, float_format=lambda x: f"{x:.2f}"))
    print(f"  wrote {out}/{args.name}.csv, {args.name}.png")
    return 0
