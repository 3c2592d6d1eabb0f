"""Benchmark: a 4-scenario headway sweep of the Babylon weekday, in parallel on a local Dask
cluster and one after another, in one run (issue #12).

Run: python bench/bench_whatif.py [OUT_DIR] [--workers N] [--headways 6,8,10,12] [--cold | --plan-cache DIR]
Target: a parallel speed-up of at least 1.6 on this 2-core machine (both times reported).

Both timed legs start without stored results (each its own study folder) and share one plan
cache that an untimed warm-up sweep has filled, as a user's cache is after the first sweep:
late trains ask for plans of shorter running times than the bundled ones, and a cold cache
would time the DP (which a serial leg, running second, would find cached) instead of the
sweep. ``--cold`` skips the warm-up and gives each leg its own empty cache. The parallel leg's
time includes starting and closing the cluster. The two scenarios.csv must be identical.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from netsim.whatif.studies import RunOptions, SweepOptions, headway_study  # noqa: E402

TIMETABLE = "timetables/babylon_2022.csv"


def leg(out: Path, workers: int, headways: list[float], cache: str | None = None) -> float:
    cache = cache or tempfile.mkdtemp(prefix="netsim-bench-plans-")
    t0 = time.perf_counter()
    res = headway_study(TIMETABLE, SweepOptions(str(out), workers=workers, progress=True),
                        peak_headways_min=headways, opts=RunOptions(plan_cache_dir=cache))
    wall = time.perf_counter() - t0
    assert len(res.sweep.computed) == len(headways), "a leg reused stored results"
    print("  each scenario where it ran: " + ", ".join(f"{k} {v:.1f} s" for k, v in res.sweep.task_s.items())
          + f"; sum {sum(res.sweep.task_s.values()):.1f} s", flush=True)
    return wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out", nargs="?", default=None)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--headways", default="6,8,10,12")
    ap.add_argument("--cold", action="store_true", help="no warm-up: each leg its own empty plan cache")
    ap.add_argument("--plan-cache", default=None, metavar="DIR",
                    help="a plan cache a previous run of this benchmark filled (skips the warm-up)")
    a = ap.parse_args()
    headways = [float(x) for x in a.headways.split(",")]
    root = Path(a.out or tempfile.mkdtemp(prefix="netsim-bench-whatif-"))
    print(f"headway sweep of the Babylon weekday: peak headways {headways} min, "
          f"{a.workers} workers, {os.cpu_count()} cores", flush=True)
    cache = a.plan_cache
    if not a.cold and cache is None:
        cache = str(root / "plan-cache")
        t_warm = leg(root / "warm-up", 0, headways, cache)
        print(f"warm-up (serial, fills the plan cache; not timed for the speed-up): {t_warm:.1f} s", flush=True)
    t_par = leg(root / "parallel", a.workers, headways, cache)
    print(f"parallel ({a.workers} Dask workers): {t_par:.1f} s", flush=True)
    t_ser = leg(root / "serial", 0, headways, cache)
    print(f"serial (one after another):  {t_ser:.1f} s", flush=True)
    same = (root / "parallel" / "scenarios.csv").read_bytes() == (root / "serial" / "scenarios.csv").read_bytes()
    print(f"speed-up {t_ser / t_par:.2f} (target >= 1.6); scenarios.csv identical: {same}")
    print(f"study folders: {root}")
    import pandas as pd
    tab = pd.read_csv(root / "serial" / "scenarios.csv")
    cols = ["scenario", "trips", "substation_energy_kwh", "substation_peak_15min_kw",
            "energy_cost_usd_per_year", "receptivity", "regen_burnt_kwh", "min_train_voltage_v",
            "curtailed_traction_train_s", "mean_delay_s", "max_delay_s", "signal_wait_train_s",
            "min_scheduled_headway_s"]
    print(tab[cols].to_string(index=False))
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
