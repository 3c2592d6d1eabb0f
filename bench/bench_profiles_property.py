"""Benchmark: the optimiser's property sweep over generated trains and lines (issue #14).

Run from the repository root: python bench/bench_profiles_property.py [N_CASES] [FIRST_SEED]
(default 200 cases from seed 1000). Each case is a seeded random vehicle and line
(optimise/profiles/cases.py: 0.8-5 km, grades to +-40 permille, 1-4 speed pieces, 60-160 km/h
trains of 5-25 W/kg, electric brakes weaker than the comfort deceleration or none), a running
time of 1.02-1.5 x its flat-out time and a receptivity of 0, 0.5 or 1 (both drawn from the
seed). Checked (optimise/profiles/property.py): the DP meets T, is no worse than the best
coasting-only plan and the GA (where the GA's answer meets T by the rule the DP's is held to), and is
within 1 % of the DP on a grid twice as fine (not dearer than its on-time plan by more than 1 %;
the cases where the 2x grid's plan is the dearer one are counted and reported, not failed). Prints one
line per case (progress), the failures and the worst gaps; exit 1 if any case fails.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from optimise.profiles.property import check_case  # noqa: E402


def main() -> int:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    first = int(sys.argv[2]) if len(sys.argv) > 2 else 1000
    rows, t0 = [], time.perf_counter()
    for k, seed in enumerate(range(first, first + n)):
        rng = np.random.default_rng([seed, 14])
        factor = float(rng.uniform(1.02, 1.5))
        rec = float(rng.choice([0.0, 0.5, 1.0]))
        try:
            r = check_case(seed, factor, rec)
        except Exception as e:          # a crash is a failure of the case, reported, not hidden
            print(f"[{k + 1}/{n}] seed {seed}: ERROR {type(e).__name__}: {e}", flush=True)
            rows.append((seed, None, f"{type(e).__name__}: {e}"))
            continue
        rows.append((seed, r, "; ".join(r.failures)))
        print(f"[{k + 1}/{n}] {r.describe}, T {r.running_time_s:.1f} s ({factor:.2f} x), rec {rec:g}: "
              f"DP {r.dp_kwh:.3f} kWh in {r.dp_time_s:.1f} s [{r.dp_status}], coast {r.coast_kwh:.3f}, "
              f"GA {r.ga_kwh:.3f}, fine {r.fine_kwh:.3f}, DP {r.solve_s:.1f} s"
              + (f"  FAIL: {'; '.join(r.failures)}" if r.failures else ""), flush=True)
    ok = [r for _, r, _ in rows if r is not None]
    failed = [(s, msg) for s, r, msg in rows if msg]
    print(f"\n{len(rows)} cases in {time.perf_counter() - t0:.0f} s; {len(failed)} failed")
    for s, msg in failed:
        print(f"  seed {s}: {msg}")
    if ok:
        w = max(ok, key=lambda r: r.gap_coast)
        print(f"worst DP vs coasting: {w.gap_coast:+.3%} (seed {w.seed})  (> 0: the DP dearer)")
        with_ga = [r for r in ok if not np.isnan(r.gap_ga)]
        if with_ga:
            w = max(with_ga, key=lambda r: r.gap_ga)
            print(f"worst DP vs GA:       {w.gap_ga:+.3%} (seed {w.seed}; the GA compared, its answer in "
                  f"the DP's window or fitted into it, in {len(with_ga)} of {len(ok)} cases)")
        early = [r for r in ok if np.isnan(r.gap_ga) and not np.isnan(r.gap_ga_any)]
        if early:           # not a check: the DP may not return a plan that early (ga_meets_time)
            w = max(early, key=lambda r: r.gap_ga_any)
            print(f"  the GA's answer too early for the DP's window and no V_c puts it there in {len(early)} cases; "
                  f"{sum(r.gap_ga_any > 1e-3 for r in early)} of them cheaper than the DP "
                  f"(worst {w.gap_ga_any:+.3%}, seed {w.seed}, {w.running_time_s - w.ga_time_s:.2f} s early)")
        w = max(ok, key=lambda r: r.gap_fine)
        print(f"worst DP vs 2x grid:  {w.gap_fine:+.3%} (seed {w.seed})  (> 0: the default grid dearer; the check)")
        short = [r for r in ok if r.fine_shortfall]
        w = min(ok, key=lambda r: r.gap_fine)
        print(f"  the 2x grid dearer than the default by more than 1 % (its shortfall, not a check): "
              f"{len(short)} cases; most {w.gap_fine:+.3%} (seed {w.seed})")
        print(f"time: {sum(r.dp_status == 'ok' for r in ok)} of {len(ok)} on time (status ok)")
        print(f"median DP vs coasting: {np.median([r.gap_coast for r in ok]):+.2%}; "
              f"slowest DP: {max(r.solve_s for r in ok):.1f} s")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
