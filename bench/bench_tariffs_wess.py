"""Benchmark: tariff pricing of simulated ticks and the paper-mode WESS MILP.

Run: python bench/bench_tariffs_wess.py
Targets (issue #6): pricing must not matter next to the simulation, i.e. a day of 1 s ticks
(86,400) priced in well under 0.1 s; the paper MILP and its 10-row sweep in about a second.
"""

from __future__ import annotations

import datetime as dt
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from optimise.costs import load_wess_costs  # noqa: E402
from optimise.tariffs import load_tariff  # noqa: E402
from optimise.wess import paper as pm  # noqa: E402


def best_of(fn, n=5):
    t = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def main() -> None:
    coned, lipa = load_tariff("coned_tou_allen2022"), load_tariff("lipa_285_2022")
    secs = np.arange(86_400.0)
    e = np.random.default_rng(0).uniform(0, 1, secs.size)
    day = (dt.date(2022, 7, 13), secs)
    print(f"price one day of 1 s ticks (86,400):        {1e3 * best_of(lambda: coned.price_energy(day, e)):8.2f} ms")
    prof = {k: (secs, e) for k in ("weekday", "saturday", "sunday")}
    print(f"annualise 3 day types x 2022 calendar:      {1e3 * best_of(lambda: coned.annual_energy_by_period(prof)):8.2f} ms")
    idx = pd.date_range("2022-07-01", "2022-08-01", freq="1s", inclusive="left")
    p = np.random.default_rng(1).uniform(0, 5000, len(idx))
    print(f"demand charges, a month of 1 s ticks ({len(idx):,}): "
          f"{1e3 * best_of(lambda: lipa.demand_charges(idx, p), 3):8.1f} ms")
    inp = pm.paper_inputs(pm.load_segment_table("data/published/allen2022_table5_8.csv"),
                          pm.load_trains_per_period("data/published/allen2022_table5_5_trains.csv"),
                          coned, load_wess_costs().unit_annual().annual_usd_per_year)
    r = pm.solve_paper(inp)
    print(f"paper MILP: build+solve {1e3 * best_of(lambda: pm.solve_paper(inp)):.1f} ms "
          f"(first call incl. warm-up {1e3 * r.outcome.solve_time_s:.1f} ms; {r.outcome.size.variables} binaries); "
          f"10-unit sweep {1e3 * best_of(lambda: pm.sweep_units(inp), 3):.0f} ms")


if __name__ == "__main__":
    main()
